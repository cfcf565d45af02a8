# IPG: a cooperative pedestrian that imagines a potential game with its 3 nearest
# neighbours (paper defaults: Q [0.01, 0.01, 0, 0], R [1, 1], D 40, B 10) and applies
# its own first control. Safety distance 1.5 m (paper range 1.2-2.0).
description: cooperative interactive agent (imagined potential game)
radius: 0.35
dynamics: unicycle
limits:
  v_min: -0.5
  v_max: 1.2
  a_max: 1.0
  w_max: 1.5708
goal_tolerance: 0.2
planner:
  type: ipg
  horizon: 20
  neighbours: 3
  goal_weights: [0.01, 0.01, 0.0, 0.0]
  input_weights: [1.0, 1.0]
  safety_weight: 40.0
  reverse_weight: 10.0
  safety_distance: 1.5
  randomize:
    safety_distance: [1.2, 2.0]
