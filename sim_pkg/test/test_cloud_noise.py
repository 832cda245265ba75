"""Cloud noise: range sigma along the ray, dropout rate and outlier fraction within stated
(4-sigma) tolerances for a seed; deterministic per (seed, step, vehicle); off = unchanged."""
import math

import numpy as np
import pytest

from sim_pkg.sim.sensors.cloud_noise import CloudNoise

N = 40000
R, R_DET = 5.0, 10.0
ORIGIN = np.array([1.0, -2.0, 3.0])


def sphere_points():
    """N returns at range R from ORIGIN, directions spread over the sphere (fixed, not random)."""
    i = np.arange(N) + 0.5
    z = 1 - 2 * i / N
    phi = i * math.pi * (3 - math.sqrt(5))
    u = np.column_stack([np.sqrt(1 - z * z) * np.cos(phi), np.sqrt(1 - z * z) * np.sin(phi), z])
    return ORIGIN + R * u, u


def test_range_noise_is_gaussian_along_each_ray():
    pts, u = sphere_points()
    out = CloudNoise(range_sigma=0.05, seed=3).apply(pts, ORIGIN, R_DET, step=11)
    rel = out - ORIGIN
    err = np.linalg.norm(rel, axis=1) - R
    assert len(out) == N
    assert abs(err.mean()) < 4 * 0.05 / math.sqrt(N)
    assert err.std() == pytest.approx(0.05, rel=4 / math.sqrt(2 * N))
    # each point stays on its own ray from the origin
    assert np.abs(np.cross(rel, u)).max() < 1e-12 and np.all(np.einsum('ij,ij->i', rel, u) > 0)


def test_dropout_rate_and_outlier_fraction():
    pts, _ = sphere_points()
    p, f = 0.1, 0.05
    out = CloudNoise(dropout=p, outlier_fraction=f, seed=5).apply(pts, ORIGIN, R_DET, step=2)
    kept = len(out) / N
    assert kept == pytest.approx(1 - p, abs=4 * math.sqrt(p * (1 - p) / N))
    r = np.linalg.norm(out - ORIGIN, axis=1)
    stray = np.abs(r - R) > 1e-9                 # no range noise: the true returns are at R
    n = len(out)
    assert stray.mean() == pytest.approx(f, abs=4 * math.sqrt(f * (1 - f) / n))
    # outliers: uniform in the ball of radius r_det, so (r / r_det)^3 is uniform on [0, 1]
    assert r.max() <= R_DET
    cube = (r[stray] / R_DET) ** 3
    assert cube.mean() == pytest.approx(0.5, abs=4 * math.sqrt(1 / 12 / len(cube)))


def test_deterministic_per_seed_step_and_vehicle():
    pts, _ = sphere_points()
    noise = CloudNoise(range_sigma=0.02, dropout=0.05, outlier_fraction=0.01, seed=9)
    a = noise.apply(pts, ORIGIN, R_DET, step=40, vehicle=1)
    assert np.array_equal(a, noise.apply(pts, ORIGIN, R_DET, step=40, vehicle=1))
    for other in (noise.apply(pts, ORIGIN, R_DET, step=41, vehicle=1),
                  noise.apply(pts, ORIGIN, R_DET, step=40, vehicle=0),
                  CloudNoise(0.02, 0.05, 0.01, seed=10).apply(pts, ORIGIN, R_DET, 40, 1)):
        assert other.shape != a.shape or not np.array_equal(other, a)


def test_no_noise_returns_the_cloud_unchanged_and_bad_values_are_refused():
    pts, _ = sphere_points()
    assert np.array_equal(CloudNoise().apply(pts, ORIGIN, R_DET, 0), pts)
    assert CloudNoise(0.1).apply(np.empty((0, 3)), ORIGIN, R_DET, 0).shape == (0, 3)
    for bad in ({'range_sigma': -0.1}, {'dropout': 1.1}, {'outlier_fraction': -0.1},
                {'seed': -1}):
        with pytest.raises(ValueError):
            CloudNoise(**bad)
