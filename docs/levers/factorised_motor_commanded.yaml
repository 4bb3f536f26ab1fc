# the recipe (factorised_motor) trained on the torso and arm targets the teacher commanded (its /joint_trajectory) in place of the joints measured after each tick: the network's outputs are published as targets, and an arm sent the measured joints lags a tick behind the teacher's (replaying a pull's measured joints achieves fewer pulls than the teacher), while one sent the commanded targets moves as the teacher's did
language_code: factorised
command_every_step: true
seed: 2
motor_code: factorised
joints: commanded
keep: last
