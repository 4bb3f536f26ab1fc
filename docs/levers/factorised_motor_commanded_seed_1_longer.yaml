# the training of factorised_motor_commanded_seed_1 carried on past its early stop (patience 0: no early stopping) until the loss levels off (less than 2% lower over 100 epochs) or epoch 2200, its last network kept: with the commanded targets, do the trained actions gain from a closer fit as the measured joints' did (factorised_motor_longer)?
continues: factorised_motor_commanded_seed_1
patience: 0
keep: last
