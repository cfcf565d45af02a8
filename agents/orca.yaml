# ORCA, the paper's baseline: a unicycle pedestrian whose preferred velocity follows a
# single-agent trajectory optimisation to its goal (the ipg planner's iLQR with nobody
# else), made reciprocally collision-free by ORCA and tracked with (a, w).
# Same body and limits as agents/ipg.yaml, so the two compare like for like.
description: unicycle ORCA (the paper's baseline), reference path by single-agent iLQR
radius: 0.35            # m
dynamics: unicycle
limits:
  v_min: -0.5           # m/s
  v_max: 1.2            # m/s
  a_max: 1.0            # m/s^2
  w_max: 1.5708         # rad/s
perception:
  rear_occlusion: false # ORCA reasons about every neighbour in range
goal_tolerance: 0.2     # m
planner:
  type: orca
  time_horizon: 2.0       # s: pedestrians react to what is about to happen
  time_horizon_obst: 1.0  # s
  neighbor_dist: 5.0      # m
  max_neighbors: 10
  solver: clarabel
  reachable: true         # keep the chosen velocity within one step of acceleration
  radius_margin: 0.05     # m, room for tracking the ORCA velocity with a unicycle
