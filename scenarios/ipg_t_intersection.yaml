# IPG agents at the standard T-intersection (map: see t_intersection.yaml)
# T-intersection, standard: a 12 m main corridor (1.2 m wide, along y = 0) with a
# 5.4 m stem (1.2 m wide) going north from its middle. Corridors fit one agent
# (radius 0.35 m). One agent comes down the stem and turns west; the other walks
# the main corridor from east to west and reaches the junction at the same time:
# one of them has to wait or step back (the paper's Fig. 2). Agents leave the
# scene at their goals (on_goal: remove), so the second can use the same exit.
#
#   y = 6   +----------------+  +----------------+
#           |################|  |################|
#           |################|st|################|
#   y = 0.6 |################|em|################|
#           |  west arm        +      east arm    |
#   y =-0.6 +-------------------------------------+
#         x = -6          -0.6  0.6             x = 6
name: ipg_t_intersection
description: two IPG agents meet at a single-lane T-junction; one lets the other go first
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
    profile: ipg
    start: {position: [0.0, 5.0]}
    goal: {position: [-5.0, 0.0]}
  - name: westward
    profile: ipg
    start: {position: [5.0, 0.0]}
    goal: {position: [-5.4, 0.0]}
