# input noise: a drift of RMS 0.01 added to the fed-back torso and arm joints at every step in training, drawn anew each epoch
input_noise: 0.01
