# IPG agents in t_intersection_wide (map: see t_intersection_wide.yaml)
# T-intersection, wide: as t_intersection but every corridor is 2.4 m wide, so two
# agents (radius 0.35 m) can pass each other. Three agents: one from the stem to
# the west, one from the west to the east, one from the east up the stem.
#
#   y = 6   +---------------+    +---------------+
#           |###############|stem|###############|
#   y = 1.2 |###############|    |###############|
#           |  west arm                east arm  |
#   y =-1.2 +------------------------------------+
#         x = -6          -1.2  1.2            x = 6
name: ipg_t_intersection_wide
description: IPG version of t_intersection_wide
dt: 0.1
max_steps: 600
seed: 0
on_collision: stop
boundary: {min: [-6.0, -1.2], max: [6.0, 6.0]}
obstacles:
  - {shape: rectangle, name: block_west, center: [-3.6, 3.6], size: [4.8, 4.8]}
  - {shape: rectangle, name: block_east, center: [3.6, 3.6], size: [4.8, 4.8]}
zones:
  west: {min: [-6.0, -1.2], max: [-3.0, 1.2]}
  east: {min: [3.0, -1.2], max: [6.0, 1.2]}
  stem: {min: [-1.2, 3.0], max: [1.2, 6.0]}
agents:
  - name: down
    profile: ipg
    start: {position: [0.0, 5.0]}
    goal: {position: [-5.0, 0.0]}
  - name: east_bound
    profile: ipg
    start: {position: [-5.0, 0.0]}
    goal: {position: [5.0, 0.0]}
  - name: up
    profile: ipg
    start: {position: [5.0, 0.0]}
    goal: {position: [0.0, 5.0]}
