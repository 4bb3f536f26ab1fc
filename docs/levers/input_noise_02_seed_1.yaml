# input noise of RMS 0.02 (input_noise_02) from another initialisation and minibatch order (seed 1), for its spread over seeds
input_noise: 0.02
seed: 1
