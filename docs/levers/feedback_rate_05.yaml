# feedback rate 0.5 in training (0.1 in the recipe): half the input is the demonstration, for running on measured joints
feedback_rate: 0.5
