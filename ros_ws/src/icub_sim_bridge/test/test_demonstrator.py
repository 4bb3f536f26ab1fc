"""The scripted teacher achieves each verb's effect in physics, and the criteria can fail."""
import numpy as np
import pytest

from icub_sim_bridge.demonstrator import STEPS, Demonstrator
from icub_sim_bridge.effects import VERBS, Trace, achieved, criteria
from icub_sim_bridge.simulator import ICubSim


@pytest.fixture(scope='module')
def teacher():
    sim = ICubSim()
    yield Demonstrator(sim)
    sim.close()


@pytest.mark.parametrize('verb, noun, location', [
    ('slide left', 'cubes', 1), ('slide right', 'car', 4), ('touch', 'cup', 2), ('reach', 'bus', 3),
    ('push', 'ball', 0), ('pull', 'modi', 5), ('point', 'tractor', 1), ('grasp', 'cup', 4), ('lift', 'ball', 2)])
def test_each_verb_achieves_its_effect(teacher, verb, noun, location):
    demo = teacher.demonstrate(verb, noun, location, seed=7)
    assert demo.joints.shape == (STEPS, 41)
    assert demo.fixation_ticks < 60  # the head fixated before the arm moved
    assert demo.achieved, demo.effect


def test_demonstrations_vary_with_the_seed(teacher):
    a = teacher.demonstrate('push', 'ball', 1, seed=1).joints
    b = teacher.demonstrate('push', 'ball', 1, seed=2).joints
    c = teacher.demonstrate('push', 'ball', 1, seed=1).joints
    assert np.abs(a - b).max() > 0.01
    np.testing.assert_array_equal(a, c)


def _trace(path, touched=False, held=False, gap=0.1, by_hand=None, holding=False, index_extended=True,
           aim=(1.0, 0.0, 0.0)):
    t = Trace(object_start=np.zeros(3))
    n = len(path)
    t.object_path = [np.asarray(p, dtype=float) for p in path]
    t.touched = [touched] * n
    t.hand_touched = [touched if by_hand is None else by_hand] * n
    t.holding = [holding] * n
    t.index_extended = [index_extended] * n
    t.hand_gap = [gap] * n
    t.index_tip, t.index_dir, t.object_centre = [np.zeros(3)] * n, [np.asarray(aim)] * n, [np.array([0.1, 0, 0])] * n
    t.held = held
    return t


def test_criteria_separate_success_from_failure():
    assert achieved('slide left', _trace([[0, 0.06, 0]], touched=True))[0]
    assert not achieved('slide left', _trace([[0, -0.06, 0]], touched=True))[0]
    assert achieved('push', _trace([[0.05, 0, 0]], touched=True))[0]
    assert not achieved('pull', _trace([[0.05, 0, 0]], touched=True))[0]
    assert achieved('touch', _trace([[0.005, 0, 0]], touched=True))[0]
    assert not achieved('touch', _trace([[0.05, 0, 0]], touched=True))[0]
    assert achieved('reach', _trace([[0, 0, 0]], gap=0.02))[0]
    assert not achieved('reach', _trace([[0, 0, 0]], touched=True, gap=0.0))[0]
    assert achieved('lift', _trace([[0, 0, 0.08]], held=True))[0]
    assert not achieved('lift', _trace([[0, 0, 0.08]], held=False))[0]
    assert achieved('grasp', _trace([[0, 0, 0.0]], held=True))[0]
    assert achieved('point', _trace([[0, 0, 0]]))[0]        # the extended index's tip 10 cm away, aimed at it
    assert not achieved('point', _trace([[0, 0, 0]], aim=(0.0, 1.0, 0.0)))[0]   # aimed 90 deg off
    with pytest.raises(ValueError, match='no success criterion'):
        achieved('fly', _trace([[0, 0, 0]]))
    assert len(VERBS) == 9


@pytest.mark.parametrize('verb, path', [('push', [0.05, 0, 0]), ('pull', [-0.05, 0, 0]), ('slide left', [0, 0.06, 0]),
                                        ('slide right', [0, -0.06, 0]), ('touch', [0.005, 0, 0])])
def test_an_object_that_was_held_was_carried_not_pushed_pulled_slid_or_touched(verb, path):
    assert achieved(verb, _trace([path], touched=True))[0]
    ok, why = achieved(verb, _trace([path], touched=True, holding=True))
    assert not ok and 'held' in why


def test_touch_and_push_need_the_hand_and_point_an_extended_index():
    assert not achieved('touch', _trace([[0.005, 0, 0]], touched=True, by_hand=False))[0]   # the forearm
    assert not achieved('push', _trace([[0.05, 0, 0]], touched=True, by_hand=False))[0]
    assert achieved('pull', _trace([[-0.05, 0, 0]], touched=True, by_hand=False))[0]
    assert not achieved('point', _trace([[0, 0, 0]], index_extended=False))[0]          # a fist aimed at it


def test_criteria_gives_the_row_of_the_confusion_matrix():
    row = criteria(_trace([[0.05, 0.06, 0]], touched=True))
    assert set(row) == set(VERBS)
    assert row['push'] and row['slide left'] and not row['pull'] and not row['lift']


@pytest.mark.parametrize('verb', ['push', 'pull', 'touch', 'point', 'slide left', 'slide right', 'reach'])
def test_the_teacher_never_holds_what_it_does_not_grasp(teacher, verb):
    for noun, location in (('ball', 1), ('cup', 4), ('hammer', 3)):
        demo = teacher.demonstrate(verb, noun, location, seed=3)
        assert not any(demo.trace.holding), f'{verb} the {noun} at {location} held it'


@pytest.mark.parametrize('verb', ['grasp', 'lift'])
def test_the_teacher_grasps_by_a_pinch_at_every_location(teacher, verb):
    held = [teacher.demonstrate(verb, 'ball', location, seed=location).trace.held for location in range(6)]
    assert all(held), held


def test_without_the_assist_friction_alone_holds_and_lifts_less():
    from icub_sim_bridge.simulator import SimConfig
    raised = {}
    for assist in (True, False):
        with ICubSim(SimConfig(grasp_assist=assist)) as sim:
            demos = [Demonstrator(sim).demonstrate('lift', 'cup', location, seed=1) for location in (1, 4)]
            raised[assist] = [float(d.trace.displacement[2]) for d in demos]
            if not assist:
                assert sim.held_object('l') is None and sim.held_object('r') is None   # no constraint made
    assert min(raised[True]) >= 0.05                      # held by the assist, the cup goes up with the hand
    assert max(raised[False]) < min(raised[True]) - 0.02  # friction alone lets it slip down or stay
