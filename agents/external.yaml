# External: the embedding program (an RL policy, a teleoperator, a test) sets
# (a, w) before every step through Simulation::set_control. Without a command
# for a step it brakes.
description: externally controlled unicycle (learners, user policies)
radius: 0.35
dynamics: unicycle
limits:
  v_min: -0.5
  v_max: 1.2
  a_max: 1.0
  w_max: 1.5708
goal_tolerance: 0.2
planner:
  type: external
  when_unset: brake
