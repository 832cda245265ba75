"""sensor_msgs/PointCloud2 <-> numpy (N, 3) xyz, for the obstacle clouds of sim, planner and NMPC.

Uses sensor_msgs_py when it is importable (a full ROS 2 install); otherwise an equivalent numpy
packer/reader, since the PyPI wheels do not ship sensor_msgs_py. Both produce the same layout:
fields x, y, z as float32 at offsets 0, 4, 8, point_step 12, height 1, little-endian, dense.
"""
from __future__ import annotations

import numpy as np
from sensor_msgs.msg import PointCloud2, PointField

try:  # pragma: no cover - depends on the ROS install
    from sensor_msgs_py import point_cloud2 as _pc2
except ImportError:
    _pc2 = None

_DTYPES = {PointField.INT8: 'i1', PointField.UINT8: 'u1', PointField.INT16: 'i2',
           PointField.UINT16: 'u2', PointField.INT32: 'i4', PointField.UINT32: 'u4',
           PointField.FLOAT32: 'f4', PointField.FLOAT64: 'f8'}


class CloudFormatError(ValueError):
    """A PointCloud2 that cannot be read as xyz points (missing fields, wrong sizes)."""


def xyz_to_cloud(points: np.ndarray, header) -> PointCloud2:
    """Pack (N, 3) points [m] into a PointCloud2 with float32 x, y, z; `header` gives frame and
    stamp."""
    pts = np.ascontiguousarray(np.asarray(points, dtype=np.float32).reshape(-1, 3))
    if _pc2 is not None:
        return _pc2.create_cloud_xyz32(header, pts)
    msg = PointCloud2()
    msg.header = header
    msg.height = 1
    msg.width = pts.shape[0]
    msg.fields = [PointField(name=n, offset=4 * i, datatype=PointField.FLOAT32, count=1)
                  for i, n in enumerate('xyz')]
    msg.is_bigendian = False
    msg.point_step = 12
    msg.row_step = 12 * pts.shape[0]
    msg.is_dense = True
    msg.data = pts.astype('<f4').tobytes()
    return msg


def cloud_to_xyz(msg: PointCloud2) -> np.ndarray:
    """Read x, y, z of every finite point as float64 (N, 3) [m], whatever the field layout.

    Raises CloudFormatError for clouds that are not self-consistent, so nodes can report them.
    """
    by_name = {f.name: f for f in msg.fields}
    missing = [n for n in 'xyz' if n not in by_name]
    if missing:
        raise CloudFormatError(f'PointCloud2 has no field(s) {missing}; fields: {sorted(by_name)}')
    count = msg.width * msg.height
    if msg.point_step <= 0 and count:
        raise CloudFormatError(f'PointCloud2 point_step {msg.point_step} is not positive')
    if msg.row_step < msg.width * msg.point_step or len(msg.data) < msg.row_step * msg.height:
        raise CloudFormatError(
            f'PointCloud2 data of {len(msg.data)} bytes does not hold {msg.height} rows of '
            f'{msg.width} points (point_step {msg.point_step}, row_step {msg.row_step})')
    if count == 0:
        return np.zeros((0, 3))
    order = '>' if msg.is_bigendian else '<'
    names, formats, offsets = [], [], []
    for n in 'xyz':
        f = by_name[n]
        size = np.dtype(_DTYPES[f.datatype]).itemsize if f.datatype in _DTYPES else 0
        if not size or f.offset + size > msg.point_step:
            raise CloudFormatError(f'PointCloud2 field {n} has datatype {f.datatype} at offset '
                                   f'{f.offset}, outside point_step {msg.point_step}')
        names.append(n)
        formats.append(order + _DTYPES[f.datatype])
        offsets.append(f.offset)
    dtype = np.dtype({'names': names, 'formats': formats, 'offsets': offsets,
                      'itemsize': msg.point_step})
    raw = np.frombuffer(bytes(msg.data), dtype=np.uint8)
    rows = raw[:msg.row_step * msg.height].reshape(msg.height, msg.row_step)
    rows = rows[:, :msg.width * msg.point_step].copy()
    structured = rows.reshape(-1).view(dtype)
    xyz = np.stack([structured[n].astype(np.float64) for n in 'xyz'], axis=-1)
    return xyz[np.isfinite(xyz).all(axis=1)]


def as_received(points: np.ndarray) -> np.ndarray:
    """What ``cloud_to_xyz(xyz_to_cloud(points, header))`` returns, without the message: the
    finite points rounded to float32, as they travel (float64 (N, 3) [m]). The headless
    runner (campaign_pkg) feeds the planner and the NMPC these, as the nodes receive them."""
    xyz = np.asarray(points, dtype=np.float32).reshape(-1, 3).astype(np.float64)
    return xyz[np.isfinite(xyz).all(axis=1)]


def read_cloud(msg: PointCloud2, frame_id: str, topic: str, logger):
    """The xyz points of a cloud expected in `frame_id`, or None (with a throttled error on
    `logger`) when it is in another frame or malformed: nodes ignore such input, never crash."""
    if msg.header.frame_id != frame_id:
        logger.error(f"{topic} in frame '{msg.header.frame_id}', expected '{frame_id}'; ignored",
                     throttle_duration_sec=5.0)
        return None
    try:
        return cloud_to_xyz(msg)
    except CloudFormatError as exc:
        logger.error(f'malformed {topic}: {exc}; ignored', throttle_duration_sec=5.0)
        return None
