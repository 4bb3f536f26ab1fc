"""The command parser in its own process, this test as a client over real DDS."""
import pytest
from conftest import default_graph
from diagnostic_msgs.msg import DiagnosticStatus
from std_msgs.msg import Float32MultiArray, String

from icub_sim_bridge.status import status_values
from mtrnn_lang.nodes.graph_client import spin_until
from mtrnn_lang.nodes.launch import Graph

pytestmark = pytest.mark.graph


def test_parser_answers_over_dds_and_survives_bad_input(ros_env, ros_node, tmp_path):
    with Graph(default_graph(tmp_path / 'graph.yaml', ('command_parser',)), env=ros_env, log_dir=tmp_path) as graph:
        statuses, semantic = [], []
        pub = ros_node.create_publisher(String, '/command', 10)
        status_sub = ros_node.create_subscription(DiagnosticStatus, '/command_status', statuses.append, 10)
        sem_sub = ros_node.create_subscription(Float32MultiArray, '/semantic_command', semantic.append, 10)
        # Every link discovered, the answers' too: else the first answer may go out before it has a reader.
        assert spin_until(ros_node, lambda: pub.get_subscription_count() and status_sub.get_publisher_count()
                          and sem_sub.get_publisher_count(), 30)

        # Discovery is two-sided: this side can see the parser's reader before the parser has matched this
        # writer, and a command sent then is lost (under a full suite's load: 'no answer to fly kite'). A command
        # resent until the first answer comes makes the link whole; then every command must be answered.
        for _ in range(30):
            pub.publish(String(data='touch the cup'))
            if spin_until(ros_node, lambda: bool(statuses), 1):
                break
        assert statuses, 'the parser never answered'
        assert spin_until(ros_node, lambda: bool(semantic), 5)
        while True:            # until the answers to any resent commands have come too
            seen = len(statuses)
            if not spin_until(ros_node, lambda seen=seen: len(statuses) > seen, 1):
                break
        del statuses[:], semantic[:]

        def ask(text):
            n = len(statuses)
            pub.publish(String(data=text))
            assert spin_until(ros_node, lambda: len(statuses) > n, 10), f'no answer to {text!r}'
            return statuses[n]

        for bad in ['fly kite', '', 'lift\x00ball', 'x' * 10_000, 'lift push ball', '\x1b[31mlift ball',
                    '\x7f\xff\xfe']:
            reply = ask(bad)
            assert reply.level == DiagnosticStatus.ERROR and reply.message
        assert not semantic
        reply = ask('Lift the ball.')
        assert reply.level == DiagnosticStatus.OK, reply.message
        values = status_values(reply)
        assert (values['verb'], values['noun'], values['verb_word'], values['noun_word']) == \
            ('0.8', '0.2', 'lift', 'ball')
        assert spin_until(ros_node, lambda: bool(semantic), 5)
        assert list(semantic[-1].data) == pytest.approx([0.8, 0.2])
        assert not graph.dead()
