# larger context layers (240 fast, 100 slow) and the command at every step, the two levers that helped trained actions
n_fast: 240
n_slow: 100
command_every_step: true
