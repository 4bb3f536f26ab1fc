# the recipe (factorised_language_command_seed_2, its last network kept) trained fully closed loop, feedback rate 0 (0.1 in the recipe): every input the network's own prediction, as it runs
language_code: factorised
command_every_step: true
seed: 2
feedback_rate: 0.0
keep: last
