# IPG agents in u_turn_wide (map: see u_turn_wide.yaml)
# U-turn, wide: as u_turn but with 2.4 m lanes (y in [-2.7, -0.3] and [0.3, 2.7]),
# so agents (radius 0.35 m) can pass each other in a lane.
#
#   y = 2.7  +---------------------------------------+
#            | <- upper lane                         |
#   y = 0.3  |###########  divider  ###########+ bay |
#   y =-0.3  |#################################+     |
#            | lower lane ->                         |
#   y =-2.7  +---------------------------------------+
#          x = -6                           x = 3.5  x = 6
name: ipg_u_turn_wide
description: IPG version of u_turn_wide
dt: 0.1
max_steps: 600
seed: 0
on_collision: stop
boundary: {min: [-6.0, -2.7], max: [6.0, 2.7]}
obstacles:
  - {shape: rectangle, name: divider, center: [-1.25, 0.0], size: [9.5, 0.6]}
zones:
  lower_left: {min: [-6.0, -2.7], max: [-3.0, -0.3]}
  upper_left: {min: [-6.0, 0.3], max: [-3.0, 2.7]}
  bay: {min: [3.5, -2.7], max: [6.0, 2.7]}
agents:
  - name: counterclockwise
    profile: ipg
    start: {position: [-5.0, -1.5], heading: 0.0}
    goal: {position: [-5.0, 1.5]}
  - name: clockwise
    profile: ipg
    start: {position: [-5.0, 1.5], heading: 0.0}
    goal: {position: [-5.0, -1.5]}
