"""PNG pictures of the scene, written with the standard library (zlib), atomically."""
from __future__ import annotations

import struct
import zlib
from pathlib import Path

import numpy as np

from .files import write_bytes_atomically


def write_png(path: str | Path, rgb: np.ndarray) -> Path:
    """Write an (height, width, 3) uint8 image as PNG; a reader never sees half a file."""
    rgb = np.ascontiguousarray(rgb, dtype=np.uint8)
    if rgb.ndim != 3 or rgb.shape[2] != 3:
        raise ValueError(f'expected an (height, width, 3) RGB image, got shape {rgb.shape}')
    h, w, _ = rgb.shape
    raw = b''.join(b'\x00' + rgb[y].tobytes() for y in range(h))   # filter type 0 per row

    def chunk(kind: bytes, data: bytes) -> bytes:
        return struct.pack('>I', len(data)) + kind + data + struct.pack('>I', zlib.crc32(kind + data) & 0xFFFFFFFF)

    png = (b'\x89PNG\r\n\x1a\n' + chunk(b'IHDR', struct.pack('>IIBBBBB', w, h, 8, 2, 0, 0, 0))
           + chunk(b'IDAT', zlib.compress(raw, 6)) + chunk(b'IEND', b''))
    return write_bytes_atomically(path, png)


def frame_strip(frames: list[np.ndarray], count: int = 6, gap: int = 4) -> np.ndarray:
    """``count`` frames evenly spaced over the motion, side by side on white."""
    if not frames:
        raise ValueError('no frames to put in a strip')
    pick = [frames[i] for i in np.linspace(0, len(frames) - 1, min(count, len(frames))).round().astype(int)]
    h, w, _ = pick[0].shape
    strip = np.full((h, len(pick) * (w + gap) - gap, 3), 255, dtype=np.uint8)
    for i, frame in enumerate(pick):
        strip[:, i * (w + gap):i * (w + gap) + w] = frame
    return strip
