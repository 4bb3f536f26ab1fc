# the recipe (factorised_language_command_seed_2, its last network kept) with a factorised motor code: a 1-D SOM of 16 units per torso and arm joint, a softmax each (560 units), in place of the paper's one 24x24 map of all 35, on which most directions of the posture barely change the code, so that the loss sees every joint's error
language_code: factorised
command_every_step: true
seed: 2
motor_code: factorised
keep: last
