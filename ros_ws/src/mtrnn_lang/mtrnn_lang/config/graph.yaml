# The default graph of `mtrnn-lang bringup` (and of launch/graph.launch.py): a ROS 2 params file,
# one entry per node, each started in its own process. Beside ros__parameters, `respawn: true`
# tells the launcher to restart a node that dies (respawn_delay s later, at most respawn_max times).
/**:
  ros__parameters:
    use_sim_time: true       # every node runs on the simulator's /clock (the bridge makes it)
command_parser:
  respawn: true
  ros__parameters:
    dictionary: 9x9          # 9x9 or 3x3 (paper table "Dictionaries of verbs and nouns")
    dictionary_file: ''      # '' = the bundled data/dictionary.yaml; or a path to your own
icub_sim_bridge:
  respawn: true
  ros__parameters:
    gui: false               # true opens the pybullet window
    real_time_factor: 1.0    # simulated seconds per wall second; 0 = as fast as possible
    object: ball             # tractor hammer ball bus modi car cup cubes spiky
    location: 4              # 0-5: three on the robot's right (0 outermost), three on its left
    seed: 0                  # object placement jitter
    track: ''                # '' = look at the noun of the latest accepted command
    tracker_rate_hz: 10.0
    camera_rate_hz: 0.0      # > 0 publishes /camera/image_raw
    visual: box              # box (fast) or mesh (the iCub's own meshes, slower camera)
mtrnn_controller:
  respawn: true
  ros__parameters:
    checkpoint: ''           # '' = the network shipped with the package; or RUN/checkpoint.pt of `mtrnn-lang train`
    fixation_timeout: 5.0    # seconds of /clock to wait for the tracker to fixate the object
    feedback_joint_states: false
    dictionary: 9x9
# Spoken commands (offline pocketsphinx, grammar from the dictionary) -> /command; uncomment to hear them:
# speech:
#   ros__parameters: {wav_file: '', microphone: true, confidence_threshold: -1.0, min_posterior: -1.0, acoustic_model: adapted, listener: net, dictionary: 9x9, dictionary_file: ''}
# The SOM codec as nodes, for a network of your own that publishes /mtrnn/output:
# som_encoder:
#   ros__parameters: {codec_file: runs/set1/codec.npz}      # /joint_states + /semantic_command -> /som/code
# som_decoder:
#   ros__parameters: {codec_file: runs/set1/codec.npz}      # /mtrnn/output -> /joint_trajectory
# Record the graph to a bag that `mtrnn-lang train --data` reads:
# recorder:
#   ros__parameters: {out: recordings, name: '', duration: 0.0}
