# the factorised language code with the command at every step (factorised_language_command) from another initialisation and minibatch order (seed 1), for its spread over seeds
language_code: factorised
command_every_step: true
seed: 1
