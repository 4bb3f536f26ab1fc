# the factorised motor code (factorised_motor) from another initialisation and minibatch order (seed 1), for its spread over seeds; as factorised_motor: a 1-D SOM of 16 units per torso and arm joint, a softmax each (560 units), in place of the paper's one 24x24 map of all 35, on which most directions of the posture barely change the code, so that the loss sees every joint's error
language_code: factorised
command_every_step: true
seed: 1
motor_code: factorised
keep: last
