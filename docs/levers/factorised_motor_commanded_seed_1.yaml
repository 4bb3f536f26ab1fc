# factorised_motor_commanded from another initialisation and minibatch order (seed 1), for its spread over seeds: the recipe learning the teacher's commanded torso and arm targets
language_code: factorised
command_every_step: true
seed: 1
motor_code: factorised
joints: commanded
keep: last
