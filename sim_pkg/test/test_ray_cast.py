"""Ray casting against exact geometry: each primitive at the distance computed by hand here, the
first surface occludes the rest, the voxel DDA agrees with its voxels as boxes."""
import math

import numpy as np
import pytest

from sim_pkg.sim.sensors.ray_cast import RayCaster
from sim_pkg.sim.sensors.voxel_cast import MAX_LEVEL, OCCUPIED, skip_grid, voxel_ranges
from sim_pkg.sim.worlds import Box, Cylinder, Sphere, VoxelSet, World


def world(*obstacles):
    return World('t', [-50.0, -50.0, -50.0], [50.0, 50.0, 50.0], obstacles)


def unit(*v):
    v = np.asarray(v, dtype=float)
    return v / np.linalg.norm(v)


def cast(w, origin, *dirs, max_range=20.0, ground=False):
    return RayCaster(w, ground).cast(np.asarray(origin, float), np.array(dirs), max_range)


def test_box_faces_edges_and_a_yawed_corner():
    w = world(Box((5.0, 0.0, 0.0), (2.0, 2.0, 2.0)))
    a = math.atan2(0.5, 4.0)          # hits the face x = 4 at y = 0.5
    assert cast(w, (0, 0, 0), (1, 0, 0), (math.cos(a), math.sin(a), 0.0)) == pytest.approx(
        [4.0, 4.0 / math.cos(a)], abs=1e-12)
    # just past the edge (y = 1.0 at x = 4 is the edge; 1.01 misses), and pointing away
    b = math.atan2(1.01, 4.0)
    assert np.all(np.isinf(cast(w, (0, 0, 0), (math.cos(b), math.sin(b), 0.0), (-1, 0, 0))))
    # yawed 45 deg: a vertical edge points at the origin, sqrt(2) from the centre
    w45 = world(Box((5.0, 0.0, 0.0), (2.0, 2.0, 2.0), yaw=math.pi / 4))
    assert cast(w45, (0, 0, 0), (1, 0, 0))[0] == pytest.approx(5.0 - math.sqrt(2.0), abs=1e-12)


def test_sphere_on_and_off_axis():
    w = world(Sphere((0.0, 6.0, 0.0), 1.5))
    a = 0.2                            # rad off the centre line, < asin(1.5 / 6)
    expected = 6.0 * math.cos(a) - math.sqrt(1.5 ** 2 - (6.0 * math.sin(a)) ** 2)
    assert cast(w, (0, 0, 0), (0, 1, 0), (math.sin(a), math.cos(a), 0.0)) == pytest.approx(
        [4.5, expected], abs=1e-12)
    tangent_miss = math.asin(1.5 / 6.0) + 1e-6
    assert np.isinf(cast(w, (0, 0, 0), (math.sin(tangent_miss), math.cos(tangent_miss), 0))[0])


def test_cylinder_side_cap_and_a_ray_passing_over_it():
    w = world(Cylinder((0.0, -5.0), 1.0, 0.0, 3.0))
    assert cast(w, (0, 0, 1), (0, -1, 0))[0] == pytest.approx(4.0, abs=1e-12)       # side
    assert cast(w, (0.3, -5.2, 7.0), (0, 0, -1))[0] == pytest.approx(4.0, abs=1e-12)  # top cap
    over = unit(0.0, -4.0, 1.2)       # at the side (y = -4) it is at z = 3.2 > 3, cap at 3.33
    assert np.isinf(cast(w, (0, 0, 2), over)[0])
    taller = world(Cylinder((0.0, -5.0), 1.0, 0.0, 4.0))
    assert cast(taller, (0, 0, 2), over)[0] == pytest.approx(math.hypot(4.0, 1.2), abs=1e-12)


def test_ground_range_limit_and_inside():
    w = world(Sphere((12.0, 0.0, 2.0), 1.0), Box((0.0, -6.0, 2.0), (1.0, 1.0, 1.0)))
    down = (math.cos(math.radians(30)), 0.0, -math.sin(math.radians(30)))
    assert cast(w, (0, 5, 2), down, ground=True)[0] == pytest.approx(4.0, abs=1e-12)
    assert np.isinf(cast(w, (0, 5, 2), down, ground=False)[0])
    assert np.isinf(cast(w, (0, 0, 2), (1, 0, 0), max_range=10.0)[0])     # sphere at 11 m
    assert cast(w, (5, 0, 2), (1, 0, 0), max_range=10.0)[0] == pytest.approx(6.0)
    assert cast(w, (0.1, -6, 2), (0, 0, 1))[0] == 0.0                       # inside the box


def test_first_surface_occludes_what_is_behind():
    wall = Box((3.0, 0.0, 0.0), (0.2, 10.0, 10.0))
    w = world(wall, Box((6.0, 0.0, 0.0), (1.0, 1.0, 1.0)), Sphere((6.0, 2.0, 0.0), 0.5))
    rng = np.random.default_rng(1)
    dirs = rng.standard_normal((5000, 3))
    dirs /= np.linalg.norm(dirs, axis=1)[:, None]
    r = cast(w, (0, 0, 0), *dirs)
    hit = np.isfinite(r)
    pts = r[hit, None] * dirs[hit]
    assert hit.sum() > 200 and np.all(pts[:, 0] <= 2.9 + 1e-9)   # nothing behind the wall
    # what a ray-cast sensor returns lies on a surface: the wall's face x = 2.9
    assert np.abs(wall.signed_distance(pts)).max() < 1e-9
    # the paper's see-through surface sensor reports the hidden box and sphere
    seen_through = w.points_within(np.zeros(3), 20.0, 0.25)
    assert np.sum(np.abs(w.obstacles[1].signed_distance(seen_through)) < 1e-9) > 50
    assert np.sum(np.abs(w.obstacles[2].signed_distance(seen_through)) < 1e-9) > 10
    # without the wall the same rays reach the box and the sphere
    r2 = cast(world(*w.obstacles[1:]), (0, 0, 0), *dirs)
    assert np.isfinite(r2).sum() > 0 and np.all(r2[np.isfinite(r2)] > 5.0)


def test_voxel_dda_hits_faces_and_agrees_with_its_voxels_as_boxes():
    occ = np.zeros((10, 10, 10), dtype=bool)
    occ[6, 2, 2] = True               # the cube [3, 3.5] x [1, 1.5] x [1, 1.5] at r = 0.5
    vs = VoxelSet(occ, 0.5)
    o = np.array([0.0, 1.25, 1.25])
    assert voxel_ranges(vs, o, np.array([[1.0, 0, 0]]), 20.0)[0] == pytest.approx(3.0, abs=1e-12)
    d = unit(3.0, -0.05, 0.05)
    assert voxel_ranges(vs, o, d[None], 20.0)[0] == pytest.approx(
        math.hypot(3.0, 0.05, 0.05), abs=1e-12)
    # a random voxel world, from inside and outside the grid: DDA = slab tests on its cubes
    rng = np.random.default_rng(4)
    occ = rng.random((12, 9, 7)) < 0.08
    vs = VoxelSet(occ, 0.7)
    boxes = [Box(tuple((i + 0.5) * 0.7), (0.7, 0.7, 0.7)) for i in np.argwhere(occ)]
    dirs = rng.standard_normal((3000, 3))
    dirs /= np.linalg.norm(dirs, axis=1)[:, None]
    for origin in ([0.35, 3.5, 2.45], [-1.0, -1.5, 2.0]):
        origin = np.asarray(origin)
        assert not vs.contains(origin[None])[0]
        got = voxel_ranges(vs, origin, dirs, 8.0)
        want = RayCaster(world(*boxes)).cast(origin, dirs, 8.0)
        assert np.isfinite(want).sum() > 100
        assert np.array_equal(np.isfinite(got), np.isfinite(want))
        assert np.allclose(got[np.isfinite(got)], want[np.isfinite(want)], atol=1e-9)


def test_skip_grid_names_the_largest_empty_aligned_block():
    """skip[c] = 255 on an occupied voxel, else the largest L <= MAX_LEVEL whose aligned block
    of 2^L voxels per edge around c is empty: checked block by block against the occupancy."""
    rng = np.random.default_rng(2)
    occ = np.zeros((37, 20, 45), dtype=bool)
    occ[tuple(rng.integers(0, (37, 20, 45), (25, 3)).T)] = True
    skip = skip_grid(VoxelSet(occ, 0.5))
    assert skip.shape == (64, 64, 64)            # padded to whole 64-voxel blocks, free
    padded = np.zeros(skip.shape, dtype=bool)
    padded[:37, :20, :45] = occ
    for c in rng.integers(0, skip.shape, (400, 3)).tolist() + np.argwhere(occ).tolist():
        if padded[tuple(c)]:
            assert skip[tuple(c)] == OCCUPIED
            continue
        def empty(level):
            lo = (np.array(c) >> level) << level
            return not padded[tuple(slice(a, a + (1 << level)) for a in lo)].any()
        want = max(L for L in range(MAX_LEVEL + 1) if empty(L))
        assert skip[tuple(c)] == want, (c, skip[tuple(c)], want)


def dda_reference(vs: VoxelSet, o: np.ndarray, d: np.ndarray, max_range: float) -> float:
    """The cell-by-cell 3-D DDA (Amanatides & Woo 1987) of one ray from inside the grid, in
    plain Python: the entry range of the first occupied voxel (ties: x before y before z)."""
    r, shape = vs.resolution, vs.occupancy.shape
    cell = [int(math.floor(o[k] / r)) for k in range(3)]
    step = [int(np.sign(d[k])) for k in range(3)]
    t_max = [((cell[k] + (step[k] > 0)) * r - o[k]) / d[k] if step[k] else math.inf
             for k in range(3)]
    t_delta = [r / abs(d[k]) if step[k] else math.inf for k in range(3)]
    t = 0.0
    while t <= max_range and all(0 <= cell[k] < shape[k] for k in range(3)):
        if vs.occupancy[tuple(cell)]:
            return t
        k = min(range(3), key=lambda a: t_max[a])
        t = t_max[k]
        cell[k] += step[k]
        t_max[k] += t_delta[k]
    return math.inf


def test_voxel_skipping_is_exact_on_ties_and_far_rays():
    """Empty-space skipping in a sparse 80^3 world (jumps of up to 64 voxels) against the
    voxels as boxes for random rays, from inside and outside the grid, ranges 3 and 60 m; and
    against the cell-by-cell DDA for rays along the axes and diagonals from voxel corners and
    faces (ties of the slab exits: such a ray that only touches a voxel's edge or corner, or
    runs along its face, meets it or not as the DDA's order of steps says, not as a closed
    box would)."""
    rng = np.random.default_rng(11)
    occ = np.zeros((80, 80, 80), dtype=bool)
    occ[tuple(rng.integers(0, 80, (3000, 3)).T)] = True
    occ[40:44, 40:44, 40:44] = False
    vs = VoxelSet(occ, 0.5)
    boxes = World('b', [0, 0, 0], [40, 40, 40],
                  tuple(Box(tuple((i + 0.5) * 0.5), (0.5, 0.5, 0.5)) for i in np.argwhere(occ)))
    dirs = rng.standard_normal((4000, 3))
    dirs /= np.linalg.norm(dirs, axis=1)[:, None]
    caster = RayCaster(boxes)
    hits = 0
    for origin in ([20.1, 20.2, 20.3], [-3.0, 17.0, 45.0]):
        for max_range in (3.0, 60.0):
            got = voxel_ranges(vs, np.asarray(origin), dirs, max_range)
            want = caster.cast(origin, dirs, max_range)
            assert np.array_equal(np.isfinite(got), np.isfinite(want)), origin
            assert np.allclose(got[np.isfinite(got)], want[np.isfinite(want)], atol=1e-9)
            hits += np.isfinite(got).sum()
    assert hits > 1000
    axes = np.array([[x, y, z] for x in (-1, 0, 1) for y in (-1, 0, 1) for z in (-1, 0, 1)
                     if (x, y, z) != (0, 0, 0)], dtype=float)
    axes /= np.linalg.norm(axes, axis=1)[:, None]
    hits = 0
    for origin in ([20.0, 20.0, 20.0], [20.25, 20.0, 21.1], [20.25, 20.75, 21.25]):
        o = np.asarray(origin)
        got = voxel_ranges(vs, o, axes, 60.0)
        want = [dda_reference(vs, o, d, 60.0) for d in axes]
        assert np.allclose(got, want, atol=1e-9, rtol=0.0), (origin, got, want)
        hits += np.isfinite(got).sum()
    assert hits > 10


def test_caster_uses_the_voxel_sets_of_a_world():
    occ = np.zeros((4, 4, 4), dtype=bool)
    occ[3, 0, 0] = True
    w = World('v', [0, 0, 0], [4, 4, 4], (VoxelSet(occ, 1.0),))
    assert cast(w, (0.5, 0.5, 0.5), (1, 0, 0))[0] == pytest.approx(2.5)


def test_culling_keeps_every_hit_of_every_ray():
    """The azimuth bins and bounding-sphere test drop only pairs that cannot meet: the cast
    equals every ray solved against every primitive (seeded world of all kinds, yawed boxes,
    origins inside footprints and bounding spheres, rays near the vertical and across +-pi)."""
    rng = np.random.default_rng(7)
    obs = []
    for _ in range(15):
        obs.append(Box(tuple(rng.uniform(-8, 8, 3)), tuple(rng.uniform(0.3, 4, 3)),
                       float(rng.uniform(-3, 3))))
        obs.append(Sphere(tuple(rng.uniform(-8, 8, 3)), float(rng.uniform(0.2, 2))))
        z0 = float(rng.uniform(-3, 3))
        obs.append(Cylinder(tuple(rng.uniform(-8, 8, 2)), float(rng.uniform(0.2, 1.5)), z0,
                            z0 + float(rng.uniform(0.5, 9))))
    dirs = rng.standard_normal((4000, 3))
    dirs[:50, :2] *= 1e-9                                   # nearly vertical
    dirs[50:100, 1] = rng.choice([-1e-12, 0.0, 1e-12], 50)  # azimuth about +-pi and 0
    dirs /= np.linalg.norm(dirs, axis=1)[:, None]
    for ground in (False, True):
        caster = RayCaster(world(*obs), ground=ground)
        for _ in range(6):
            o = rng.uniform([-9, -9, 0.5], [9, 9, 9])
            got = caster.cast(o, dirs, 12.0)
            want = np.full(len(dirs), np.inf)
            if ground:    # the ground first cuts rays short: what it hides must stay hidden
                want = np.where(dirs[:, 2] < 0, o[2] / np.maximum(-dirs[:, 2], 1e-300), np.inf)
            for j, solve in zip(caster._row, [caster._solvers[k] for k in caster._kind]):
                want = np.minimum(want, solve(o, dirs, np.full(len(dirs), j)))
            want[want > 12.0] = np.inf
            assert np.isfinite(want).sum() > 100
            assert np.array_equal(got, want)
