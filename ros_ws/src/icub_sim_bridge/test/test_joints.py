from icub_sim_bridge import joints


def test_arms_mirror_each_other():
    assert len(joints.LEFT_ARM) == len(joints.RIGHT_ARM) == 16
    assert [j[2:] for j in joints.LEFT_ARM] == [j[2:] for j in joints.RIGHT_ARM]
    assert joints.MOTOR_JOINTS.index('r_elbow') == 6 + 3 + 16 + 3
