# factorised_motor_commanded_seed_3 (the same seed) trained on a recording in which the teacher did again each demonstration that failed its verb's criterion, until it achieved it (cp -r data/demos data/demos_redo; record --out data/demos_redo --redo 5: 486/486 achieved, where 4 failed, two of them the hammer's grasps at locations 0 and 2, which the network otherwise learns to fail)
language_code: factorised
command_every_step: true
seed: 3
motor_code: factorised
joints: commanded
keep: last
data: data/demos_redo
