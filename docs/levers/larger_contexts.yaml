# larger context layers: 240 fast and 100 slow units (120 and 50 in the recipe)
n_fast: 240
n_slow: 100
