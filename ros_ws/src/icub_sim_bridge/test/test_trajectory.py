"""The bridge's trajectory following, as joint_trajectory_controller reads a JointTrajectory."""
import math

import pytest

from icub_sim_bridge.trajectory import TrajectoryFollower, first_bad_position


def test_each_point_is_reached_by_its_time_interpolated_from_where_the_joints_were():
    f = TrajectoryFollower()
    f.replace([(1.0, {'r_elbow': 1.0}), (2.0, {'r_elbow': 0.0})], now=0.0, current={'r_elbow': 0.5})
    ticks = [round(f.targets_at(t)['r_elbow'], 6) for t in (0.25, 0.5, 1.0, 1.5, 2.0)]
    assert ticks == [0.625, 0.75, 1.0, 0.5, 0.0]
    assert not f.active and f.targets_at(2.5) == {}          # done: the joints hold the last point


def test_a_point_due_within_the_tick_is_applied_whole_and_a_late_one_at_once():
    f = TrajectoryFollower()
    f.replace([(0.05, {'a': 2.0})], now=0.0, current={'a': 0.0})
    assert f.targets_at(0.05) == {'a': 2.0}
    f.replace([(0.10, {'a': 3.0})], now=0.30, current={'a': 2.0})   # arrived after its time
    assert f.targets_at(0.35) == {'a': 3.0}


def test_a_new_trajectory_replaces_the_rest_of_the_old_one():
    f = TrajectoryFollower()
    f.replace([(1.0, {'a': 1.0}), (2.0, {'a': 2.0})], now=0.0, current={'a': 0.0})
    assert f.targets_at(0.5) == pytest.approx({'a': 0.5})
    f.replace([(1.5, {'a': -1.0})], now=0.5, current={'a': 0.5})
    assert f.targets_at(1.0) == pytest.approx({'a': -0.25})
    assert f.last_due == 1.5


def test_non_finite_positions_are_found():
    assert first_bad_position([0.0, 1.0]) is None
    assert first_bad_position([0.0, math.nan, math.inf]) == 1
