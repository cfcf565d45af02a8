# IPG, cautious: keeps more distance (d_safe 1.8-2.2 m), weighs safety higher and its
# goal lower than agents/ipg.yaml, and so yields readily.
description: cautious cooperative agent (large safety distance)
radius: 0.35
dynamics: unicycle
limits: {v_min: -0.5, v_max: 1.0, a_max: 0.8, w_max: 1.5708}
goal_tolerance: 0.2
planner:
  type: ipg
  goal_weights: [0.04, 0.04, 0.0, 0.0]
  terminal_weights: [1.0, 1.0, 0.0, 0.5]
  input_weights: [0.5, 0.5]
  safety_weight: 60.0
  reverse_weight: 2.0
  safety_distance: 2.0
  obstacle_weight: 200.0
  randomize: {safety_distance: [1.8, 2.2]}
  adaptive_safety: {enabled: false}
