# Sampled by ipgsim 0.1.0: ipgsim sample t_intersection --seed 0 --mix external,ipg
name: t_intersection_seed0
description: 2 agents sampled from builtin:t_intersection (external,ipg) with seed 0
dt: 0.1
max_steps: 400
seed: 0
on_collision: stop
on_goal: remove
on_planner_error: brake
perception:
  range: 10.0
  line_of_sight: true
  rear_occlusion: true
  behind_radius: 1.0
boundary:
  min:
  - -6.0
  - -0.6
  max:
  - 6.0
  - 6.0
obstacles:
- shape: rectangle
  name: block_west
  center:
  - -3.3
  - 3.3
  size:
  - 5.4
  - 5.4
  angle: 0.0
- shape: rectangle
  name: block_east
  center:
  - 3.3
  - 3.3
  size:
  - 5.4
  - 5.4
  angle: 0.0
zones:
  east:
    min:
    - 3.0
    - -0.6
    max:
    - 6.0
    - 0.6
  stem:
    min:
    - -0.6
    - 3.0
    max:
    - 0.6
    - 6.0
  west:
    min:
    - -6.0
    - -0.6
    max:
    - -3.0
    - 0.6
agents:
- name: external0
  profile: external
  start:
    position:
    - 4.626893743281762
    - -0.03448888694072538
  goal:
    position:
    - -5.47571783430799
    - -0.08622144125537912
- name: ipg1
  profile: ipg
  start:
    position:
    - 0.18398161082609354
    - 4.2905189073367715
  goal:
    position:
    - 3.1014871750287276
    - -0.0413948511146367
