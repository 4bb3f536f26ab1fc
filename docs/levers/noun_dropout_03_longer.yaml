# the training of noun_dropout_03 carried on past the loss rule's stop (stop_relative 0: with the noun withheld the loss is noisier and levelled off by that rule at epoch 471, where the recipe trained 1300) until the validation RMS has not fallen for 8 checks, as the recipe's training ends
continues: noun_dropout_03
stop_relative: 0
