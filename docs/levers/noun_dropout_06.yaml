# the recipe (factorised_language_command_seed_2) with noun dropout 0.6, twice noun_dropout_03's share, and without the loss rule's stop (stop_relative 0; noun_dropout_03_longer): training ends when the validation RMS has not fallen for 8 checks
language_code: factorised
command_every_step: true
seed: 2
noun_dropout: 0.6
stop_relative: 0
