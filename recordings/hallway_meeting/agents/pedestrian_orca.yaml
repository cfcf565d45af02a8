# The built-in orca profile with a 5 cm goal tolerance (docs/reconstruction.md).
description: ORCA pedestrian, the starting point of a fit
radius: 0.35            # m
dynamics: unicycle
limits:
  v_min: -0.5           # m/s
  v_max: 1.2            # m/s
  a_max: 1.0            # m/s^2
  w_max: 1.5708         # rad/s
perception:
  rear_occlusion: false # ORCA reasons about every neighbour in range
goal_tolerance: 0.05   # m: recorded walkers end on their goals
planner:
  type: orca
  time_horizon: 2.0       # s: pedestrians react to what is about to happen
  time_horizon_obst: 1.0  # s
  neighbor_dist: 5.0      # m
  max_neighbors: 10
  solver: clarabel
  nonholonomic:
    enabled: true
    tracking_error: 0.1   # m, the radius every robot is enlarged by
    tracking_time: 0.4    # s, to turn onto the chosen velocity's heading
