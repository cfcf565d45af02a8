# Blind and in a hurry: a faster, harder-accelerating non-reactive agent.
description: non-reactive pedestrian in a hurry
radius: 0.35
dynamics: unicycle
limits:
  v_min: -0.5
  v_max: 1.8
  a_max: 2.0
  w_max: 2.0
goal_tolerance: 0.2
planner:
  type: blind
  heading_gain: 3.0
