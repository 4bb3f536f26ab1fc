"""The recorder node records what runs on the graph: the bridge in one process, the recorder in another."""
import time

import pytest

from mtrnn_lang.demos.bags import bag_metadata, read_bag
from mtrnn_lang.nodes.launch import Graph

pytestmark = pytest.mark.graph


def test_recorder_node_writes_a_complete_bag_of_the_graph(ros_env, tmp_path):
    params = tmp_path / 'graph.yaml'
    out = tmp_path / 'recordings'
    params.write_text(f"""
icub_sim_bridge:
  ros__parameters: {{object: cup, location: 4, track: cup}}
recorder:
  ros__parameters: {{out: '{out}', name: mine, duration: 4.0}}
""")
    with Graph(params, env=ros_env, log_dir=tmp_path / 'logs') as graph:
        deadline = time.monotonic() + 60
        recorder = next(n for n in graph.nodes if n.name == 'recorder')
        time.sleep(2.0)
        assert recorder.returncode is None and not (out / 'mine').exists()  # absent until complete
        while recorder.returncode is None and time.monotonic() < deadline:
            time.sleep(0.2)
        assert recorder.returncode == 0, (tmp_path / 'logs' / 'recorder.log').read_text()
    assert not (out / '.partial' / 'mine').exists()
    counts = {}
    for topic, _, _msg in read_bag(out / 'mine'):
        counts[topic] = counts.get(topic, 0) + 1
    assert counts.get('/joint_states', 0) >= 40            # 20 Hz for most of 4 s
    assert counts.get('/objects/cup/pose', 0) >= 40
    assert counts.get('/tracker/fixated', 0) >= 10
    assert bag_metadata(out / 'mine')['recorded_by'] == 'recorder node'
