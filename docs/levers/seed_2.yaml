# the recipe from another initialisation and minibatch order (seed 2), for the spread over seeds
seed: 2
