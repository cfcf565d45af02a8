# IPG in the standard hallway (see hallway_standard.yaml for the map): a 2 m long passage only 1.2 m wide between two open halls.
# With agents of radius 0.35 m (0.7 m wide) only one fits in the corridor at a time,
# so two agents meeting head-on must have one wait or back out and yield.
#
#   y = 2.5 +------------------------------------------+
#           |  west hall   |######## wall ########|  east hall   |
#   y = 0.6 |              +----------------------+              |
#           |  left ->           corridor            <- right    |
#   y =-0.6 |              +----------------------+              |
#           |              |######## wall ########|              |
#   y =-2.5 +------------------------------------------+
#         x = -7        x = -1               x = 1            x = 7
name: ipg_hallway
description: two IPG agents head-on in the standard hallway; one must wait or back out and yield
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
    profile: ipg
    start: {position: [-5.5, 0.0]}
    goal: {position: [5.5, 0.0]}
  - name: right
    profile: ipg
    start: {position: [5.5, 0.0]}
    goal: {position: [-5.5, 0.0]}
