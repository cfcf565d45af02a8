# A social-force pedestrian among blind agents in the wide hallway (2.4 m passage):
# `walker` (plugin type social_force) goes east while `oncoming` comes west 0.6 m
# beside its line, and `crossing` cuts across the west hall just ahead of it. Blind agents never give
# way, so the walker has to step aside and let the crossing agent pass.
#
#   ipgsim run plugins/social_force/hallway_mixed.yaml --plugin target/release/libsocial_force.so
#
#   y = 2.5 +-------------------------------------------------+
#   y = 1.2 |     |        +######## wall ########+            |
#           |  walker ->                           <- oncoming |
#   y =-1.2 |     v crossing +###### wall ########+            |
#   y =-2.5 +-------------------------------------------------+
#         x = -7        x = -1               x = 1            x = 7
name: social_force_hallway
description: a social force plugin agent and two blind agents in the wide hallway
dt: 0.1
max_steps: 400
seed: 0
on_collision: stop
boundary: {min: [-7.0, -2.5], max: [7.0, 2.5]}
obstacles:
  - {shape: rectangle, name: wall_north, center: [0.0, 1.85], size: [2.0, 1.3]}
  - {shape: rectangle, name: wall_south, center: [0.0, -1.85], size: [2.0, 1.3]}
agents:
  - name: walker
    planner: {type: social_force, desired_speed: 1.2}
    limits: {v_max: 1.3, a_max: 1.5}
    start: {position: [-5.5, 0.3]}
    goal: {position: [5.5, 0.3]}
  - name: oncoming
    profile: blind
    start: {position: [5.5, -0.3]}
    goal: {position: [-5.5, -0.3]}
  - name: crossing
    profile: blind
    start: {position: [-3.5, 2.1]}
    goal: {position: [-3.5, -2.1]}
