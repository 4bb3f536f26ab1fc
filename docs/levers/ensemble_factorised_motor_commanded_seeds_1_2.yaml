# model averaging of the last networks of factorised_motor_commanded (seed 2) and factorised_motor_commanded_seed_1: the two act as one, each step the mean of their probabilities; nothing trained of its own
members: [factorised_motor_commanded, factorised_motor_commanded_seed_1]
keep: last
