"""The object tracker centres every object at every location, from the camera image alone."""
import math

import numpy as np
import pytest

from icub_sim_bridge import objects
from icub_sim_bridge.simulator import ICubSim
from icub_sim_bridge.tracker import ObjectTracker


@pytest.fixture(scope='module')
def sim():
    s = ICubSim()
    yield s
    s.close()


@pytest.mark.parametrize('name', objects.NAMES)
def test_tracker_centres_each_object_at_each_location(sim, name):
    tracker = ObjectTracker(sim)
    for location in range(len(objects.LOCATIONS)):
        sim.reset(name, location)
        tracker.set_target(name)
        for _ in range(30):  # 3 s at 10 Hz
            tracker.update()
            sim.step(2)
        result = tracker.update()
        assert result.seen and result.fixated, (name, location, result)
        assert result.pixel_error < 1.0
        # Gaze ray against the true centre of the object's body (ground truth, for the test only).
        pos, _ = sim.object_pose(name)
        eye, gaze, _ = sim.eye_view()
        centre = pos + np.array([0, 0, objects.OBJECTS[name].height / 2])
        d = centre - eye
        angle = math.degrees(math.acos(np.clip(d @ gaze / np.linalg.norm(d), -1, 1)))
        assert angle < 2.5, (name, location, angle)
        assert np.linalg.norm(result.target - centre) < 0.02  # the published estimate


def test_tracker_finds_nothing_when_the_object_is_absent(sim):
    tracker = ObjectTracker(sim, search=False)
    sim.reset('ball', 2)
    tracker.set_target('cup')
    assert not tracker.update().seen
