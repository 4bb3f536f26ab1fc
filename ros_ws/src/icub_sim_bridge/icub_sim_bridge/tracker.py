"""An object tracker like the iCub's: find the named toy by colour, turn neck and eyes to it.

Each update takes the left eye's camera image, segments the pixels whose
chromaticity matches the object's colour (brightness-invariant, so shading does
not matter), and turns the gaze by the angle between the image centre and the
blob's centroid. As on the iCub's gaze controller the eyes move fast and the
neck follows, re-centring the eyes in the head; vergence is set from the
estimated distance. The object's position is estimated from the gaze ray and
the object's known size (not from ground truth).
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from . import objects as obj
from .joints import INDEX
from .simulator import ICubSim

EYE = 'l_eye'
INTEROCULAR = 0.068   # m, iCub eye baseline
MIN_PIXELS = 6        # fewer matching pixels: object not seen


@dataclass
class TrackResult:
    """What one tracker update saw and did."""

    seen: bool
    pixel_error: float = math.inf    # px, blob centroid to image centre
    angle_error: float = math.inf    # rad, gaze direction to blob direction
    target: np.ndarray | None = None  # estimated object position, world frame
    pixels: int = 0
    fixated: bool = False


class ObjectTracker:
    """Servo the head of ``sim`` onto the object named ``target``."""

    def __init__(self, sim: ICubSim, gain: float = 0.8, neck_share: float = 0.5,
                 fixation_px: float = 2.0, search: bool = True):
        self.sim = sim
        self.gain = gain              # fraction of the gaze error corrected per update
        self.neck_share = neck_share  # fraction of the eyes' offset the neck takes over per update
        self.fixation_px = fixation_px
        self.search = search          # sweep the gaze over the table while the object is not seen
        self.target: str | None = None
        self.last = TrackResult(False)
        self._search_phase = 0.0

    def set_target(self, name: str | None) -> None:
        if name is not None and name not in obj.OBJECTS:
            raise ValueError(f'unknown object {name!r}; objects are {", ".join(obj.NAMES)}')
        if name != self.target:
            self.reset()
        self.target = name

    def reset(self) -> None:
        """Forget what was seen (a new scene or a new target)."""
        self.last = TrackResult(False)
        self._search_phase = 0.0

    # -- vision --------------------------------------------------------------------------------
    def find(self, image: np.ndarray, name: str) -> tuple[float, float, int] | None:
        """Centroid (u, v) in pixels and pixel count of object ``name``'s colour in ``image``."""
        r, g, b = (image[..., k].astype(np.int32) for k in range(3))
        total = r + g + b
        want = np.array(obj.OBJECTS[name].rgba[:3])
        wr, wg, wb = (1000 * want / want.sum()).astype(np.int32)
        # sum |chroma - wanted chroma| < 0.12, in integers: chroma = channel / total
        dist = np.abs(1000 * r - wr * total) + np.abs(1000 * g - wg * total) + np.abs(1000 * b - wb * total)
        sat = np.maximum(np.maximum(r, g), b) - np.minimum(np.minimum(r, g), b)
        mask = (dist < 120 * total) & (sat > 40) & (total > 60)
        n = int(mask.sum())
        if n < MIN_PIXELS:
            return None
        vs, us = np.nonzero(mask)
        return float(us.mean()), float(vs.mean()), n

    # -- control -------------------------------------------------------------------------------
    def update(self) -> TrackResult:
        """One look and one head command; returns what was seen."""
        if self.target is None or self.target not in self.sim.objects:
            self.last = TrackResult(False)
            return self.last
        sim, cfg = self.sim, self.sim.config
        found = self.find(sim.camera_image(EYE), self.target)
        q = sim.joint_positions()
        if found is None:
            self.last = TrackResult(False)
            if self.search:
                self._sweep(q)
            return self.last
        u, v, n = found
        f = sim.focal_px()
        right = math.atan((u - (cfg.camera_width - 1) / 2) / f)
        down = math.atan((v - (cfg.camera_height - 1) / 2) / f)
        err = np.array([right, down])
        pos, gaze, up = sim.eye_view(EYE)
        rvec = np.cross(gaze, up)
        J = self._jacobian(gaze, rvec, up)                       # (2, 4): [pitch, yaw, tilt, version]
        Jn, Je = J[:, :2], J[:, 2:]
        eye_offset = Je @ np.array([q[INDEX['eyes_tilt']], q[INDEX['eyes_version']]])
        neck_now = q[[INDEX['neck_pitch'], INDEX['neck_yaw']]]
        eyes_now = q[[INDEX['eyes_tilt'], INDEX['eyes_version']]]
        neck_lim = sim.map.lower[[INDEX['neck_pitch'], INDEX['neck_yaw']]], \
            sim.map.upper[[INDEX['neck_pitch'], INDEX['neck_yaw']]]
        want_neck = neck_now + np.linalg.pinv(Jn) @ (self.neck_share * (eye_offset + self.gain * err))
        # The eyes make up whatever the neck cannot do within its limits.
        d_neck = np.clip(want_neck, *neck_lim) - neck_now
        d_eyes = np.linalg.pinv(Je) @ (self.gain * err - Jn @ d_neck)
        ray = gaze * math.cos(right) * math.cos(down) + rvec * math.sin(right) - up * math.sin(down)
        ray /= np.linalg.norm(ray)
        target = self._on_object_plane(pos, ray)
        distance = float(np.linalg.norm(target - pos)) if target is not None else 0.4
        sim.set_targets({
            'neck_pitch': neck_now[0] + d_neck[0],
            'neck_yaw': neck_now[1] + d_neck[1],
            'eyes_tilt': eyes_now[0] + d_eyes[0],
            'eyes_version': eyes_now[1] + d_eyes[1],
            'eyes_vergence': 2 * math.atan(INTEROCULAR / 2 / max(distance, 0.05)),
            'neck_roll': 0.0,
        })
        pixel_error = math.hypot(u - (cfg.camera_width - 1) / 2, v - (cfg.camera_height - 1) / 2)
        self.last = TrackResult(True, pixel_error, float(np.hypot(right, down)), target, n,
                                pixel_error <= self.fixation_px)
        return self.last

    def _jacobian(self, gaze, rvec, up) -> np.ndarray:
        """Gaze change (right, down) per radian of neck_pitch, neck_yaw, eyes_tilt, eyes_version."""
        c, sim = self.sim.client, self.sim
        cols = []
        for joint in ('neck_pitch', 'neck_yaw', 'eyes_tilt', 'l_eye_pan_joint'):
            j = sim._joint_index[joint]
            axis_local = np.array(c.getJointInfo(sim.robot, j)[13])
            orn = c.getLinkState(sim.robot, j, computeForwardKinematics=True)[5]
            axis = np.array(c.getMatrixFromQuaternion(orn)).reshape(3, 3) @ axis_local
            dg = np.cross(axis, gaze)
            cols.append([dg @ rvec, -(dg @ up)])
        return np.array(cols).T

    def _on_object_plane(self, origin, ray) -> np.ndarray | None:
        """Where ``ray`` meets the horizontal plane through the tracked object's middle."""
        z = obj.TABLE_TOP_Z + obj.OBJECTS[self.target].height / 2
        if ray[2] >= -1e-6:
            return None
        t = (z - origin[2]) / ray[2]
        return origin + t * ray

    def _sweep(self, q) -> None:
        # Look over the table, left to right and back, until the object shows up.
        self._search_phase += 0.15
        self.sim.set_targets({'neck_pitch': -0.55, 'eyes_tilt': -0.3, 'eyes_version': 0.0,
                              'neck_yaw': 0.6 * math.sin(self._search_phase)})
