# the recipe (factorised_language_command_seed_2, its last network kept) with larger context layers, 240 fast and 100 slow units (120 and 50 in the recipe): a closer fit of the trained motions, as the paper's sweep says
language_code: factorised
command_every_step: true
seed: 2
n_fast: 240
n_slow: 100
keep: last
