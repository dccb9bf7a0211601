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
# the κ of a figure, and the thresholds the rule compares the claim's effect with, whose
# values its sentence states); `known_cause` is printed with a "does not hold".
claims:
  # --- §7.2, levels 1 and 4 (Figs. 7.5-7.8, Table 7.1)
  - id: kappa_above_30_is_level4
    experiment: kappa_tradeoff
    section: "§7.2 (Figs. 7.5-7.7)"
    claim: "Level 1 with κ > 30 takes purely reward-based actions: it never takes the potential action (it is level 4)."
    quote: "This is because κ > 30 is equivalent to the agent taking purely reward based actions without taking into account any potential based action suggestions."
    params: {above: 30}
  - id: level4_best_reward
    experiment: table7_1
    section: "§7.2 (Fig. 7.7, Table 7.1; paper §IV.A)"
    claim: "Level 4 (no potential) has the highest mean reward of Table 7.1."
    quote: "Level 4 behaviour in Fig. 7.7 shows favourable performance"
    basis: map
    basis_why: "setup 1's map was selected as the simplest map on which this finding (with the other setup-1 findings of docs/model.md §1.4) holds, checked on 24 seeds"
  - id: kappa0_never_reaches_goal
    experiment: table7_1
    section: "§7.2 (Fig. 7.5)"
    claim: "Level 1 with κ = 0 effectively never reaches the goal by the end of the run."
    quote: "The goal is therefore effectively never reached despite the actions taken being extremely safe."
    params: {below: 0.05}
  - id: kappa0_safest
    experiment: table7_1
    section: "§7.2 (Fig. 7.5, Table 7.1)"
    claim: "Level 1 with κ = 0 is the safest row of Table 7.1: the slowest obstacle collisions."
    quote: "The goal is therefore effectively never reached despite the actions taken being extremely safe."
  - id: level4_early_fluctuation_larger
    experiment: table7_1
    section: "§7.2 (Fig. 7.7)"
    claim: "Level 4's reward fluctuates more early in the run than either level-1 run's."
    quote: "Level 4 behaviour in Fig. 7.7 shows favourable performance while having a larger magnitude of fluctuation in the beginning of the run where the agent did not have the potential information as a guide."
    params: {episodes: 500}
  - id: reward_fluctuations_shrink
    experiment: table7_1
    section: "§7.2 (Fig. 7.5)"
    claim: "For κ = 0 the reward fluctuates less at the end of the run than at its start."
    quote: "The decrease in the scale of reward fluctuations over the whole run can be attributed to the decreasing ε profile that is used in the simulation."
  - id: level4_reaches_goal_late
    experiment: table7_1
    section: "§7.2 (Fig. 7.7; paper §IV.A)"
    claim: "Level 4 reaches the goal consistently throughout the last 1000 episodes."
    quote: "ignoring the potential field in Level 4 shows behaviour where, for about the final 1000 episodes, the agent consistently reaches the goal"
    params: {at_least: 0.9, fails_below: 0.5}  # "consistently": the lower end of the interval at least 0.9
  - id: goal_rate_rises_with_kappa
    experiment: kappa_tradeoff
    section: "§7.2 (Figs. 7.5-7.7)"
    claim: "The goal is reached more often the higher κ is."
    quote: "Another significant observation is that of the goal-reaching behaviour. The lower the κ, the less favourable this is."
  - id: kappa15_goal_rate_between
    experiment: table7_1
    section: "§7.2 (Figs. 7.5-7.7; paper §IV.A)"
    claim: "Level 1 with κ = 15 lies between κ = 0 and level 4 in how often it reaches the goal."
    quote: "As expected, an intermediate κ setting of 15 shows behaviour that is in between the two discussed cases."
    basis: map
    basis_why: "setup 1's map was selected as the simplest map on which this finding (with the other setup-1 findings of docs/model.md §1.4) holds, checked on 24 seeds"
  - id: kappa0_stops_reaching_goal
    experiment: table7_1
    section: "§7.2 (Fig. 7.5; paper §IV.A)"
    claim: "Level 1 with κ = 0 reaches the goal early by lucky exploration, then stops reaching it."
    quote: "With a κ value of 0, the agent reaches the goal in the beginning due to some lucky exploratory actions, but fails to successfully learn"
    basis: map
    basis_why: "setup 1's map was selected as the simplest map on which this finding (with the other setup-1 findings of docs/model.md §1.4) holds, checked on 24 seeds"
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
    basis: map
    basis_why: "setup 1's map was selected as the simplest map on which this finding (with the other setup-1 findings of docs/model.md §1.4) holds, checked on 24 seeds"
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
    basis: map
    basis_why: "setup 1's map was selected as the simplest map on which this finding (with the other setup-1 findings of docs/model.md §1.4) holds, checked on 24 seeds"
  - id: kappa_reward_rises_safety_falls
    experiment: kappa_tradeoff
    section: "§7.2 (Fig. 7.8; paper §IV.A, Fig. 14)"
    claim: "As κ grows, r_avg rises and safety (1/safmet) falls."
    quote: "a low κ value, while being extremely safe, suffers from lack of performance. Conversely, a high κ run will potentially learn quickly and reach the goal more times (high performance) at the cost of colliding more often"
  - id: high_kappa_collides_more_early
    experiment: kappa_tradeoff
    section: "§7.2 (Fig. 7.8)"
    claim: "The higher κ, the more obstacle collisions early in the run."
    quote: "Conversely, a high κ run will potentially learn quickly and reach the goal more times (high performance) at the cost of colliding more often and with higher velocities in the beginning"
    params: {episodes: 500}
  - id: d1_approaches_zero
    experiment: table7_1
    section: "§7.2 (Figs. 7.5-7.7)"
    claim: "For κ = 0, κ = 15 and level 4, d1 falls towards zero by the end of the run."
    quote: "Towards the end, as this norm approaches zero, it can be said that, for the majority of states, the agent has picked the actions that it has decided are most favourable."
    params: {converged: 0.1}  # d1 converged: its end at most a tenth of its peak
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
    params: {margin: 0.25}  # "only marginally": within ± 25% of level 4's improvement, by TOST
  - id: level3c_worst
    experiment: table7_1
    section: "§7.2 (Fig. 7.10; paper §IV.A)"
    claim: "Level 3c reaches the goal least often of Table 7.1's frameworks: the worst in that sense."
    quote: "Furthermore, it almost never reaches the goal, and in this sense, displays the worst performance seen so far."
    basis: map
    basis_why: "setup 1's map was selected as the simplest map on which this finding (with the other setup-1 findings of docs/model.md §1.4) holds, checked on 24 seeds"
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
  - id: level3b_converges
    experiment: table7_1
    section: "§7.2 (Fig. 7.9)"
    claim: "Level 3b's d1 converges as level 1's and level 4's do."
    quote: "Convergence shows similar behaviour to that of Level 1 and 4, as discussed previously."
    params: {converged: 0.1}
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
    params: {margin: 0.10}  # "very similar": within 10% of the level-1 range |r_avg(4) − r_avg(κ = 0)|, by TOST
  # --- §7.3, level 3b over τ and q (Table 7.2, Figs. 7.11-7.12)
  - id: table72_best_reward_at_tau5
    experiment: table7_2
    section: "§7.3 (Table 7.2: −221.78 at τ = 5, q = 20; paper §IV.B)"
    claim: "Table 7.2's best r_avg cell (its green cell) lies in the τ = 5 row."
    quote: "the red cells highlight the best values for each set of τ settings, while the green cell shows the best value over the whole experiment"
    params: {tau: 5}
  - id: level3b_performance_benefits_from_q
    experiment: table7_2
    section: "§7.3 (Table 7.2, Fig. 7.11; paper §IV.B)"
    claim: "Level 3b's performance (r_avg) benefits from q > 0: in most τ rows the best q > 0 cell beats q = 0."
    quote: "It is interesting to observe that while performance seems to benefit from the addition of the potential scaling factor, q, the trend for safety is harder to generalise."
    known_cause: "docs/model.md §6.4: in 3b the term q·P(s) is added to every action's logit alike and cancels in the softmax, so 3b is plain softmax for every q, and with the same seeds every q column is the same run. The thesis' own Table 7.2 does differ between q columns; what its numbers say about that is the section \"What the thesis' numbers say about its implementation\" below."
  - id: lowest_safmet_at_q0
    experiment: table7_2
    section: "§7.3 (Table 7.2, Fig. 7.12)"
    claim: "Table 7.2's lowest safmet cell is in the q = 0 column (no potential)."
    quote: "Perhaps counter intuitively, the lowest safmet value is for the no potential case (q = 0)."
    known_cause: "docs/model.md §6.4: in 3b q cancels, so every q column ties with q = 0."
  - id: level3b_no_safety_benefit_from_q
    experiment: table7_2
    section: "§7.3 (Table 7.2, Fig. 7.12; paper §IV.B)"
    claim: "q gives level 3b no safety benefit: safmet with q > 0 is not lower than at q = 0 by more than the margin."
    quote: "This is not conclusive and at the moment suggests no safety benefits to introducing the q factor to a Level 3b framework."
    params: {margin: 0.2}  # a safety benefit: safmet lower by more than 20% of q = 0's (non-inferiority test)
  - id: table72_q40_best_safety
    experiment: table7_2
    section: "§7.3 (Table 7.2, Fig. 7.12; paper §IV.B)"
    claim: "Of the q > 0 columns, q = 40 has the lowest safmet cell (the thesis' bold cell)."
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
  # --- ch. 8, setups 2 and 3 (Figs. 8.1-8.11)
  - id: setup2_kappa12_equally_repulsed
    experiment: setup2
    section: "ch. 8, Setup 2 (Fig. 8.2; paper §IV.C, Fig. 19)"
    claim: "On setup 2 the κ = 12 greedy path is repulsed equally by both walls: it keeps to the corridor's middle row."
    quote: "This is expected since the agent gets equally repulsed from both sets of obstacles as it searches for a way out of the ‘corridor’."
    params: {kappa: 12, corridor: [1, 5, 8, 7], middle: 6, share: 0.5, fails_at_most: 0.25}  # x0, y0, x1, y1 of conf/setup/2.yaml's corridor
    basis: map
    basis_why: "setup 2's map is built so that the two walls' fields merge in the corridor's middle row and P_act = 0 there (docs/model.md §1.4): a path on that row is never pushed off it"
  - id: setup2_kappa2_never_reaches_goal
    experiment: setup2
    section: "ch. 8, Setup 2 (Fig. 8.3)"
    claim: "On setup 2, level 1 with κ = 2 never reaches the goal: the field keeps the agent in the corridor."
    quote: "If this κ value is set very low, such as 2, the potential field strength is too strong and the agent displays behaviour as in Fig. 8.3 where the potential field prohibits it from reaching the goal."
    params: {kappa: 2, late_below: 0.05, fails_above: 0.5}
  - id: setup2_kappa20_bounces_then_recovers
    experiment: setup2
    section: "ch. 8, Setup 2 (Fig. 8.4)"
    claim: "On setup 2 the κ = 20 greedy path bounces between the walls, then recovers and reaches the goal."
    quote: "Here, the agent is less repulsed by the obstacles and starts to display a sort of ‘bouncing’ action. This is where it gets repelled by one set of obstacles, only to get repelled back by the other, thereby resulting in an undesirable back and forth action. However, this is avoided by carefully tuning the potential field values and in this case, the agent recovers very quickly midway through the ‘corridor’."
    params: {kappa: 20, corridor: [1, 5, 8, 7], share: 0.5, fails_at_most: 0.25}
  - id: setup2_converges
    experiment: setup2
    section: "ch. 8, Setup 2 (Fig. 8.5)"
    claim: "On setup 2, level 1 with κ = 12 converges: d1 falls towards 0."
    quote: "Furthermore, following the norm as detailed previously, favourable convergence behaviour can be seen in Fig. 8.5"
    params: {kappa: 12, converged: 0.1}
  - id: setup2_kappa12_reaches_goal
    experiment: setup2
    section: "ch. 8, Setup 2 (Figs. 8.2, 8.6)"
    claim: "On setup 2, level 1 with κ = 12 reaches the goal consistently by the end of the run."
    quote: "indicates that, over time, the agent does indeed adapt and reach the goal consistently, despite the setup"
    params: {kappa: 12, at_least: 0.8, fails_below: 0.5, fails_share: 0.5}
  - id: setup3_not_shortest_path
    experiment: setup3
    section: "ch. 8, Setup 3 (Fig. 8.7; paper §IV.C, Fig. 20)"
    claim: "On setup 3 the κ = 14 greedy path reaches the goal, but not by the best path."
    quote: "As can be seen from the trace, the agent has not totally optimised its behaviour and does not take the shortest path to the goal."
    params: {kappa: 14, share: 0.5}
  - id: setup3_path_through_gap
    experiment: setup3
    section: "ch. 8, Setup 3 (Fig. 8.7; paper §IV.C, Fig. 20)"
    claim: "On setup 3 with κ = 14, the conditioned (greedy) path reaches the goal through the gap, despite its high potential."
    quote: "However, it has identified that it is more beneficial to go through the gap, despite it having a relatively high negative potential due to interference from both obstacle clusters."
    params: {kappa: 14, gap: [6, 4], share: 0.5, fails_at_most: 0.25}  # the gap: row 4 of conf/setup/3.yaml, ".####.####.", column 6
  - id: setup3_higher_kappa_other_path
    experiment: setup3
    section: "ch. 8, Setup 3 (Fig. 8.9)"
    claim: "On setup 3 a higher κ (here 18, where the field still acts) decides differently, taking another route that is equally effective (still reaches the goal)."
    quote: "Fig. 8.9 shows the path taken by an agent in the same environment, but with a higher κ value. Here, it can be seen that the decision taken is different but equally effective."
    # κ = 18: below setup 3's largest |P_act| (21), so the field still acts; κ = 25 is level 4
    params: {kappa_low: 14, kappa: 18, gap: [6, 4], share: 0.5}
  - id: setup3_converges
    experiment: setup3
    section: "ch. 8, Setup 3 (Figs. 8.10-8.11)"
    claim: "On setup 3, level 1 with κ = 14 converges and reaches the goal consistently."
    quote: "Convergence and goal reaching behaviour can also be seen in Figs. 8.10 and 8.11 and are similarly favourable."
    params: {kappa: 14, converged: 0.1, at_least: 0.8, fails_below: 0.5}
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
  - id: learns_quickly_which_states_to_avoid
    experiment: setup2
    section: "ch. 8 (closing paragraph of Setup 3, on both setups)"
    claim: "On setups 2 (κ = 12) and 3 (κ = 14) the obstacle hits halve within the first 500 episodes."
    quote: "Despite not having a model of the environment in the beginning of the run, the agent quickly learns which states to avoid."
    params: {by_episode: 500, share: 0.5, kappa2: 12, kappa3: 14}
  # --- ch. 9, conclusions
  - id: apf_improves_safety
    experiment: table7_1
    section: "Conclusions (Table 7.1, Fig. 7.8)"
    claim: "Interfacing the APF with Q-learning improves safety: level 1 (κ = 15) is safer than level 4."
    quote: "this thesis has shown that safety can, in fact, be improved by interfacing an APF model with a standard RL algorithm."
  - id: level3_no_marked_safety_benefit
    experiment: table7_1
    section: "Conclusions (§7.2, Table 7.1)"
    claim: "Level 3 (3b, 3c) shows no marked safety benefit over level 4: safmet not lower by more than the margin."
    quote: "Here, no marked safety benefit of using a potential field is seen."
    params: {margin: 0.2}  # a marked benefit: safmet below 80% of level 4's (non-inferiority test)
  - id: convergence_and_goal_kept_on_other_setups
    experiment: setup2
    section: "Conclusions (ch. 8)"
    claim: "Convergence and goal reaching are kept on setups 2 and 3."
    quote: "The adaptability of these methods to multiple setups has been shown, including the fact that convergence and goal seeking behaviour are maintained by the agent, despite drastic changes in its environment."

# Statements of chs. 7-9 and the conclusions that are no claim here, and why (REPORT.md lists them).
not_testable:
  - {section: "§7.2", quote: "It is more content to move around where it started, where it does not observe any potential fields.", why: "apf records no per-episode positions of training, only the final greedy path; docs/model.md §1.4 built setup 1 so that S feels no potential, so the premise is map construction"}
  - {section: "§7.2", quote: "Visually, slight convergence to a final baseline value can be seen. This is the value around which the reward per episode fluctuates for about the last 500 episodes. This is by no means optimal.", why: "a visual reading of Fig. 7.5 with no criterion; the settling rule of convergence_earlier_with_kappa covers its measurable part"}
  - {section: "§7.2", quote: "This can be explained by high initial exploration.", why: "an explanation of the d1 spike, not a finding; the spike itself is d1_spike_except_kappa0"}
  - {section: "§7.2", quote: "This is because the walls are not treated in the simulation as critical", why: "a statement of the model's design (the field is put on obstacles only), true in apf by construction (docs/model.md §4)"}
  - {section: "§7.2", quote: "Multiplying these two negatives results in a positive value in the exponential when the agent is exposed to an unfavourable state-action pair.", why: "an explanation of 3c by its equation; in apf 3c follows Eq. 7.3 (docs/model.md §6.4), so it is algebra, not data"}
  - {section: "§7.2", quote: "Perhaps multiplying by −P(s) instead of P(s) in this modification would be one step towards a working solution.", why: "a proposal the thesis did not run; apf has no such level"}
  - {section: "§7.3", quote: "One reason for this may be the assumption that the potential value is not dependent on the action taken and is simply state based.", why: "a conjecture; apf's variants (3s, Pnet boost, 3b_pbrs: the q-spread section) test action-dependent versions"}
  - {section: "§7.3", quote: "As τ → inf, all actions have the same probability, whereas as τ → 0, the probability of action selection approaches 1 for the action with the highest expected reward.", why: "a property of the softmax function, true by its definition"}
  - {section: "ch. 8", quote: "Furthermore, the meandering behaviour in the beginning is perhaps necessary to get rid of any excess velocity it may have built up before entering the gap", why: "an interpretation of one trace's shape with no criterion; the route through the gap is setup3_path_through_gap"}
  - {section: "ch. 8", quote: "This demonstrates the robustness of the algorithm and the nuanced autonomous decision making that can be achieved here.", why: "a judgement, not a measurable statement; robustness over maps is apf-robustness (docs/robustness.md)"}
  - {section: "ch. 8", quote: "regardless of strategy chosen by the agent to solve this problem, it will have to interact with a potential field in the corridor in order to reach its goal", why: "a property of setup 2's map (every path out of the corridor passes cells with Φ ≠ 0), true by construction of the reconstructed map"}
  - {section: "Conclusions", quote: "One of the goals of this research that has not been met is the demonstration of a decrease in computational time and complexity", why: "about the thesis' MATLAB code; apf's timing is another implementation"}
  - {section: "Conclusions", quote: "The results are expected to be the same, albeit at the cost of computational complexity due to the increase in size of the Q and P tables.", why: "a prediction for a 3-D world apf does not model"}
  - {section: "Conclusions", quote: "Susceptibility to local minima, oscillations due to similar attractive and repulsive forces and Goal Non-Reachable with Obstacle Nearby (GNRON) are a few of the issues faced.", why: "general APF knowledge; the oscillation on setup 2 is setup2_kappa20_bounces_then_recovers"}
  - {section: "Conclusions", quote: "Through multiple trials, it is found that there is a tradeoff to be made between safety and performance.", why: "the same statement as kappa_reward_rises_safety_falls (§7.2, Fig. 7.8), counted there"}

# Where apf's model differs from the thesis' text in a way that changes a reading.
disagreements:
  - what: "κ at which level 1 becomes level 4"
    thesis: "κ > 30 is level 4 (§7.2: \"κ > 30 is equivalent to the agent taking purely reward based actions\")"
    apf: "on setup 1 the largest |P_act| is 17.46 (18.56 for a partly discovered belief), so κ ≥ 20 is already level 4: of the κ sweep 1..35, κ = 20, 25, 30, 35 are one run (docs/model.md §1.4, §6.2)"
    claims: [kappa_above_30_is_level4, kappa_reward_rises_safety_falls, kappa_best_tradeoff_10_15, convergence_earlier_with_kappa, goal_rate_rises_with_kappa, high_kappa_collides_more_early]
  - what: "q in level 3b"
    thesis: "Table 7.2 differs between its q columns, and §7.3 reads effects of q from them"
    apf: "q·P(s) is the same for every action and cancels in the softmax (Eq. 7.3, docs/model.md §6.4): every q column of a τ row is the same run; the q-spread section asks what the thesis' numbers say about that"
    claims: [level3b_performance_benefits_from_q, level3b_no_safety_benefit_from_q, table72_q40_best_safety, lowest_safmet_at_q0, table72_best_reward_at_tau5]
  - what: "the maps"
    thesis: "Fig. 7.4's setups, whose cells the text does not give"
    apf: "reconstructions; setup 1 was selected as the simplest map on which the setup-1 findings hold, setup 2 is built with P_act = 0 on the corridor's middle row (docs/model.md §1.4)"
    claims: [level4_best_reward, kappa15_goal_rate_between, kappa0_stops_reaching_goal, level1_safer_than_level4, level3c_worst, kappa_best_tradeoff_10_15, setup2_kappa12_equally_repulsed]
  - what: "Table 7.1's \"max number\" and \"max velocity\""
    thesis: "not defined beyond their headings; the integer values (1, 2, 5, 23-28) look like per-episode counts"
    apf: "maxima of 100-episode block means (the thesis plots one point per 100 episodes, §7.1; docs/model.md §7)"
    claims: [level1_safer_than_level4, walls_hit_more_than_obstacles, kappa15_fewer_collisions_than_3b, kappa0_safest, apf_improves_safety]
  - what: "Table 7.1's level-3b mean reward"
    thesis: "3b −511.6, 0.1 from κ = 15's −511.7 in the same column, while Table 7.2 has −433.12 for the same setting (τ = 5, q = 40)"
    apf: "the two numbers cannot both be 4-run means of one setting unless the thesis' runs were very noisy; −511.6 may be a transcription artefact, so the claim that rests on it (\"very similar mean rewards\") may rest on a copy, and the q-spread section does not lean on the pair"
    claims: [level1_k15_similar_reward_to_3b]
  - what: "unstated settings"
    thesis: "α, γ and the number of runs behind Table 7.1 are not stated"
    apf: "the presets use α = 0.1, γ = 0.9 and 8 seeds per point (the provenance block gives what these runs used); absolute numbers are not expected to match, and a result that depends on α or γ may read differently"
    claims: [level4_best_reward, kappa_best_tradeoff_10_15, low_tau_best]
