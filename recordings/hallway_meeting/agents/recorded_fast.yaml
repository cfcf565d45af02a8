# The walker who goes first in recording.csv: v_max 1.35 m/s, safety distance 1.3 m.
description: recorded walker (fast, bold)
radius: 0.35
dynamics: unicycle
limits:
  v_min: -0.5
  v_max: 1.35
  a_max: 1.0
  w_max: 1.5708
goal_tolerance: 0.05   # m: recorded walkers end on their goals
planner:
  type: ipg
  horizon: 30
  plan_dt: 0.2           # s, the imagined game's step (the scene's dt is 0.1)
  neighbours: 3
  goal_weights: [0.05, 0.05, 0.0, 0.0]
  terminal_weights: [1.0, 1.0, 0.0, 0.5]
  input_weights: [0.5, 0.5]
  safety_weight: 40.0
  reverse_weight: 2.0
  safety_distance: 1.3
  obstacle_weight: 800.0
  deadlock: {window: 20, raise: 1.0, hold: 60}
