# The default graph of `mtrnn-lang bringup`: one entry per node, each started in
# its own process with this file as its --params-file.
command_parser:
  ros__parameters:
    dictionary: 9x9        # 9x9 or 3x3 (paper table "Dictionaries of verbs and nouns")
    dictionary_file: ''    # '' = the bundled data/dictionary.yaml; or a path to your own
