# IPG, assertive: small safety distance (1.2-1.4 m), stronger pull to its goal, faster:
# it tends to go first and expects others to make room.
description: assertive cooperative agent (small safety distance)
radius: 0.35
dynamics: unicycle
limits: {v_min: -0.5, v_max: 1.4, a_max: 1.2, w_max: 1.5708}
goal_tolerance: 0.2
planner:
  type: ipg
  goal_weights: [0.08, 0.08, 0.0, 0.0]
  terminal_weights: [1.0, 1.0, 0.0, 0.5]
  input_weights: [0.5, 0.5]
  safety_weight: 30.0
  reverse_weight: 4.0
  safety_distance: 1.3
  obstacle_weight: 200.0
  randomize: {safety_distance: [1.2, 1.4]}
  adaptive_safety: {enabled: false}
