"""Following a joint trajectory as ros2_control's joint_trajectory_controller reads one. No ROS here.

A trajectory is a list of points, each the joints' positions and the time it is
due (the message's ``header.stamp``, or its arrival when that is zero, plus the
point's ``time_from_start``). The joints move to each point *by* its due time:
between two points the target is interpolated linearly from the previous one
(the first from where the joints were commanded when the trajectory arrived). A
new trajectory replaces the rest of the old one. A point already due when it
arrives is applied at once.
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field


@dataclass
class TrajectoryFollower:
    """The commanded targets, tick by tick, of the latest trajectory."""

    points: list[tuple[float, dict[str, float]]] = field(default_factory=list)   # (due, positions), ascending
    start: tuple[float, dict[str, float]] = (0.0, {})                            # (time, positions) it starts from
    last_due: float = -math.inf                                                  # the latest point's due time

    def replace(self, points: list[tuple[float, dict[str, float]]], now: float, current: dict[str, float]) -> None:
        """Follow ``points`` from now on, starting from the commanded positions ``current``."""
        self.points = sorted(points, key=lambda p: p[0])
        self.start = (now, dict(current))
        self.last_due = self.points[-1][0] if self.points else -math.inf

    def clear(self) -> None:
        self.points = []
        self.start = (0.0, {})

    @property
    def active(self) -> bool:
        return bool(self.points)

    def targets_at(self, t: float) -> dict[str, float]:
        """The positions to command so that the joints reach them at time ``t`` (the end of a tick)."""
        if not self.points:
            return {}
        t0, p0 = self.start
        while self.points and self.points[0][0] <= t + 1e-9:          # reached by t: the new start
            t0, p0 = self.points.pop(0)
        self.start = (t0, p0)
        if not self.points:
            return dict(p0)
        due, p1 = self.points[0]
        alpha = min(1.0, max(0.0, (t - t0) / (due - t0))) if due > t0 else 1.0
        return {n: p0.get(n, x) + alpha * (x - p0.get(n, x)) for n, x in p1.items()}


def first_bad_position(positions) -> int | None:
    """The index of the first position that is not a finite number, or None."""
    for i, x in enumerate(positions):
        if not math.isfinite(x):
            return i
    return None
