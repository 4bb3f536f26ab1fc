"""The one `main()` of every node in the workspace: init, spin, clean shutdown (Jazzy's explicit form)."""
from __future__ import annotations

import os
from typing import Callable


def localhost_only(env: dict | None = None) -> dict:
    """Keep DDS discovery on loopback unless the user chose otherwise; call before ``rclpy.init``."""
    env = os.environ if env is None else env
    env.setdefault('ROS_AUTOMATIC_DISCOVERY_RANGE', 'LOCALHOST')
    return env


def spin(make_node: Callable, args=None, finish: Callable | None = None) -> None:
    """Create the node, spin it until Ctrl-C or shutdown, run ``finish(node)``, destroy it."""
    import rclpy
    from rclpy.executors import ExternalShutdownException

    localhost_only()
    rclpy.init(args=args)
    node = None
    try:
        node = make_node()
        rclpy.spin(node)
    except (KeyboardInterrupt, ExternalShutdownException, SystemExit):
        pass
    finally:
        if node is not None:
            if finish is not None:
                finish(node)
            node.destroy_node()
        rclpy.try_shutdown()
