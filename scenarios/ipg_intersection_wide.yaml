# IPG agents in intersection_wide (map: see intersection_wide.yaml)
# Intersection, wide: as intersection but each corridor is 2.4 m wide, so two
# agents (radius 0.35 m) can pass in an arm. Same three crossing agents.
#
#   y = 6   +------------+    +------------+
#   y = 1.2 |############|    |############|
#           |                              |
#   y =-1.2 |############|    |############|
#   y =-6   +------------+    +------------+
#         x = -6       -1.2  1.2         x = 6
name: ipg_intersection_wide
description: IPG version of intersection_wide
dt: 0.1
max_steps: 600
seed: 0
on_collision: stop
boundary: {min: [-6.0, -6.0], max: [6.0, 6.0]}
obstacles:
  - {shape: rectangle, name: block_nw, center: [-3.6, 3.6], size: [4.8, 4.8]}
  - {shape: rectangle, name: block_ne, center: [3.6, 3.6], size: [4.8, 4.8]}
  - {shape: rectangle, name: block_sw, center: [-3.6, -3.6], size: [4.8, 4.8]}
  - {shape: rectangle, name: block_se, center: [3.6, -3.6], size: [4.8, 4.8]}
zones:
  west: {min: [-6.0, -1.2], max: [-3.0, 1.2]}
  east: {min: [3.0, -1.2], max: [6.0, 1.2]}
  north: {min: [-1.2, 3.0], max: [1.2, 6.0]}
  south: {min: [-1.2, -6.0], max: [1.2, -3.0]}
agents:
  - name: eastward
    profile: ipg
    start: {position: [-5.0, 0.0]}
    goal: {position: [5.0, 0.0]}
  - name: east_to_north
    profile: ipg
    start: {position: [5.0, 0.0]}
    goal: {position: [0.0, 5.0]}
  - name: south_to_west
    profile: ipg
    start: {position: [0.0, -5.0]}
    goal: {position: [-5.0, 0.0]}
