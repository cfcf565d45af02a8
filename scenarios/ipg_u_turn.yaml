# IPG agents in u_turn (map: see u_turn.yaml)
# U-turn, standard: two 1.2 m wide lanes (y in [-1.5, -0.3] and [0.3, 1.5]) split by
# a 0.6 m divider wall that ends at x = 3.5, where the lanes join in a turning
# bay. Lanes fit one agent (radius 0.35 m). One agent drives the U from the lower
# lane to the upper one, the other the opposite way: they meet head-on.
#
#   y = 1.5  +---------------------------------------+
#            | <- upper lane                         |
#   y = 0.3  |###########  divider  ###########+ bay |
#   y =-0.3  |#################################+     |
#            | lower lane ->                         |
#   y =-1.5  +---------------------------------------+
#          x = -6                           x = 3.5  x = 6
name: ipg_u_turn
description: IPG version of u_turn
dt: 0.1
max_steps: 600
seed: 0
on_collision: stop
boundary: {min: [-6.0, -1.5], max: [6.0, 1.5]}
obstacles:
  - {shape: rectangle, name: divider, center: [-1.25, 0.0], size: [9.5, 0.6]}
zones:
  lower_left: {min: [-6.0, -1.5], max: [-3.0, -0.3]}
  upper_left: {min: [-6.0, 0.3], max: [-3.0, 1.5]}
  bay: {min: [3.5, -1.5], max: [6.0, 1.5]}
agents:
  - name: counterclockwise
    profile: ipg
    start: {position: [-5.0, -0.9], heading: 0.0}
    goal: {position: [-5.0, 0.9]}
  - name: clockwise
    profile: ipg
    start: {position: [-5.0, 0.9], heading: 0.0}
    goal: {position: [-5.0, -0.9]}
