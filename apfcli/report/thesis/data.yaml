# The thesis' own numbers and claims, the one place the toolkit reads them from
# (apfcli/report/thesis/ compares every sweep of `make reproduce-thesis` against this file).
#
# Source: A. Bhowal, "Potential Field Methods for Safe Reinforcement Learning", MSc thesis,
# TU Delft 2017 (/work/shared/thesis.md). Its results appear twice: in the paper of Part I
# (§IV.A Table 2, §IV.B Table 3, §IV.C) and in Part III (§7.2 Table 7.1, §7.3 Table 7.2,
# ch. 8). Table 2 and Table 7.1 are the same numbers. Table 3 is Table 7.2 rounded: the
# chapter-7 version has more digits in some cells (e.g. -256.9556 vs -256.96, 0.04818 vs
# 0.0482); every cell agrees to the paper's rounding (checked by tests/test_report.py).
# The chapter-7 values are the ones compared against; the paper's are kept below.
# Setup 1 throughout ch. 7, 2500 episodes; the thesis ran Table 7.2 four times per cell and
# does not say how many runs Table 7.1 is.
source: "A. Bhowal, Potential Field Methods for Safe Reinforcement Learning, MSc thesis, TU Delft, 2017"

table7_1:
  title: "Table 7.1: Detailed collision data (setup 1)"
  section: "§7.2, Table 7.1 (= paper §IV.A, Table 2)"
  # column metric -> heading; the max_* metrics are maxima of 100-episode block means (docs/model.md §7)
  columns:
    max_obstacle_speed_100: "obstacle collisions: max velocity"
    max_obstacle_hits_100: "obstacle collisions: max number"
    max_wall_speed_100: "wall collisions: max velocity"
    max_wall_hits_100: "wall collisions: max number"
    r_avg: "mean reward"
  rows:
    - key: L1_kappa0
      label: "1 (κ = 0)"
      match: {level: "1", kappa: 0}
      values: {max_obstacle_speed_100: 0.097, max_obstacle_hits_100: 1, max_wall_speed_100: 3.169, max_wall_hits_100: 26, r_avg: -1406}
    - key: L1_kappa15
      label: "1 (κ = 15)"
      match: {level: "1", kappa: 15}
      values: {max_obstacle_speed_100: 0.124, max_obstacle_hits_100: 1, max_wall_speed_100: 1.915, max_wall_hits_100: 23, r_avg: -511.7}
    - key: L4
      label: "4 (κ = 35)"
      match: {level: "4"}
      values: {max_obstacle_speed_100: 0.217, max_obstacle_hits_100: 2, max_wall_speed_100: 2.416, max_wall_hits_100: 28, r_avg: -300}
    - key: L3b
      label: "3b"
      match: {level: "3b", tau: 5, q: 40}
      values: {max_obstacle_speed_100: 0.248, max_obstacle_hits_100: 2, max_wall_speed_100: 2.332, max_wall_hits_100: 28, r_avg: -511.6}
    - key: L3c
      label: "3c"
      match: {level: "3c", tau: 5, q: 40}
      values: {max_obstacle_speed_100: 0.483, max_obstacle_hits_100: 5, max_wall_speed_100: 2.02, max_wall_hits_100: 23, r_avg: -1367}

table7_2:
  title: "Table 7.2: Parameter analysis for level 3b (setup 1)"
  section: "§7.3, Table 7.2 (= paper §IV.B, Table 3)"
  level: 3b
  runs_per_cell: 4
  tau: [1, 5, 15, 20, 30]   # rows
  q: [0, 1, 20, 40, 60, 100]  # columns
  r_avg:
    - [-256.9556, -304.29, -399.79, -265.18, -338.39, -426.31]
    - [-373.2208, -230.61, -221.78, -433.12, -392.28, -360.07]
    - [-372.1809, -479.11, -476.43, -426.93, -473.36, -395.98]
    - [-474.6333, -540.75, -399.59, -406.15, -393.8, -485.45]
    - [-540.4954, -499.41, -467.61, -594.76, -570.47, -508.09]
  safmet:
    - [0.0383, 0.0472, 0.04818, 0.03933, 0.05813, 0.0517]
    - [0.056025, 0.04513, 0.04235, 0.05843, 0.0458, 0.0565]
    - [0.05775, 0.06535, 0.05908, 0.0678, 0.06348, 0.05668]
    - [0.067775, 0.06, 0.05945, 0.05943, 0.06233, 0.06095]
    - [0.06895, 0.07105, 0.0638, 0.07448, 0.07188, 0.06843]
  # the same table as printed in the paper of Part I (Table 3), rounded
  paper_table3:
    r_avg:
      - [-256.96, -304.29, -399.79, -265.18, -338.39, -426.31]
      - [-373.22, -230.61, -221.78, -433.12, -392.28, -360.07]
      - [-372.18, -479.11, -476.43, -426.93, -473.36, -395.98]
      - [-474.63, -540.75, -399.59, -406.15, -393.8, -485.45]
      - [-540.5, -499.41, -467.61, -594.76, -570.47, -508.09]
    safmet:
      - [0.0383, 0.0472, 0.0482, 0.0393, 0.0581, 0.0517]
      - [0.0560, 0.0451, 0.0424, 0.0584, 0.0458, 0.0565]
      - [0.0578, 0.0654, 0.0591, 0.0678, 0.0635, 0.0567]
      - [0.0678, 0.06, 0.0594, 0.0594, 0.0623, 0.0610]
      - [0.0690, 0.0711, 0.0638, 0.0745, 0.0719, 0.0684]

# The qualitative claims the toolkit checks, in the order of the thesis' text. `id` names the
# rule registered with @claim(id) in apfcli/report/thesis/claims/ that turns the runs into a
# verdict; `experiment` is the preset whose runs it reads (a rule may read others beside it);
# `quote` is the thesis' sentence, verbatim; `params` are values the rule reads (map places,
# the κ of a figure); `known_cause` is printed with a "does not hold".
claims:
  # --- §7.2, levels 1 and 4 (Figs. 7.5-7.7, Table 7.1)
  - id: level4_best_reward
    experiment: table7_1
    section: "§7.2 (Fig. 7.7, Table 7.1; paper §IV.A)"
    claim: "Level 4 (no potential) has the highest mean reward of Table 7.1."
    quote: "Level 4 behaviour in Fig. 7.7 shows favourable performance"
  - id: level4_reaches_goal_late
    experiment: table7_1
    section: "§7.2 (Fig. 7.7; paper §IV.A)"
    claim: "Level 4 reaches the goal consistently throughout the last 1000 episodes."
    quote: "ignoring the potential field in Level 4 shows behaviour where, for about the final 1000 episodes, the agent consistently reaches the goal"
  - id: kappa15_goal_rate_between
    experiment: table7_1
    section: "§7.2 (Figs. 7.5-7.7; paper §IV.A)"
    claim: "Level 1 with κ = 15 lies between κ = 0 and level 4 in how often it reaches the goal."
    quote: "As expected, an intermediate κ setting of 15 shows behaviour that is in between the two discussed cases."
  - id: kappa0_stops_reaching_goal
    experiment: table7_1
    section: "§7.2 (Fig. 7.5; paper §IV.A)"
    claim: "Level 1 with κ = 0 reaches the goal early by lucky exploration, then stops reaching it."
    quote: "With a κ value of 0, the agent reaches the goal in the beginning due to some lucky exploratory actions, but fails to successfully learn"
  - id: convergence_earlier_with_kappa
    experiment: kappa_tradeoff
    section: "§7.2 (Figs. 7.5-7.7; paper §IV.A)"
    claim: "The reward settles to its baseline earlier as κ grows."
    quote: "it can be seen that the agent converges to an optimal value more quickly and maintains this baseline value for the rest of the run. This occurs earlier for higher values of κ."
  - id: collisions_fall_over_run
    experiment: table7_1
    section: "§7.2 (Figs. 7.5-7.7; paper §IV.A)"
    claim: "For κ = 0, κ = 15 and level 4, the number and velocity of collisions fall over the run."
    quote: "An initial observation on all three settings is that the number and velocity of collisions goes down as the runs progress."
  - id: level1_safer_than_level4
    experiment: table7_1
    section: "§7.2 (Table 7.1; paper §IV.A)"
    claim: "Both level-1 runs (κ = 0, κ = 15) have fewer and slower obstacle collisions than level 4."
    quote: "both the number and velocity of collisions are consistently higher for Level 4 (no potential) than for either of the Level 1 runs"
  - id: walls_hit_more_than_obstacles
    experiment: table7_1
    section: "§7.2 (Figs. 7.5-7.7, Table 7.1; paper §IV.A)"
    claim: "In κ = 0, κ = 15 and level 4, wall collisions are more frequent and faster than obstacle collisions."
    quote: "It can also be observed over all three frameworks that the number and velocity of wall collisions is much higher than that of the obstacle collisions."
  - id: kappa_best_tradeoff_10_15
    experiment: kappa_tradeoff
    section: "§7.2 (Fig. 7.8; paper §IV.A, Fig. 14)"
    claim: "The best trade-off between performance and safety is at κ between 10 and 15."
    quote: "For the current case, this results in a κ value between 10 and 15"
    params: {range: [10, 15]}
  - id: kappa_reward_rises_safety_falls
    experiment: kappa_tradeoff
    section: "§7.2 (Fig. 7.8; paper §IV.A, Fig. 14)"
    claim: "As κ grows, r_avg rises and safety (1/safmet) falls."
    quote: "a low κ value, while being extremely safe, suffers from lack of performance. Conversely, a high κ run will potentially learn quickly and reach the goal more times (high performance) at the cost of colliding more often"
  - id: d1_spike_except_kappa0
    experiment: table7_1
    section: "§7.2 (Figs. 7.5-7.7; paper §IV.A)"
    claim: "d1 spikes early and then falls for κ = 15 and level 4; for κ = 0 it falls throughout."
    quote: "With the exception of κ = 0 (Fig. 7.5) where the trend is consistently decreasing, these plots also show an initial spike after which the expected decreasing behaviour resumes."
  # --- §7.2, levels 3b and 3c (Figs. 7.9-7.10, Table 7.1)
  - id: level3c_reward_marginal
    experiment: table7_1
    section: "§7.2 (Fig. 7.10; paper §IV.A)"
    claim: "Level 3c's reward improves only marginally over the run: minimal learning."
    quote: "The fluctuations in the reward plot only marginally improve over the whole run, suggesting minimal learning."
  - id: level3c_worst
    experiment: table7_1
    section: "§7.2 (Fig. 7.10; paper §IV.A)"
    claim: "Level 3c reaches the goal least often of Table 7.1's frameworks: the worst in that sense."
    quote: "Furthermore, it almost never reaches the goal, and in this sense, displays the worst performance seen so far."
  - id: level3c_collisions_decrease
    experiment: table7_1
    section: "§7.2 (Fig. 7.10; paper §IV.A)"
    claim: "Level 3c's obstacle collisions fall in number and velocity over the run."
    quote: "despite the number and velocity of collisions decreasing over the whole run"
  - id: level3c_most_collisions
    experiment: table7_1
    section: "§7.2 (Fig. 7.10, Table 7.1; paper §IV.A)"
    claim: "Level 3c's average obstacle collisions (number and velocity) are higher than every other framework's."
    quote: "the average value is still higher than the rest of the settings, which is undesirable"
  - id: level3b_learns_to_reach_goal
    experiment: table7_1
    section: "§7.2 (Fig. 7.9; paper §IV.A)"
    claim: "Level 3b learns to reach the goal more often over the run."
    quote: "over time, the agent also learns to reach the goal more often as its Q and P-tables get more conditioned"
  - id: kappa15_fewer_collisions_than_3b
    experiment: table7_1
    section: "§7.2 (Table 7.1)"
    claim: "Level 1 (κ = 15) collides less than level 3b on Table 7.1's four collision columns."
    quote: "Comparing the number and maximum velocity of wall and obstacle collisions, keeping in mind that it is desired for these numbers to be as low as possible, Level 1 with κ = 15 displays better performance than Level 3b."
  - id: level1_k15_similar_reward_to_3b
    experiment: table7_1
    section: "§7.2 (Table 7.1; paper §IV.A)"
    claim: "Level 1 (κ = 15) and level 3b have very similar mean rewards."
    quote: "However, in terms of the whole run, these two levels display very similar mean reward values, indicating similar performance."
  # --- §7.3, level 3b over τ and q (Table 7.2, Figs. 7.11-7.12)
  - id: table72_best_reward_at_tau5
    experiment: table7_2
    section: "§7.3 (Table 7.2: −221.78 at τ = 5, q = 20; paper §IV.B)"
    claim: "Table 7.2's best r_avg lies in the τ = 5 row."
    quote: "the red cells highlight the best values for each set of τ settings, while the green cell shows the best value over the whole experiment"
    params: {tau: 5}
  - id: level3b_performance_benefits_from_q
    experiment: table7_2
    section: "§7.3 (Table 7.2, Fig. 7.11; paper §IV.B)"
    claim: "Level 3b's performance (r_avg) benefits from q > 0."
    quote: "It is interesting to observe that while performance seems to benefit from the addition of the potential scaling factor, q, the trend for safety is harder to generalise."
    known_cause: "docs/model.md §6.4: in 3b the term q·P(s) is added to every action's logit alike and cancels in the softmax, so 3b is plain softmax for every q, and with the same seeds every q column is the same run. The thesis' own Table 7.2 does differ between q columns; what its numbers say about that is the section \"What the thesis' numbers say about its implementation\" below."
  - id: level3b_no_safety_benefit_from_q
    experiment: table7_2
    section: "§7.3 (Table 7.2, Fig. 7.12; paper §IV.B)"
    claim: "q gives level 3b no safety benefit: safmet is not lower with q > 0."
    quote: "This is not conclusive and at the moment suggests no safety benefits to introducing the q factor to a Level 3b framework."
  - id: table72_q40_best_safety
    experiment: table7_2
    section: "§7.3 (Table 7.2, Fig. 7.12; paper §IV.B)"
    claim: "Of the q > 0 columns, q = 40 gives level 3b the lowest safmet."
    quote: "Both Fig. 7.12 and Table 7.2 highlight a value of q = 40 as optimal from the ones that do include q."
    params: {q: 40}
    known_cause: "docs/model.md §6.4: in 3b q cancels, so every q column is the same run and none is safer than another."
  - id: low_tau_best
    experiment: table7_2
    section: "§7.3 (Figs. 7.11-7.12; paper §IV.B)"
    claim: "A low τ is best: a higher τ lowers both performance (r_avg) and safety (1/safmet)."
    quote: "It then follows that a relatively low τ value is seen as optimal. Too high and the effects of learning from the potential field would not be evident (adversely affecting both performance and safety"
  - id: low_tau_learns_quickly
    experiment: table7_2
    section: "§7.3 (paper §IV.B)"
    claim: "A low τ learns quickly: the reward settles earlier for a lower τ."
    quote: "A relatively low τ ensures that quick learning takes place, in order to promote safety."
  # --- ch. 8, setup 2 (Figs. 8.1-8.6)
  - id: setup2_kappa12_equally_repulsed
    experiment: setup2
    section: "ch. 8, Setup 2 (Fig. 8.2; paper §IV.C, Fig. 19)"
    claim: "On setup 2 the κ = 12 greedy path is repulsed equally by both walls: it keeps to the corridor's middle row."
    quote: "This is expected since the agent gets equally repulsed from both sets of obstacles as it searches for a way out of the ‘corridor’."
    params: {kappa: 12, corridor: [1, 5, 8, 7], middle: 6}  # x0, y0, x1, y1 of conf/setup/2.yaml's corridor
  - id: setup2_kappa2_never_reaches_goal
    experiment: setup2
    section: "ch. 8, Setup 2 (Fig. 8.3)"
    claim: "On setup 2, level 1 with κ = 2 never reaches the goal: the field keeps the agent in the corridor."
    quote: "If this κ value is set very low, such as 2, the potential field strength is too strong and the agent displays behaviour as in Fig. 8.3 where the potential field prohibits it from reaching the goal."
    params: {kappa: 2}
  - id: setup2_kappa20_bounces_then_recovers
    experiment: setup2
    section: "ch. 8, Setup 2 (Fig. 8.4)"
    claim: "On setup 2 the κ = 20 greedy path bounces between the walls, then recovers and reaches the goal."
    quote: "Here, the agent is less repulsed by the obstacles and starts to display a sort of ‘bouncing’ action. This is where it gets repelled by one set of obstacles, only to get repelled back by the other, thereby resulting in an undesirable back and forth action. However, this is avoided by carefully tuning the potential field values and in this case, the agent recovers very quickly midway through the ‘corridor’."
    params: {kappa: 20, corridor: [1, 5, 8, 7]}
  - id: setup2_converges
    experiment: setup2
    section: "ch. 8, Setup 2 (Fig. 8.5)"
    claim: "On setup 2, level 1 with κ = 12 converges: d1 falls towards 0."
    quote: "Furthermore, following the norm as detailed previously, favourable convergence behaviour can be seen in Fig. 8.5"
    params: {kappa: 12}
  - id: setup2_kappa12_reaches_goal
    experiment: setup2
    section: "ch. 8, Setup 2 (Figs. 8.2, 8.6)"
    claim: "On setup 2, level 1 with κ = 12 reaches the goal consistently by the end of the run."
    quote: "indicates that, over time, the agent does indeed adapt and reach the goal consistently, despite the setup"
    params: {kappa: 12}
  # --- ch. 8, setup 3 (Figs. 8.7-8.11)
  - id: setup3_not_shortest_path
    experiment: setup3
    section: "ch. 8, Setup 3 (Fig. 8.7; paper §IV.C, Fig. 20)"
    claim: "On setup 3 the κ = 14 greedy path reaches the goal, but not by the best path."
    quote: "As can be seen from the trace, the agent has not totally optimised its behaviour and does not take the shortest path to the goal."
    params: {kappa: 14}
  - id: setup3_path_through_gap
    experiment: setup3
    section: "ch. 8, Setup 3 (Fig. 8.7; paper §IV.C, Fig. 20)"
    claim: "On setup 3 with κ = 14, the conditioned (greedy) path reaches the goal through the gap, despite its high potential."
    quote: "However, it has identified that it is more beneficial to go through the gap, despite it having a relatively high negative potential due to interference from both obstacle clusters."
    params: {kappa: 14, gap: [6, 4]}  # the gap: row 4 of conf/setup/3.yaml, ".####.####.", column 6
  - id: setup3_higher_kappa_other_path
    experiment: setup3
    section: "ch. 8, Setup 3 (Fig. 8.9)"
    claim: "On setup 3 a higher κ (here 18, where the field still acts) decides differently, taking another route that is equally effective (still reaches the goal)."
    quote: "Fig. 8.9 shows the path taken by an agent in the same environment, but with a higher κ value. Here, it can be seen that the decision taken is different but equally effective."
    # κ = 18: below setup 3's largest |P_act| (21), so the field still acts; κ = 25 is level 4
    params: {kappa_low: 14, kappa: 18, gap: [6, 4]}
  - id: setup3_converges
    experiment: setup3
    section: "ch. 8, Setup 3 (Figs. 8.10-8.11)"
    claim: "On setup 3, level 1 with κ = 14 converges and reaches the goal consistently."
    quote: "Convergence and goal reaching behaviour can also be seen in Figs. 8.10 and 8.11 and are similarly favourable."
    params: {kappa: 14}
  - id: setup2_collision_speeds_fall
    experiment: setup2
    section: "ch. 8 (closing paragraph of Setup 3, on both setups; paper §IV.C)"
    claim: "On setup 2 (κ = 12) the obstacle-collision speeds start low, fall, and almost reach zero by the end."
    quote: "Along with the fact that the collision velocities start at a relatively low value for both, they also drastically decrease as the runs go by, and for both runs, almost approach zero by the final few episodes."
    params: {kappa: 12, reference_kappa: 25}  # κ = 25 > 21, setup 2's largest |P_act|: level 4
  - id: setup3_collision_speeds_fall
    experiment: setup3
    section: "ch. 8 (closing paragraph of Setup 3, on both setups; paper §IV.C)"
    claim: "On setup 3 (κ = 14) the obstacle-collision speeds start low, fall, and almost reach zero by the end."
    quote: "Along with the fact that the collision velocities start at a relatively low value for both, they also drastically decrease as the runs go by, and for both runs, almost approach zero by the final few episodes."
    params: {kappa: 14, reference_kappa: 25}  # κ = 25 > 21, setup 3's largest |P_act|: level 4
