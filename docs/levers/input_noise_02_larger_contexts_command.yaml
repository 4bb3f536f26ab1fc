# input noise of RMS 0.02 with larger context layers (240 fast, 100 slow) and the command at every step: the levers that helped, together
input_noise: 0.02
n_fast: 240
n_slow: 100
command_every_step: true
