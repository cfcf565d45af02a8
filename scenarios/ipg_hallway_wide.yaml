# IPG agents in hallway_wide (map: see hallway_wide.yaml)
# Hallway, wide: the same 2 m passage, 2.4 m wide: two agents (0.7 m wide each)
# pass side by side with 1 m to spare, if they agree on sides. Head-on on the
# centre line, agents that do not react collide.
#
#   y = 2.5 +-------------------------------------------------+
#   y = 1.2 |              +######## wall ########+            |
#           |  left ->           corridor 2.4 m        <- right |
#   y =-1.2 |              +######## wall ########+            |
#   y =-2.5 +-------------------------------------------------+
#         x = -7        x = -1               x = 1            x = 7
name: ipg_hallway_wide
description: IPG version of hallway_wide
dt: 0.1
max_steps: 600
seed: 0
on_collision: stop
boundary: {min: [-7.0, -2.5], max: [7.0, 2.5]}
obstacles:
  - {shape: rectangle, name: wall_north, center: [0.0, 1.85], size: [2.0, 1.3]}
  - {shape: rectangle, name: wall_south, center: [0.0, -1.85], size: [2.0, 1.3]}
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
