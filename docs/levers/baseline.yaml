# the paper-faithful recipe: `mtrnn-lang train` without --config, shipped until the factorised code with the command at every step (`make train`'s RECIPE) did better
