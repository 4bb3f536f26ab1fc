# the factorised language code with the command at every step (factorised_language_command) from a third initialisation and minibatch order (seed 2), for its spread over seeds
language_code: factorised
command_every_step: true
seed: 2
