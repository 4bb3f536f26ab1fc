# the recipe (factorised_language_command_seed_2) with noun dropout 0.3: each epoch the noun is withheld from the input of 30% of the training sequences (its code uniform), so the network learns each verb's motion at each location apart from the noun, which changes it little (learning/noun_dropout.py)
language_code: factorised
command_every_step: true
seed: 2
noun_dropout: 0.3
