"""Point clouds to voxel keys (cloud_voxels): the in-place buffer path against a per-point Python
reference, the incremental key set against Python sets, and the PointField constants."""
import math

import numpy as np
import pytest
from sensor_msgs.msg import PointField

from planner_pkg.cloud_voxels import (FLOAT32, FLOAT64, KeySet, decode, points_batch, voxelize,
                                      xyz_layout)

RES = 0.25
EXTENT = 100.0


def reference_keys(points, resolution, max_extent):
    """Per point, with math.floor: the voxel index triple of every finite point within
    max_extent (independent of the vectorised encoding)."""
    out = set()
    for p in points.astype(np.float64).tolist():
        if all(math.isfinite(v) for v in p) and all(abs(v) <= max_extent for v in p):
            out.add(tuple(math.floor(v / resolution) for v in p))
    return out


def index_triples(keys):
    return {tuple(int(math.floor(v / RES)) for v in c) for c in decode(keys, RES).tolist()}


def cloud_buffer(points, dtype, point_step, offsets):
    """A PointCloud2-like buffer: x, y, z of `dtype` at `offsets`, other bytes filled with junk."""
    n = len(points)
    raw = np.full((n, point_step), 0xAB, dtype=np.uint8)
    for k, off in enumerate(offsets):
        col = np.ascontiguousarray(points[:, k].astype(dtype))
        raw[:, off:off + col.itemsize] = col.view(np.uint8).reshape(n, -1)
    return raw.tobytes()


def sample_points(n, seed, spread=120.0):
    rng = np.random.default_rng(seed)
    pts = rng.uniform(-spread, spread, (n, 3))
    pts[::7] = np.round(pts[::7] / RES) * RES          # points exactly on voxel faces
    pts[3] = [np.nan, 0.0, 0.0]
    pts[4] = [0.0, np.inf, 1.0]
    return pts


def test_point_field_constants_match_the_message():
    assert (FLOAT32, FLOAT64) == (PointField.FLOAT32, PointField.FLOAT64)


@pytest.mark.parametrize('spread', [120.0, 6.0])   # a sparse box (sorting), a dense one (bitmap)
@pytest.mark.parametrize('dtype, point_step, offsets', [
    ('<f4', 12, (0, 4, 8)),                 # the simulator's layout
    ('<f4', 16, (4, 8, 12)),                # padded, fields not first
    ('>f4', 12, (0, 4, 8)),                 # big-endian
    ('<f8', 32, (0, 8, 16)),                # float64 fields
])
def test_voxelize_matches_per_point_reference(dtype, point_step, offsets, spread, monkeypatch):
    import planner_pkg.cloud_voxels as cv
    monkeypatch.setattr(cv, 'CHUNK', 1000)          # many chunks: duplicates across chunks
    pts = sample_points(5000, 1, spread)
    pts[10] = [3000.0, 0.0, 0.0]                     # beyond max_extent
    stored = pts.astype(dtype).astype(np.float64)    # what the buffer holds
    data = cloud_buffer(pts, dtype, point_step, offsets)
    fields = [('x', offsets[0], FLOAT64 if dtype.endswith('8') else FLOAT32, 1),
              ('y', offsets[1], FLOAT64 if dtype.endswith('8') else FLOAT32, 1),
              ('z', offsets[2], FLOAT64 if dtype.endswith('8') else FLOAT32, 1)]
    layout = xyz_layout(fields, point_step, point_step * len(pts), len(pts), 1,
                        dtype.startswith('>'), len(data))
    assert layout is not None
    batch = voxelize(data, layout, RES, EXTENT)
    want = reference_keys(stored, RES, EXTENT)
    assert index_triples(batch.keys) == want
    assert np.all(np.diff(batch.keys) > 0)                        # sorted, unique
    finite = np.isfinite(stored).all(axis=1)
    assert batch.points == int(finite.sum())
    assert batch.far == int((finite & (np.abs(stored) > EXTENT).any(axis=1)).sum())
    same = points_batch(stored, RES, EXTENT)                      # the array path agrees
    assert np.array_equal(same.keys, batch.keys)
    assert (same.points, same.far) == (batch.points, batch.far)


def test_layouts_the_fast_path_leaves_to_the_general_reader():
    xyz = [('x', 0, FLOAT32, 1), ('y', 4, FLOAT32, 1), ('z', 8, FLOAT32, 1)]
    assert xyz_layout(xyz, 12, 120, 10, 1, False, 120) is not None
    assert xyz_layout(xyz[:2], 12, 120, 10, 1, False, 120) is None            # no z
    mixed = xyz[:2] + [('z', 8, FLOAT64, 1)]
    assert xyz_layout(mixed, 16, 160, 10, 1, False, 160) is None              # mixed types
    ints = [(n, o, 5, 1) for n, o, _t, _c in xyz]
    assert xyz_layout(ints, 12, 120, 10, 1, False, 120) is None               # INT32 fields
    assert xyz_layout(xyz, 12, 120, 10, 1, False, 119) is None                # short data
    assert xyz_layout(xyz, 8, 80, 10, 1, False, 80) is None                   # field past step
    assert xyz_layout(xyz, 12, 128, 10, 1, False, 128) is None                # padded rows


def test_empty_cloud():
    layout = xyz_layout([('x', 0, FLOAT32, 1), ('y', 4, FLOAT32, 1), ('z', 8, FLOAT32, 1)],
                        12, 0, 0, 1, False, 0)
    batch = voxelize(b'', layout, RES, EXTENT)
    assert len(batch.keys) == 0 and batch.points == 0 and batch.far == 0


def test_key_set_grows_like_a_python_set():
    rng = np.random.default_rng(2)
    ks, ref = KeySet(), set()
    for k in range(60):
        pts = rng.uniform(-5.0, 5.0 + k, (rng.integers(1, 3000), 3))
        keys = points_batch(pts, RES, EXTENT).keys
        new = ks.add(keys)
        assert set(new.tolist()) == set(keys.tolist()) - ref
        ref |= set(keys.tolist())
        assert len(ks) == len(ref)
    assert ks.keys().tolist() == sorted(ref)
    centres = decode(np.array(sorted(ref)), RES)
    box = ks.box(RES)
    assert np.allclose(box[0], centres.min(axis=0)) and np.allclose(box[1], centres.max(axis=0))
