# factorised_motor_commanded from a third initialisation and minibatch order (seed 3), for its spread over seeds and as a third member of their ensemble
language_code: factorised
command_every_step: true
seed: 3
motor_code: factorised
joints: commanded
keep: last
