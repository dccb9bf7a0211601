# Level 1 (§III.B, §5.2.1): where |P_act| >= kappa the potential action overrides Q and
# epsilon; elsewhere epsilon-greedy on Q. kappa is the top-level key `kappa`.
name: "1"
