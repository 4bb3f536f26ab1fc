"""The bridge's optional eye camera on /camera/image_raw."""
import pytest
from sensor_msgs.msg import Image

from mtrnn_lang.nodes.graph_client import spin_until
from mtrnn_lang.nodes.launch import Graph

pytestmark = pytest.mark.graph


def test_camera_images_at_the_requested_rate(ros_env, ros_node, tmp_path):
    params = tmp_path / 'graph.yaml'
    params.write_text('icub_sim_bridge:\n  ros__parameters: {camera_rate_hz: 5.0, object: cup, track: cup}\n')
    with Graph(params, env=ros_env, log_dir=tmp_path):
        images = []
        ros_node.create_subscription(Image, '/camera/image_raw', images.append, 10)
        assert spin_until(ros_node, lambda: len(images) >= 2, 60), f'no images; see {tmp_path}'
        images.clear()
        spin_until(ros_node, lambda: False, 2.0)
    assert 6 <= len(images) <= 14  # 5 Hz for 2 s
    img = images[-1]
    assert (img.width, img.height, img.encoding) == (80, 60, 'rgb8') and len(img.data) == 80 * 60 * 3
