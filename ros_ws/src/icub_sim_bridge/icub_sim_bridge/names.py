"""The names the three packages share: topics, /command_status keys, steps per sequence, the sequence index.

The one place for each (docs/interfaces.md lists them for users). It lives in
the package every other one depends on, and imports nothing, ROS least of all.
"""
from __future__ import annotations

#: Steps of one demonstration or action: 5 s at one step per 50 ms.
STEPS = 100
#: Seconds per step (the control tick of the bridge and the controller).
STEP_SECONDS = 0.05
#: Object locations on the table (0-2 on the robot's right, 3-5 on its left).
N_LOCATIONS = 6


class Topic:
    """The graph's topics, relative: in the root namespace they are /command, /semantic_command, ...;
    a namespace (``bringup --namespace /icub``) or a remap moves them. /clock stays absolute, as
    ROS's simulated time reads it (docs/interfaces.md)."""

    COMMAND = 'command'                         # std_msgs/String: user -> parser
    SEMANTIC_COMMAND = 'semantic_command'       # std_msgs/Float32MultiArray [verb, noun]: parser -> controller
    COMMAND_STATUS = 'command_status'           # diagnostic_msgs/DiagnosticStatus: parser, controller, bridge
    JOINT_STATES = 'joint_states'               # sensor_msgs/JointState: bridge, 41 motor joints
    JOINT_TRAJECTORY = 'joint_trajectory'       # trajectory_msgs/JointTrajectory: controller -> bridge
    TRACKER_TARGET = 'tracker/target'           # geometry_msgs/PointStamped: bridge's tracker
    TRACKER_FIXATED = 'tracker/fixated'         # std_msgs/Bool: bridge's tracker
    TRACKER_OBJECT = 'tracker/object'           # std_msgs/String (latched): the object the tracker follows
    CLOCK = '/clock'                            # rosgraph_msgs/Clock: bridge, simulation time
    CAMERA = 'camera/image_raw'                 # sensor_msgs/Image: bridge, left eye
    SOM_CODE = 'som/code'                       # std_msgs/Float32MultiArray: som_encoder
    MTRNN_OUTPUT = 'mtrnn/output'               # std_msgs/Float32MultiArray: MTRNN -> som_decoder

    @staticmethod
    def object_pose(name: str) -> str:
        """geometry_msgs/PoseStamped of object ``name``: bridge, ground truth for evaluation."""
        return f'objects/{name}/pose'

    @staticmethod
    def root(topic: str) -> str:
        """The topic's name in the root namespace: 'joint_states' -> '/joint_states' (as bags record it)."""
        return '/' + topic.lstrip('/')

    @staticmethod
    def matches(recorded: str, topic: str) -> bool:
        """Whether a recorded (absolute) topic name is ``topic`` in some namespace: '/icub/joint_states'."""
        return recorded == topic or recorded.endswith('/' + topic.lstrip('/'))


class Node:
    """Node names; a /command_status message's ``name`` says which of them sent it."""

    PARSER = 'command_parser'
    CONTROLLER = 'mtrnn_controller'
    BRIDGE = 'icub_sim_bridge'


class Key:
    """Keys of the values a /command_status message carries (diagnostic_msgs/KeyValue)."""

    TEXT = 'text'                  # parser: the command as heard (escaped)
    VERB = 'verb'                  # parser, controller: the verb's value, e.g. '0.8'
    NOUN = 'noun'
    VERB_WORD = 'verb_word'        # parser, bridge: the verb as a word, e.g. 'lift'
    LISTENERS = 'listeners'        # parser: how many nodes /semantic_command reaches (0: no controller yet)
    NOUN_WORD = 'noun_word'
    ACTION = 'action'              # controller: ACTION_DONE or ACTION_FAILED
    ACHIEVED = 'achieved'          # bridge's verdict: 'true' or 'false'
    EFFECT = 'effect'              # bridge: what the verb's criterion measured
    FRAMES_PICTURE = 'frames_picture'   # bridge: PNG strip of the motion (with snapshot_dir)
    END_PICTURE = 'end_picture'         # bridge: PNG of the end state
    HEARD = 'heard'                # speech: what the recogniser heard, when it published nothing
    CONFIDENCE = 'confidence'      # speech: its confidence, 0-1
    FILE = 'file'                  # speech: the WAV file it was given
    SOURCE = 'source'              # speech: 'microphone'


ACTION_DONE = 'done'
ACTION_FAILED = 'failed'


def sequence_index(verb: int, noun: int, location: int) -> int:
    """The paper's sequence number: verb * 54 + noun * 6 + location (verb and noun as 0-based ranks).

    The paper's test sequence 61 is verb 1, noun 1, location 1; 231 is 4, 2, 3; 484 is 8, 8, 4.
    """
    return verb * 9 * N_LOCATIONS + noun * N_LOCATIONS + location
