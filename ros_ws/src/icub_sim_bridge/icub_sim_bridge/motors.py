"""The iCub couplings: 41 motor joints <-> the URDF's per-eye and per-phalanx joints.

Affine, as on the real robot (icub-main's CouplingICubEye and
CouplingICubHandMk2): URDF positions q = A @ m + b for motor positions m;
measured motor positions are m = pinv(A) @ (q - b). Couplings:

- eyes: l_eye_pan = version + vergence/2, r_eye_pan = version - vergence/2;
- hand_finger (0..60 deg, 0 = fingers spread) drives the index spread,
  index_0 = -(20 deg - hand_finger/3) (the ring and little spreads are fixed);
- *_distal motors (0..180 deg) drive the distal phalanx joint by half;
- pinky (0..270 deg) drives the ring and little proximal joints by a third each;
- every other motor drives the URDF joint of the same name.

Motor limits follow from the URDF limits through the couplings. Plain numpy and
XML: no pybullet, so dataset code can normalise by the same limits.
"""
from __future__ import annotations

import math
import xml.etree.ElementTree as ET
from dataclasses import dataclass
from functools import lru_cache

import numpy as np

from .joints import MOTOR_JOINTS
from .model import pycub_dir

#: motor -> [(URDF joint, gain)] for each arm (prefix l_ or r_ added).
_HAND = {
    'hand_finger': [('hand_index_0_joint', 1 / 3)],
    'thumb_oppose': [('hand_thumb_0_joint', 1.0)],
    'thumb_proximal': [('hand_thumb_1_joint', 1.0)],
    'thumb_distal': [('hand_thumb_2_joint', 0.5)],
    'index_proximal': [('hand_index_1_joint', 1.0)],
    'index_distal': [('hand_index_2_joint', 0.5)],
    'middle_proximal': [('hand_middle_1_joint', 1.0)],
    'middle_distal': [('hand_middle_2_joint', 0.5)],
    'pinky': [('hand_ring_1_joint', 1 / 3), ('hand_little_1_joint', 1 / 3)],
}
#: URDF joint -> offset b in q = A @ m + b.
_OFFSET = {'hand_index_0_joint': -math.radians(20)}
#: Vergence range used (the URDF eye limits allow more than a seated task needs).
VERGENCE_MAX = 0.9


def coupling(motor: str) -> list[tuple[str, float]]:
    """URDF joints and gains that ``motor`` drives."""
    if motor == 'eyes_version':
        return [('l_eye_pan_joint', 1.0), ('r_eye_pan_joint', 1.0)]
    if motor == 'eyes_vergence':
        return [('l_eye_pan_joint', 0.5), ('r_eye_pan_joint', -0.5)]
    side, rest = motor[:2], motor[2:]
    if side in ('l_', 'r_') and rest in _HAND:
        return [(side + j, g) for j, g in _HAND[rest]]
    return [(motor, 1.0)]


@dataclass(frozen=True)
class MotorMap:
    """Linear map between the 41 motor joints and the URDF joints they drive."""

    urdf_joints: tuple[str, ...]   # driven URDF joints, in the order of A's rows
    A: np.ndarray                  # (n_urdf, 41): q = A @ m + b
    b: np.ndarray                  # (n_urdf,)
    A_pinv: np.ndarray             # (41, n_urdf): m = A_pinv @ (q - b)
    lower: np.ndarray              # (41,) motor limits, radians
    upper: np.ndarray
    urdf_lower: np.ndarray         # (n_urdf,)
    urdf_upper: np.ndarray

    def to_urdf(self, motors: np.ndarray) -> np.ndarray:
        return self.A @ motors + self.b

    def to_motors(self, urdf: np.ndarray) -> np.ndarray:
        return self.A_pinv @ (urdf - self.b)

    def clamp(self, motors: np.ndarray) -> np.ndarray:
        return np.clip(motors, self.lower, self.upper)


def urdf_joint_limits(urdf_text: str) -> dict[str, tuple[float, float]]:
    """Revolute joint name -> (lower, upper) from URDF text."""
    limits = {}
    for j in ET.fromstring(urdf_text).findall('joint'):
        lim = j.find('limit')
        if j.get('type') == 'revolute' and lim is not None:
            limits[j.get('name')] = (float(lim.get('lower')), float(lim.get('upper')))
    return limits


@lru_cache(maxsize=1)
def motor_map() -> MotorMap:
    """The MotorMap of the seated iCub model."""
    # The real limits: the source URDF's (the seated model's stops sit a margin beyond them).
    limits = urdf_joint_limits((pycub_dir() / 'full.urdf').read_text())
    driven = []
    for m in MOTOR_JOINTS:
        for j, _ in coupling(m):
            if j not in limits:
                raise RuntimeError(f'motor {m} drives {j}, which the iCub URDF lacks')
            if j not in driven:
                driven.append(j)
    A = np.zeros((len(driven), len(MOTOR_JOINTS)))
    for c, m in enumerate(MOTOR_JOINTS):
        for j, g in coupling(m):
            A[driven.index(j), c] = g
    b = np.array([_OFFSET.get(j[2:], 0.0) for j in driven])
    ulo = np.array([limits[j][0] for j in driven])
    uhi = np.array([limits[j][1] for j in driven])
    lower, upper = np.empty(len(MOTOR_JOINTS)), np.empty(len(MOTOR_JOINTS))
    for c, m in enumerate(MOTOR_JOINTS):
        if m == 'eyes_version':  # both eyes inside their limits at zero vergence
            lower[c], upper[c] = max(limits['l_eye_pan_joint'][0], limits['r_eye_pan_joint'][0]), \
                min(limits['l_eye_pan_joint'][1], limits['r_eye_pan_joint'][1])
        elif m == 'eyes_vergence':
            lower[c], upper[c] = 0.0, VERGENCE_MAX
        else:
            (j, g), *_ = coupling(m)
            off = _OFFSET.get(j[2:], 0.0)
            lo, hi = (limits[j][0] - off) / g, (limits[j][1] - off) / g
            lower[c], upper[c] = min(lo, hi) + 0.0, max(lo, hi) + 0.0  # + 0.0: no -0.0
    return MotorMap(tuple(driven), A, b, np.linalg.pinv(A), lower, upper, ulo, uhi)
