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
# - stiff obstacle penalties (800), so that nobody clips a wall corner at speed and the
#   game itself keeps bodies off walls: with 200, agents that meet head-on at a passage
#   swerve into its wall, and only the safety filter stops them (on seeds 100-199 with
#   three agents and the filter off, 43/100 episodes end without a wall hit at 200,
#   59 at 400, 88 at 800; with the filter all succeed at 400 and 800, 99 at 200);
# - the safety distance drawn per agent from the paper's 1.2-2.0 m range, which breaks
#   the symmetry of identical agents;
# - deadlock resolution that acts sooner (no progress over 2 s instead of 3), raises the
#   safety distance by 1 m instead of 0.4 and holds it for 6 s: enough for the agent that
#   gives way to leave a passage mouth free;
# - an imagined game of 30 steps of 0.2 s (plan_dt), looking 6 s ahead: far enough to
#   see that stepping into a side passage lets the other through (2 s could not: turning
#   and clearing the passage takes longer), and, at a T-junction, that the agent that
#   came out first and drives on into the arm the other is bound for only blocks it
#   (it has to back out the way it came, as in the paper's Fig. 2).
# Tuned on random configurations of seeds 100-299, never on seeds 0-19 or 0-99, which give
# the figures of docs/results.md (`ipgsim eval t_intersection --mix ipg --agents 2 --seeds
# 100..300`, `ipgsim eval hallway_standard --mix ipg --agents 2 --seeds 100..200`, and the
# same with `--agents 3`). There, by lookahead:
#   20 x 0.1 s:           T 32/40, hallway 38/40, three agents  87/100 (seeds 100-139/199)
#   20 x 0.15 s (3 s):    T 182/200, hallway 99/100, three agents 100/100
#   30 x 0.15 s (4.5 s):  T 184/200, hallway 98/100, three agents  98/100
#   40 x 0.15 s (6 s):    T 191/200, hallway 98/100, three agents  99/100
#   20 x 0.3 s (6 s):     T 184/200, hallway 98/100, three agents  99/100
#   30 x 0.2 s (6 s):     T 192/200, hallway 100/100, three agents 99/100
#   the same, obstacle weight 800 (this profile): T 193/200, hallway 100/100, three
#   agents 100/100 (400: 197/200, 100/100, 100/100)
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
  horizon: 30
  plan_dt: 0.2           # s, the imagined game's step (the scene's dt is 0.1)
  neighbours: 3
  goal_weights: [0.05, 0.05, 0.0, 0.0]
  terminal_weights: [1.0, 1.0, 0.0, 0.5]
  input_weights: [0.5, 0.5]
  safety_weight: 40.0
  reverse_weight: 2.0
  safety_distance: 1.5
  obstacle_weight: 800.0
  randomize:
    safety_distance: [1.2, 2.0]
  deadlock: {window: 20, raise: 1.0, hold: 60}
