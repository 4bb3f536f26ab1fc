"""The 43-number time step (docs/interfaces.md): the one place that knows it.

[verb, noun] + 6 head joints (object location) + 3 torso + 16 left arm + 16 right arm.
Each modality is the input of one SOM: language (2), vision (6), motor (35).
"""
from icub_sim_bridge.joints import HEAD, LEFT_ARM, MOTOR_JOINTS, RIGHT_ARM, TORSO

LANGUAGE = ('verb', 'noun')
VISION = HEAD
MOTOR = TORSO + LEFT_ARM + RIGHT_ARM

#: Name of each of the 43 dimensions, in order.
STEP = LANGUAGE + MOTOR_JOINTS
STEP_DIM = len(STEP)
INDEX = {name: i for i, name in enumerate(STEP)}

#: Modality name -> slice of the 43-number step.
MODALITIES = {
    'language': slice(0, len(LANGUAGE)),
    'vision': slice(len(LANGUAGE), len(LANGUAGE) + len(VISION)),
    'motor': slice(len(LANGUAGE) + len(VISION), STEP_DIM),
}


def limits():
    """(lower, upper) of each of the 43 numbers: [0, 1] for verb and noun, joint limits for joints."""
    import numpy as np

    from icub_sim_bridge.motors import motor_map
    m = motor_map()
    return np.concatenate([[0.0, 0.0], m.lower]), np.concatenate([[1.0, 1.0], m.upper])


def normalise(steps):
    """Map raw steps (..., 43) (radians for joints) to [0, 1] by the limits."""
    lo, hi = limits()
    return (steps - lo) / (hi - lo)


def denormalise(x):
    """Inverse of ``normalise``."""
    lo, hi = limits()
    return x * (hi - lo) + lo
