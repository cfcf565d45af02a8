# Intersection, standard: two 12 m corridors, 1.2 m wide, crossing at the origin;
# the four corners are solid blocks. Each arm fits one agent (radius 0.35 m).
# Three agents: west -> east, east -> north and south -> west, so the east and
# west arms carry traffic both ways and all three meet at the crossing.
#
#   y = 6   +-------------+  +-------------+
#           |#############|  |#############|
#   y = 0.6 |#############|  |#############|
#           |                               |
#   y =-0.6 |#############|  |#############|
#           |#############|  |#############|
#   y =-6   +-------------+  +-------------+
#         x = -6       -0.6  0.6         x = 6
name: intersection
description: three agents meet at a crossing of single-lane corridors
dt: 0.1
max_steps: 400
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
    profile: blind
    start: {position: [-5.0, 0.0]}
    goal: {position: [5.0, 0.0]}
  - name: east_to_north
    profile: blind
    start: {position: [5.0, 0.0]}
    goal: {position: [0.0, 5.0]}
  - name: south_to_west
    profile: blind
    start: {position: [0.0, -5.0]}
    goal: {position: [-5.0, 0.0]}
