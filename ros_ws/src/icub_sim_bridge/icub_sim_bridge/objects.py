"""The nine toys of the dictionary, the table and the six locations (docs/interfaces.md).

Each object is built from primitive shapes at a toy size an iCub hand can grasp
(widths 3-6 cm), and has its own saturated colour, 30 degrees or more of hue
from any other, so the tracker can find it by colour. The table and the robot
are unsaturated (grey, white), so the tracker never mistakes them for a toy.
"""
from __future__ import annotations

import colorsys
from dataclasses import dataclass

#: Table top height in the world frame (robot root link at the origin, facing +x).
TABLE_TOP_Z = -0.02
TABLE_CENTRE = (0.37, 0.0)
TABLE_HALF = (0.19, 0.42, 0.02)   # half extents (x, y, thickness/2)
TABLE_RGBA = (0.45, 0.43, 0.40, 1.0)

#: The six locations (x, y) in front of the robot: three on its right (y < 0,
#: the right arm's side) and three on its left, 7-21 cm from the midline, 27 cm
#: ahead of the root link, where both the palm and the fingertips reach the table.
LOCATIONS = ((0.27, -0.21), (0.27, -0.14), (0.27, -0.07), (0.27, 0.07), (0.27, 0.14), (0.27, 0.21))


def hue_rgba(hue_deg: float, value: float = 0.95) -> tuple[float, float, float, float]:
    return (*colorsys.hsv_to_rgb(hue_deg / 360.0, 0.9, value), 1.0)


@dataclass(frozen=True)
class Part:
    """One primitive of an object: 'box' (half extents), 'sphere' (radius), 'cylinder' (radius, length)."""

    shape: str
    size: tuple[float, ...]
    offset: tuple[float, float, float] = (0.0, 0.0, 0.0)   # from the object's base centre
    rgba: tuple[float, float, float, float] | None = None  # None: the object's colour
    along_y: bool = False                                  # cylinder axis along y (wheels), else z


@dataclass(frozen=True)
class ObjectSpec:
    """A toy: its parts, mass, colour (its hue names it for the tracker) and grasp data."""

    name: str
    hue: float                 # degrees
    mass: float                # kg
    parts: tuple[Part, ...]
    height: float              # top above the table, m
    width: float               # extent across a grasp (along y), m
    lateral_friction: float = 0.9

    @property
    def rgba(self):
        return hue_rgba(self.hue)


BLACK = (0.08, 0.08, 0.08, 1.0)
GREY = (0.6, 0.6, 0.62, 1.0)

OBJECTS: dict[str, ObjectSpec] = {o.name: o for o in (
    ObjectSpec('tractor', 120, 0.10, (
        Part('box', (0.03, 0.02, 0.014), (0.0, 0.0, 0.022)),
        Part('box', (0.012, 0.016, 0.014), (-0.012, 0.0, 0.05)),
        Part('cylinder', (0.02, 0.008), (-0.015, 0.026, 0.02), BLACK, True),
        Part('cylinder', (0.02, 0.008), (-0.015, -0.026, 0.02), BLACK, True),
        Part('cylinder', (0.012, 0.006), (0.02, 0.024, 0.012), BLACK, True),
        Part('cylinder', (0.012, 0.006), (0.02, -0.024, 0.012), BLACK, True),
    ), height=0.064, width=0.06),
    ObjectSpec('hammer', 30, 0.07, (
        Part('box', (0.05, 0.009, 0.009), (0.0, 0.0, 0.009)),
        Part('box', (0.012, 0.028, 0.014), (0.045, 0.0, 0.014), GREY),
    ), height=0.028, width=0.018),
    ObjectSpec('ball', 0, 0.05, (Part('sphere', (0.028,), (0.0, 0.0, 0.028)),), height=0.056, width=0.056),
    ObjectSpec('bus', 60, 0.10, (
        Part('box', (0.045, 0.022, 0.022), (0.0, 0.0, 0.03)),
        Part('cylinder', (0.008, 0.048), (0.025, 0.0, 0.008), BLACK, True),
        Part('cylinder', (0.008, 0.048), (-0.025, 0.0, 0.008), BLACK, True),
    ), height=0.052, width=0.048),
    ObjectSpec('modi', 270, 0.05, (
        Part('cylinder', (0.022, 0.04), (0.0, 0.0, 0.02)),
        Part('sphere', (0.018,), (0.0, 0.0, 0.052)),
    ), height=0.07, width=0.044),
    ObjectSpec('car', 225, 0.08, (
        Part('box', (0.038, 0.02, 0.012), (0.0, 0.0, 0.02)),
        Part('box', (0.02, 0.018, 0.01), (-0.004, 0.0, 0.04)),
        Part('cylinder', (0.008, 0.044), (0.022, 0.0, 0.008), BLACK, True),
        Part('cylinder', (0.008, 0.044), (-0.022, 0.0, 0.008), BLACK, True),
    ), height=0.05, width=0.044),
    ObjectSpec('cup', 180, 0.06, (
        Part('cylinder', (0.026, 0.07), (0.0, 0.0, 0.035)),
        Part('box', (0.004, 0.012, 0.018), (0.0, 0.03, 0.038)),
    ), height=0.07, width=0.052),
    ObjectSpec('cubes', 310, 0.06, (
        Part('box', (0.018, 0.018, 0.018), (0.0, 0.0, 0.018)),
        Part('box', (0.016, 0.016, 0.016), (0.0, 0.0, 0.052)),
    ), height=0.068, width=0.036),
    ObjectSpec('spiky', 90, 0.05, (
        Part('sphere', (0.024,), (0.0, 0.0, 0.024)),
        *(Part('box', (0.004, 0.004, 0.006), o) for o in (
            (0.028, 0.0, 0.024), (-0.028, 0.0, 0.024), (0.0, 0.028, 0.024), (0.0, -0.028, 0.024), (0.0, 0.0, 0.052))),
    ), height=0.058, width=0.064),
)}

NAMES = tuple(OBJECTS)
