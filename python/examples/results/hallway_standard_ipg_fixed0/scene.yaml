# Sampled by ipgsim 0.1.0: ipgsim sample hallway_standard --seed 0 --mix external,ipg
name: hallway_standard_seed0
description: 2 agents sampled from builtin:hallway_standard (external,ipg) with seed 0
dt: 0.1
max_steps: 400
seed: 0
on_collision: stop
on_goal: stay
on_planner_error: brake
perception:
  range: 10.0
  line_of_sight: true
  rear_occlusion: true
  behind_radius: 1.0
boundary:
  min:
  - -7.0
  - -2.5
  max:
  - 7.0
  - 2.5
obstacles:
- shape: rectangle
  name: wall_north
  center:
  - 0.0
  - 1.55
  size:
  - 2.0
  - 1.9
  angle: 0.0
- shape: rectangle
  name: wall_south
  center:
  - 0.0
  - -1.55
  size:
  - 2.0
  - 1.9
  angle: 0.0
zones:
  east:
    min:
    - 3.5
    - -2.5
    max:
    - 7.0
    - 2.5
  west:
    min:
    - -7.0
    - -2.5
    max:
    - -3.5
    - 2.5
agents:
- name: external0
  profile: external
  start:
    position:
    - 4.189067657754899
    - 0.3959427791338852
  goal:
    position:
    - -4.4008820647730476
    - -0.6273926848585472
- name: ipg1
  profile: ipg
  start:
    position:
    - -3.8982417086533845
    - 1.4707604036459463
  goal:
    position:
    - 5.398042700495389
    - -0.14370369558635598
