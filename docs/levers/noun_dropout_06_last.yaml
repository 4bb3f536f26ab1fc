# the network of noun_dropout_06 at the end of its training (keep: last), as make train keeps the recipe's
trained_as: noun_dropout_06
keep: last
