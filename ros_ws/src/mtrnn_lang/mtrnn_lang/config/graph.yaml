# The default graph of `mtrnn-lang bringup`: one entry per node, each started in
# its own process with this file as its --params-file.
command_parser:
  ros__parameters:
    dictionary: 9x9        # 9x9 or 3x3 (paper table "Dictionaries of verbs and nouns")
    dictionary_file: ''    # '' = the bundled data/dictionary.yaml; or a path to your own
icub_sim_bridge:
  ros__parameters:
    gui: false               # true opens the pybullet window
    real_time_factor: 1.0    # simulated seconds per wall second; 0 = as fast as possible
    object: ball             # tractor hammer ball bus modi car cup cubes spiky
    location: 2              # 0-5: three on the robot's right (0 outermost), three on its left
    seed: 0                  # object placement jitter
    track: ''                # '' = look at the noun of the latest accepted command
    tracker_rate_hz: 10.0
    camera_rate_hz: 0.0      # > 0 publishes /camera/image_raw
    visual: box              # box (fast) or mesh (the iCub's own meshes, slower camera)
# Spoken commands (offline pocketsphinx, grammar from the dictionary) -> /command; uncomment to hear them:
# speech:
#   ros__parameters: {wav_file: '', microphone: true, confidence_threshold: 0.5, dictionary: 9x9, dictionary_file: ''}
# Nodes that need a trained run join the graph when you have one (`mtrnn-lang train --out runs/set1`):
# som_encoder:
#   ros__parameters: {codec_file: runs/set1/codec.npz}      # /joint_states + /semantic_command -> /som/code
# som_decoder:
#   ros__parameters: {codec_file: runs/set1/codec.npz}      # /mtrnn/output -> /joint_trajectory
# mtrnn_controller:
#   ros__parameters: {checkpoint: runs/set1/checkpoint.pt, fixation_timeout: 5.0, feedback_joint_states: false}
# recorder:
#   ros__parameters: {out: recordings, name: '', duration: 0.0}   # records the graph to a bag
