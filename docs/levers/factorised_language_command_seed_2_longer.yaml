# the training of factorised_language_command_seed_2 carried on past its early stop (patience 0: no early stopping) until the loss levels off (less than 2% lower over 100 epochs) or epoch 2200, its last network kept: is the recipe undertrained?
continues: factorised_language_command_seed_2
patience: 0
keep: last
