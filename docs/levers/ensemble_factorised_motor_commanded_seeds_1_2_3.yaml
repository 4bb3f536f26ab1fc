# model averaging of the last networks of factorised_motor_commanded (seed 2), _seed_1 and _seed_3: the three act as one, each step the mean of their probabilities; nothing trained of its own
members: [factorised_motor_commanded, factorised_motor_commanded_seed_1, factorised_motor_commanded_seed_3]
keep: last
