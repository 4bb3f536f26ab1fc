# model averaging of the last networks (keep: last) of factorised_language_command_seed_1 and _seed_2: the two act as one, each step the mean of their probabilities
members: [factorised_language_command_seed_1, factorised_language_command_seed_2]
keep: last
