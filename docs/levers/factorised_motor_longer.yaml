# the training of factorised_motor carried on past its early stop (patience 0: no early stopping) until the loss levels off (less than 2% lower over 100 epochs) or epoch 2200, its last network kept: do the trained actions gain from a closer fit?
continues: factorised_motor
patience: 0
keep: last
