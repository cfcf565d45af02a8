# ORCA baseline at the standard crossing of ipg_intersection (agents/orca.yaml; map: see
# intersection.yaml): west -> east, east -> north and south -> west meet at the crossing.
name: orca_intersection
description: three ORCA agents (the paper's baseline) in the intersection scene of ipg_intersection
dt: 0.1
max_steps: 600
seed: 0
on_collision: stop
on_goal: remove
boundary: {min: [-6.0, -6.0], max: [6.0, 6.0]}
obstacles:
  - {shape: rectangle, name: block_nw, center: [-3.3, 3.3], size: [5.4, 5.4]}
  - {shape: rectangle, name: block_ne, center: [3.3, 3.3], size: [5.4, 5.4]}
  - {shape: rectangle, name: block_sw, center: [-3.3, -3.3], size: [5.4, 5.4]}
  - {shape: rectangle, name: block_se, center: [3.3, -3.3], size: [5.4, 5.4]}
zones:
  west: {min: [-6.0, -0.6], max: [-3.0, 0.6]}
  east: {min: [3.0, -0.6], max: [6.0, 0.6]}
  north: {min: [-0.6, 3.0], max: [0.6, 6.0]}
  south: {min: [-0.6, -6.0], max: [0.6, -3.0]}
agents:
  - name: eastward
    profile: orca
    start: {position: [-5.0, 0.0]}
    goal: {position: [5.0, 0.0]}
  - name: east_to_north
    profile: orca
    start: {position: [5.0, 0.0]}
    goal: {position: [0.0, 5.0]}
  - name: south_to_west
    profile: orca
    start: {position: [0.0, -5.0]}
    goal: {position: [-5.0, 0.0]}
