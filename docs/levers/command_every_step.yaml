# the command is an input at every step, not only the first
command_every_step: true
