# the network of factorised_language_command_seed_2 at the end of its training (keep: last; early stopping ended it 400 epochs after the lowest validation RMS) rather than at that lowest
trained_as: factorised_language_command_seed_2
keep: last
