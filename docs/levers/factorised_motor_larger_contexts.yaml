# the factorised motor code (factorised_motor) with larger context layers, 240 fast and 100 slow units (120 and 50 in the recipe): now that the loss sees every joint, does more capacity fit the trained motions closer?
language_code: factorised
command_every_step: true
seed: 2
motor_code: factorised
n_fast: 240
n_slow: 100
keep: last
