"""The bridge in its own process on a private domain; this test is a separate rclpy client."""
import time

import numpy as np
import pytest
from builtin_interfaces.msg import Duration
from conftest import default_graph
from geometry_msgs.msg import PointStamped, PoseStamped
from sensor_msgs.msg import JointState
from std_msgs.msg import Bool, String
from trajectory_msgs.msg import JointTrajectory, JointTrajectoryPoint

from icub_sim_bridge import objects
from icub_sim_bridge.joints import MOTOR_JOINTS
from icub_sim_bridge.simulator import ICubSim
from mtrnn_lang.nodes.graph_client import spin_until
from mtrnn_lang.nodes.launch import DEFAULT_PARAMS, Graph, graph_nodes

pytestmark = pytest.mark.graph


def _trajectory(points, dt=0.05):
    """JointTrajectory from [(seconds, {joint: position})]."""
    names = sorted({n for _, p in points for n in p})
    msg = JointTrajectory(joint_names=names)
    last = {}
    for t, p in points:
        last.update(p)
        msg.points.append(JointTrajectoryPoint(
            positions=[float(last.get(n, 0.0)) for n in names],
            time_from_start=Duration(sec=int(t), nanosec=int((t % 1) * 1e9))))
    return msg


def test_bridge_publishes_follows_targets_tracks_and_objects_move(ros_env, ros_node, tmp_path):
    assert 'icub_sim_bridge' in graph_nodes(DEFAULT_PARAMS)
    params = default_graph(tmp_path / 'graph.yaml', ('command_parser', 'icub_sim_bridge'),
                           icub_sim_bridge={'location': 2})
    with Graph(params, env=ros_env, log_dir=tmp_path) as graph:
        node = ros_node
        states, poses, fixated, targets = [], [], [], []
        node.create_subscription(JointState, '/joint_states', lambda m: states.append((time.monotonic(), m)), 50)
        node.create_subscription(PoseStamped, '/objects/ball/pose', poses.append, 50)
        node.create_subscription(Bool, '/tracker/fixated', fixated.append, 50)
        node.create_subscription(PointStamped, '/tracker/target', targets.append, 50)
        traj = node.create_publisher(JointTrajectory, '/joint_trajectory', 10)
        command = node.create_publisher(String, '/command', 10)
        assert spin_until(node, lambda: len(states) > 5 and traj.get_subscription_count() > 0
                          and command.get_subscription_count() > 0, 90), f'no bridge; see {tmp_path}'
        assert not graph.dead()

        # 41 names at 20 Hz (within 10%), measured on this side over 4 s of wall time.
        states.clear()
        spin_until(node, lambda: False, 4.0)
        assert list(states[-1][1].name) == list(MOTOR_JOINTS)
        rate = (len(states) - 1) / (states[-1][0] - states[0][0])
        assert 18.0 <= rate <= 22.0, rate

        def position(joint):
            return states[-1][1].position[MOTOR_JOINTS.index(joint)]

        # An unknown joint name is rejected: nothing moves.
        elbow = position('r_elbow')
        traj.publish(_trajectory([(0.0, {'r_elbow': elbow + 0.4, 'r_elbw': 1.0})]))
        spin_until(node, lambda: False, 1.0)
        assert abs(position('r_elbow') - elbow) < 0.02
        # r_elbow follows a target.
        traj.publish(_trajectory([(0.0, {'r_elbow': elbow + 0.4})]))
        assert spin_until(node, lambda: abs(position('r_elbow') - (elbow + 0.4)) < 0.03, 5.0), position('r_elbow')

        # The tracker looks at the noun of an accepted command.
        command.publish(String(data='lift the ball'))
        assert spin_until(node, lambda: fixated and fixated[-1].data, 10.0)
        ball = np.array([poses[-1].pose.position.x, poses[-1].pose.position.y, poses[-1].pose.position.z])
        seen = np.array([targets[-1].point.x, targets[-1].point.y, targets[-1].point.z])
        assert np.linalg.norm(seen[:2] - ball[:2]) < 0.02
        spin_until(node, lambda: False, 1.5)    # no controller: the bridge holds for a first point, 1 s at most

        # A scripted hand motion pushes the ball: waypoints from IK on a local copy of the scene.
        x, y = objects.LOCATIONS[2]
        z = objects.TABLE_TOP_Z + 0.035
        with ICubSim() as local:
            local.reset('ball', 2)
            plan, t = [], 0.5
            for dy, dz, dur in ((0.0, 0.2, 1.5), (0.07, 0.12, 1.0), (0.07, 0.0, 1.0), (-0.08, 0.0, 2.0)):
                goal = local.arm_ik('r', (x, y + dy, z + dz))
                local.set_targets(goal)
                local.step(int(dur * 20))
                plan.append((t, goal))
                t += dur
        start = ball.copy()
        poses.clear()
        traj.publish(_trajectory(plan))
        assert spin_until(node, lambda: poses and np.hypot(poses[-1].pose.position.x - start[0],
                                                           poses[-1].pose.position.y - start[1]) > 0.03, 15.0)
        assert not graph.dead()
    # No controller acted on the command: the bridge waited for a first point, then said why it went on.
    assert 'lockstep: no first trajectory point within 1 s' in (tmp_path / 'icub_sim_bridge.log').read_text()
