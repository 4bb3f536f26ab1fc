"""Learning: the MTRNN and the baselines, its training pass (BPTT, fused kernel), checkpoints, the
training recipe and loop, and closed-loop rollouts. No ROS."""
