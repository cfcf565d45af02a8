# ORCA baseline in the U-turn of ipg_u_turn (agents/orca.yaml; map: see u_turn.yaml): one
# agent drives the U from the lower lane to the upper one, the other the opposite way, and
# they meet head-on in single-file lanes.
name: orca_u_turn
description: two ORCA agents (the paper's baseline) in the u_turn scene of ipg_u_turn
dt: 0.1
max_steps: 600
seed: 0
on_collision: stop
boundary: {min: [-6.0, -1.5], max: [6.0, 1.5]}
obstacles:
  - {shape: rectangle, name: divider, center: [-1.25, 0.0], size: [9.5, 0.6]}
zones:
  lower_left: {min: [-6.0, -1.5], max: [-3.0, -0.3]}
  upper_left: {min: [-6.0, 0.3], max: [-3.0, 1.5]}
  bay: {min: [3.5, -1.5], max: [6.0, 1.5]}
agents:
  - name: counterclockwise
    profile: orca
    start: {position: [-5.0, -0.9], heading: 0.0}
    goal: {position: [-5.0, 0.9]}
  - name: clockwise
    profile: orca
    start: {position: [-5.0, 0.9], heading: 0.0}
    goal: {position: [-5.0, -0.9]}
