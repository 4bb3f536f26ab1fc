"""Benchmark figures of the simulator, registered with `mtrnn-lang bench`.

A figure is a plain dict (name, value, unit, target, note), so this package
does not depend on mtrnn_lang.
"""
from __future__ import annotations

import math
import time

from .objects import NAMES
from .simulator import ICubSim, SimConfig
from .tracker import ObjectTracker


def sim_figures(seconds: float = 20.0) -> list[dict]:
    """sim.realtime_factor: simulated / wall seconds, headless, hands and tracker on.

    Both arms, the torso and the fingers move along sinusoids while the tracker
    (10 Hz, left eye camera) follows the object; a pass over all nine objects.
    """
    sim = ICubSim(SimConfig())
    tracker = ObjectTracker(sim)
    hz = sim.config.control_hz
    ticks = 0
    elapsed = 0.0
    per_object = int(seconds * hz / len(NAMES))
    for i, name in enumerate(NAMES):
        sim.reset(name, i % 6)
        tracker.set_target(name)
        start = time.perf_counter()
        for k in range(per_object):
            if k % 2 == 0:
                tracker.update()
            a = 0.35 * math.sin(k / 8)
            sim.set_targets({'r_shoulder_pitch': -0.5 + a, 'r_elbow': 1.0 - a, 'l_shoulder_pitch': -0.5 - a,
                             'l_elbow': 1.0 + a, 'torso_yaw': a / 2, 'torso_pitch': 0.2 + a / 3,
                             'r_index_proximal': 0.6 + a, 'r_thumb_proximal': 0.6 + a, 'l_pinky': 1.5 + 2 * a,
                             'r_wrist_prosup': a})
            sim.step(1)
            ticks += 1
        elapsed += time.perf_counter() - start
    sim.close()
    rtf = ticks / hz / elapsed
    return [dict(name='sim.realtime_factor', value=rtf, unit='x real time', target='>= 10',
                 note=f'{ticks / hz:.0f} s simulated, {sim.config.physics_hz:g} Hz physics, tracker at 10 Hz, '
                      'arms and fingers moving')]
