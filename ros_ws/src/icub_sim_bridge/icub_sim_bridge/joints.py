"""The iCub's motor joints by their real names (iCub documentation), in the project's order.

These are the names the real robot's ROS 2 wrapper publishes, in radians; the
simulator maps them onto its URDF joints. docs/interfaces.md gives the order.
"""

HEAD = ('neck_pitch', 'neck_roll', 'neck_yaw', 'eyes_tilt', 'eyes_version', 'eyes_vergence')
TORSO = ('torso_yaw', 'torso_roll', 'torso_pitch')
_ARM = ('shoulder_pitch', 'shoulder_roll', 'shoulder_yaw', 'elbow', 'wrist_prosup', 'wrist_pitch',
        'wrist_yaw', 'hand_finger', 'thumb_oppose', 'thumb_proximal', 'thumb_distal', 'index_proximal',
        'index_distal', 'middle_proximal', 'middle_distal', 'pinky')
LEFT_ARM = tuple(f'l_{j}' for j in _ARM)
RIGHT_ARM = tuple(f'r_{j}' for j in _ARM)

#: All 41 motor joints, in the order of the 43-number time step (after verb, noun).
MOTOR_JOINTS = HEAD + TORSO + LEFT_ARM + RIGHT_ARM
#: Motor joint name -> its index in MOTOR_JOINTS.
INDEX = {name: i for i, name in enumerate(MOTOR_JOINTS)}
