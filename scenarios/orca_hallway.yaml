# ORCA baseline in the standard hallway: two unicycle ORCA agents head-on (agents/orca.yaml).
# Reciprocal avoidance has no notion of who backs out: the paper reports ORCA deadlocking
# or timing out here where IPG agents resolve the conflict.
name: orca_hallway
description: two ORCA agents (the paper's baseline) in the hallway scene of ipg_hallway
dt: 0.1                 # s
max_steps: 600
seed: 0
on_collision: stop
boundary: {min: [-7.0, -2.5], max: [7.0, 2.5]}
obstacles:
  - {shape: rectangle, name: wall_north, center: [0.0, 1.55], size: [2.0, 1.9]}
  - {shape: rectangle, name: wall_south, center: [0.0, -1.55], size: [2.0, 1.9]}
zones:
  west: {min: [-7.0, -2.5], max: [-3.5, 2.5]}
  east: {min: [3.5, -2.5], max: [7.0, 2.5]}
agents:
  - name: left
    profile: orca
    start: {position: [-5.5, 0.0]}
    goal: {position: [5.5, 0.0]}
  - name: right
    profile: orca
    start: {position: [5.5, 0.0]}
    goal: {position: [-5.5, 0.0]}
