"""The positions of a serialized nav_msgs/Path (CDR, as a raw subscription delivers it), read
without rclpy.

Why: rclpy deserializes a message in one C call that holds the GIL; for a long path no other
thread (the control timer) runs that long. Read here, in the smoothing worker, the parse is
Python and the interpreter keeps switching to the control loop.
"""
from __future__ import annotations

import struct

import numpy as np

_ENCAPSULATION = 4        # CDR header: representation id (2 bytes) + options (2 bytes)


class PathFormatError(ValueError):
    """The bytes are not a CDR-serialized nav_msgs/Path."""


class _Reader:
    def __init__(self, data: bytes) -> None:
        if len(data) < _ENCAPSULATION or data[0] != 0 or data[1] not in (0, 1):
            raise PathFormatError('not a CDR (XCDR1) message')
        self.data = data
        self.endian = '<' if data[1] == 1 else '>'
        self.pos = _ENCAPSULATION

    def align(self, n: int) -> None:
        rel = self.pos - _ENCAPSULATION
        self.pos += (-rel) % n

    def unpack(self, fmt: str, size: int, align: int):
        self.align(align)
        if self.pos + size > len(self.data):
            raise PathFormatError('truncated message')
        out = struct.unpack_from(self.endian + fmt, self.data, self.pos)
        self.pos += size
        return out

    def string(self) -> str:
        (length,) = self.unpack('I', 4, 4)
        if length == 0 or self.pos + length > len(self.data):
            raise PathFormatError('bad string')
        text = self.data[self.pos:self.pos + length - 1].decode('utf-8', 'replace')
        self.pos += length
        return text


def path_points(data: bytes) -> tuple[str, np.ndarray]:
    """(header.frame_id, (n, 3) pose positions [m]) of a serialized nav_msgs/Path."""
    r = _Reader(bytes(data))
    r.unpack('iI', 8, 4)                  # header.stamp
    frame_id = r.string()
    (count,) = r.unpack('I', 4, 4)
    if count > (len(r.data) - r.pos) // 64:
        raise PathFormatError(f'{count} poses do not fit in {len(r.data)} bytes')
    points = np.empty((count, 3))
    for i in range(count):
        r.unpack('iI', 8, 4)              # pose header stamp
        r.string()                        # pose header frame_id
        points[i] = r.unpack('3d', 24, 8)
        r.unpack('4d', 32, 8)             # orientation
    return frame_id, points


def path_stamp(data: bytes) -> int:
    """header.stamp [ns] of a serialized nav_msgs/Path (read from its first bytes only)."""
    sec, nanosec = _Reader(bytes(data[:_ENCAPSULATION + 8])).unpack('iI', 8, 4)
    return sec * 1_000_000_000 + nanosec
