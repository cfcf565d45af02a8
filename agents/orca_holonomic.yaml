# ORCA as the reference library RVO2 runs it: a holonomic disc that takes its new velocity
# at once. Parameters of RVO2's Circle example (radius 1.5 m, max speed 2 m/s,
# neighborDist 15 m, maxNeighbors 10, timeHorizon 10 s, timeHorizonObst 10 s).
description: holonomic ORCA agent with RVO2's example parameters
radius: 1.5             # m
dynamics: holonomic
limits:
  v_max: 2.0            # m/s (RVO2 maxSpeed)
perception:
  range: 15.0           # m, at least neighbor_dist
  line_of_sight: false  # RVO2's neighbour search ignores obstacles
  rear_occlusion: false # and sees all around
goal_tolerance: 1.5     # m, RVO2's examples stop within one radius
planner:
  type: orca
  time_horizon: 10.0      # s
  time_horizon_obst: 10.0 # s
  neighbor_dist: 15.0     # m
  max_neighbors: 10
  pref_speed: 1.0         # m/s, the examples' preferred speed
  solver: lp2d            # RVO2's exact 2-D programs: same answers as clarabel to 1e-6,
                          # 20x faster in crowds
  follow_route: false     # straight at the goal, as in RVO2's examples
