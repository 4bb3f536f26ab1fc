# the recipe from another initialisation and minibatch order (seed 1), for the spread over seeds
seed: 1
