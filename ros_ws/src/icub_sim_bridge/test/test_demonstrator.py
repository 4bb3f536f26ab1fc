"""The scripted teacher achieves each verb's effect in physics, and the criteria can fail."""
import numpy as np
import pytest

from icub_sim_bridge.demonstrator import STEPS, Demonstrator
from icub_sim_bridge.effects import VERBS, Trace, achieved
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


def _trace(path, touched=False, held=False, gap=0.1):
    t = Trace(object_start=np.zeros(3))
    t.object_path = [np.asarray(p, dtype=float) for p in path]
    t.touched = [touched] * len(path)
    t.hand_gap = [gap] * len(path)
    t.index_tip, t.index_dir, t.object_centre = [np.zeros(3)], [np.array([1.0, 0, 0])], [np.array([0.5, 0, 0])]
    t.held = held
    return t


def test_criteria_separate_success_from_failure():
    assert achieved('slide left', _trace([[0, 0.06, 0]]))[0]
    assert not achieved('slide left', _trace([[0, -0.06, 0]]))[0]
    assert achieved('push', _trace([[0.05, 0, 0]]))[0] and not achieved('pull', _trace([[0.05, 0, 0]]))[0]
    assert achieved('touch', _trace([[0.005, 0, 0]], touched=True))[0]
    assert not achieved('touch', _trace([[0.05, 0, 0]], touched=True))[0]
    assert achieved('reach', _trace([[0, 0, 0]], gap=0.02))[0]
    assert not achieved('reach', _trace([[0, 0, 0]], touched=True, gap=0.0))[0]
    assert achieved('lift', _trace([[0, 0, 0.08]], held=True))[0]
    assert not achieved('lift', _trace([[0, 0, 0.08]], held=False))[0]
    assert achieved('grasp', _trace([[0, 0, 0.0]], held=True))[0]
    assert not achieved('point', _trace([[0, 0, 0]]))[0]  # the index tip is 50 cm away
    with pytest.raises(ValueError, match='no success criterion'):
        achieved('fly', _trace([[0, 0, 0]]))
    assert len(VERBS) == 9
