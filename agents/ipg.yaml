# IPG: a cooperative pedestrian that imagines a potential game with its 3 nearest
# neighbours and applies only its own first control (paper, Section III).
#
# The planner's own defaults are the paper's table (Q [0.01, 0.01, 0, 0], R [1, 1],
# D 40, B 10). This profile is tuned for the metric scenes in scenarios/ (agents of
# radius 0.35 m walking at up to 1.2 m/s through 1.2 m passages):
# - goal weights 5x and a terminal weight, so that agents keep walking to goals that
#   are 10 m away and stop on them instead of drifting past;
# - cheaper inputs and reversing (R 0.5, B 2), so that the agent that yields backs out
#   of a passage at walking pace rather than at 0.1 m/s;
# - stiff obstacle penalties (200), so that nobody clips a wall corner at speed;
# - the safety distance drawn per agent from the paper's 1.2-2.0 m range, which breaks
#   the symmetry of identical agents;
# - adaptive safety off: in single-file passages it pulls the d_safe of slow agents
#   together and slows yielding (ipg_hallway seeds 0-7: 7/8 reach without it, 6/8 with).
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
  goal_weights: [0.05, 0.05, 0.0, 0.0]
  terminal_weights: [1.0, 1.0, 0.0, 0.5]
  input_weights: [0.5, 0.5]
  safety_weight: 40.0
  reverse_weight: 2.0
  safety_distance: 1.5
  obstacle_weight: 200.0
  randomize:
    safety_distance: [1.2, 2.0]
  adaptive_safety: {enabled: false}
