# model averaging: the networks of factorised_language_command_seed_1 and _seed_2 act as one, each step the mean of their probabilities (learning/ensemble.py); nothing trained of its own
members: [factorised_language_command_seed_1, factorised_language_command_seed_2]
