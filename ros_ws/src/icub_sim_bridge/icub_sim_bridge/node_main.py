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


def declare(node, name: str, default, description: str, read_only: bool = False, low=None, high=None,
            choices=None):
    """Declare a parameter with its descriptor (type from ``default``, description, range) and return its value.

    ``read_only``: the node reads it once at start, so ``ros2 param set`` on it fails with that reason
    instead of silently changing nothing. ``low``/``high``: an inclusive range (ROS checks it on every
    set; a value out of range at start stops the node with the reason). ``choices``: checked here.
    """
    from rcl_interfaces.msg import FloatingPointRange, IntegerRange, ParameterDescriptor
    extra = ' (read at start: restart the node to change it)' if read_only else ''
    descriptor = ParameterDescriptor(name=name, description=description + extra, read_only=read_only)
    if low is not None or high is not None:
        if isinstance(default, bool) or not isinstance(default, (int, float)):
            raise TypeError(f'parameter {name}: a range needs a number')
        if isinstance(default, int):
            descriptor.integer_range = [IntegerRange(from_value=int(low if low is not None else -2 ** 62),
                                                     to_value=int(high if high is not None else 2 ** 62), step=1)]
        else:
            descriptor.floating_point_range = [FloatingPointRange(
                from_value=float(low if low is not None else -1e300),
                to_value=float(high if high is not None else 1e300), step=0.0)]
    value = node.declare_parameter(name, default, descriptor).value
    if choices is not None and value not in choices:
        raise ValueError(f'parameter {name}={value!r}: choose one of {", ".join(map(str, choices))}')
    return value


def guarded(node, callback: Callable, report: Callable | None = None) -> Callable:
    """``callback`` for a subscription or timer that cannot kill ``node``: an exception is logged with
    its traceback and passed to ``report(message)`` (e.g. an ERROR on /command_status); the node runs on."""
    import traceback

    def run(*args):
        try:
            return callback(*args)
        except Exception as exc:   # noqa: BLE001 - one bad message must not stop the node
            name = getattr(callback, '__name__', 'callback')
            message = f'{name} failed on this message and ignored it: {type(exc).__name__}: {exc}'
            node.get_logger().error(message + '\n' + traceback.format_exc())
            if report is not None:
                try:
                    report(message)
                except Exception:  # noqa: BLE001 - reporting must not raise either
                    node.get_logger().error('could not report it:\n' + traceback.format_exc())
    return run


def log(node, ok: bool, message: str) -> None:
    """Log ``message`` as info (ok) or warning. rclpy's logger refuses two severities from one call
    site ('Logger severity cannot be changed between calls'), so each severity has its own line."""
    if ok:
        node.get_logger().info(message)
    else:
        node.get_logger().warning(message)
