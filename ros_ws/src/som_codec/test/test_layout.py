from icub_sim_bridge.joints import MOTOR_JOINTS
from som_codec import layout


def test_step_is_43_numbers_in_design_order():
    assert layout.STEP_DIM == 43
    assert len(MOTOR_JOINTS) == 41 and len(set(MOTOR_JOINTS)) == 41
    assert layout.STEP[:2] == ('verb', 'noun')
    assert layout.STEP[2:8] == ('neck_pitch', 'neck_roll', 'neck_yaw', 'eyes_tilt', 'eyes_version', 'eyes_vergence')
    assert layout.STEP[8:11] == ('torso_yaw', 'torso_roll', 'torso_pitch')
    assert layout.STEP[11] == 'l_shoulder_pitch' and layout.STEP[26] == 'l_pinky'
    assert layout.STEP[27] == 'r_shoulder_pitch' and layout.STEP[42] == 'r_pinky'


def test_modalities_tile_the_step():
    sizes = {k: s.stop - s.start for k, s in layout.MODALITIES.items()}
    assert sizes == {'language': 2, 'vision': 6, 'motor': 35}
    covered = [i for s in layout.MODALITIES.values() for i in range(s.start, s.stop)]
    assert covered == list(range(43))
    assert layout.STEP[layout.MODALITIES['motor']] == layout.MOTOR
