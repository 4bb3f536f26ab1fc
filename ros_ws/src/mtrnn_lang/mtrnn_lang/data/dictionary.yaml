# Verb and noun dictionaries (paper table "Dictionaries of verbs and nouns").
# A word or phrase maps to the value the MTRNN receives as its semantic command.
# Extend it: add a word under `verbs`/`nouns` with a new value, or a synonym
# under `synonyms` that stands for an existing word. Values lie in [0, 1] and
# are unique within a dictionary; a word belongs to one part of speech only.
format: 1
dictionaries:
  9x9:
    verbs:
      slide left: 0.0
      slide right: 0.1
      touch: 0.2
      reach: 0.3
      push: 0.4
      pull: 0.5
      point: 0.6
      grasp: 0.7
      lift: 0.8
    nouns:
      tractor: 0.0
      hammer: 0.1
      ball: 0.2
      bus: 0.3
      modi: 0.4
      car: 0.5
      cup: 0.6
      cubes: 0.7
      spiky: 0.8
  # The paper's 3 verbs x 3 nouns set has its own values.
  3x3:
    verbs:
      slide left: 0.1
      slide right: 0.2
      touch: 0.3
    nouns:
      tractor: 0.1
      hammer: 0.2
      spiky: 0.3
# Other words that mean a dictionary word (in every dictionary).
synonyms:
  point at: point
  point to: point
  reach for: reach
  reach to: reach
  raise: lift
  pick up: lift
  grab: grasp
  cube: cubes
  spiky ball: spiky
# Words a command may contain that carry no meaning.
fillers: [the, a, an, please, to, at, 'on', for, now, robot, icub, can, you, could, would, kindly, that, this, and, then, object]
