# Blind: walks straight to its goal at walking pace and ignores every other agent.
# The paper's model of an extremely aggressive (non-reactive) pedestrian.
description: non-reactive pedestrian, ignores others
radius: 0.35            # m, shoulder half-width of an adult
dynamics: unicycle
limits:
  v_min: -0.5           # m/s, may step backwards
  v_max: 1.2            # m/s, brisk walking pace
  a_max: 1.0            # m/s^2
  w_max: 1.5708         # rad/s (90 deg/s)
goal_tolerance: 0.2     # m
planner:
  type: blind
