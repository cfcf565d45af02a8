# ORCA baseline at the single-lane T-junction of ipg_t_intersection (agents/orca.yaml).
name: orca_t_intersection
description: two ORCA agents (the paper's baseline) in the t_intersection scene of ipg_t_intersection
dt: 0.1
max_steps: 600
seed: 0
on_collision: stop
on_goal: remove
boundary: {min: [-6.0, -0.6], max: [6.0, 6.0]}
obstacles:
  - {shape: rectangle, name: block_west, center: [-3.3, 3.3], size: [5.4, 5.4]}
  - {shape: rectangle, name: block_east, center: [3.3, 3.3], size: [5.4, 5.4]}
zones:
  west: {min: [-6.0, -0.6], max: [-3.0, 0.6]}
  east: {min: [3.0, -0.6], max: [6.0, 0.6]}
  stem: {min: [-0.6, 3.0], max: [0.6, 6.0]}
agents:
  - name: down
    profile: orca
    start: {position: [0.0, 5.0]}
    goal: {position: [-5.0, 0.0]}
  - name: westward
    profile: orca
    start: {position: [5.0, 0.0]}
    goal: {position: [-5.4, 0.0]}
