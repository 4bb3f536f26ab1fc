"""Small rclpy helpers shared by nodes, CLI verbs, benchmarks and tests."""
from __future__ import annotations

import random
import time
from typing import Callable

from icub_sim_bridge.node_main import localhost_only  # noqa: F401 - one place, re-exported


def private_domain_id() -> int:
    """A ROS_DOMAIN_ID for a test or benchmark graph that should not cross others.

    Chosen at random in 10..100 (the range every DDS port mapping allows).
    """
    return random.SystemRandom().randint(10, 100)


def spin_until(node, predicate: Callable[[], bool], timeout: float, step: float = 0.05) -> bool:
    """Spin ``node`` (in whatever context it lives) until ``predicate()`` holds or ``timeout`` passes."""
    from rclpy.executors import SingleThreadedExecutor

    executor = SingleThreadedExecutor(context=node.context)
    executor.add_node(node)
    deadline = time.monotonic() + timeout
    try:
        while not predicate():
            remaining = deadline - time.monotonic()
            if remaining <= 0:
                return False
            executor.spin_once(timeout_sec=min(step, remaining))
        return True
    finally:
        executor.remove_node(node)
        executor.shutdown()
