# the recipe (factorised_motor) trained on the torso and arm targets the teacher commanded (its /joint_trajectory) in place of the joints measured after each tick: the network's outputs are published as targets, and the teacher's targets go on where contact stops the joints (a pull's hook pressed below the surface it rakes, a grasp's fingers past the object), which the measured joints never show: replayed as targets (`dataset sensitivity --sigmas 0 --locations 1 4 --joints measured` or `commanded`), the measured joints achieve 82% of those pulls, the commanded 100%
language_code: factorised
command_every_step: true
seed: 2
motor_code: factorised
joints: commanded
keep: last
