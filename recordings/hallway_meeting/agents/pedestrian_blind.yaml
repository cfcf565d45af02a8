# The built-in blind profile with a 5 cm goal tolerance (docs/reconstruction.md).
description: blind pedestrian, the starting point of a fit
radius: 0.35            # m, shoulder half-width of an adult
dynamics: unicycle
limits:
  v_min: -0.5           # m/s, may step backwards
  v_max: 1.2            # m/s, brisk walking pace
  a_max: 1.0            # m/s^2
  w_max: 1.5708         # rad/s (90 deg/s)
goal_tolerance: 0.05   # m: recorded walkers end on their goals
planner:
  type: blind
