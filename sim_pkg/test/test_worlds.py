"""Unit tests for sim_pkg.sim.worlds: exact geometry, sampling guarantees, file formats, built-ins.

Expected values are computed by hand or by brute force independent of the module's algorithms.
"""
import itertools
import math

import numpy as np
import pytest

from sim_pkg.sim.worlds import (
    Box, Cylinder, Sphere, VoxelSet, World, WorldFormatError, builtin_world_names, load_world,
)

SQ2 = math.sqrt(2.0)


def world_of(*obstacles):
    return World('test', [-50, -50, -50], [50, 50, 50], obstacles)


# ----------------------------------------------------------------------------- primitives

@pytest.mark.parametrize('point, expected', [
    ((3, 2, 3), 1.0),                  # outside +x face (box spans x 0..2, y 0..4, z 0..6)
    ((1, -0.5, 3), 0.5),               # outside -y face
    ((3, 5, 3), SQ2),                  # outside an edge
    ((3, 5, 8), math.sqrt(6.0)),       # outside a corner
    ((-1, -2, -3), math.sqrt(14.0)),   # outside the opposite corner
    ((2, 1, 1), 0.0),                  # on a face
    ((1.5, 2, 3), -0.5),               # inside, nearest face x = 2
    ((1, 2, 3), -1.0),                 # centre: nearest faces are x = 0 / x = 2
])
def test_box_signed_distance(point, expected):
    box = Box((1, 2, 3), (2, 4, 6))
    assert box.signed_distance(np.array([point], float))[0] == pytest.approx(expected, abs=1e-12)


@pytest.mark.parametrize('yaw, point, expected', [
    (math.pi / 4, (2, 0, 0), 2 - SQ2),          # a vertical edge points along +x
    (math.pi / 4, (0, 0, 0), -1.0),
    (math.pi / 4, (1, 0, 0), -(1 - 1 / SQ2)),   # inside, nearest face has normal (1, 1)/sqrt2
    (math.pi / 4, (0, 0, 1.5), 0.5),            # above the top face
    (math.pi / 2, (1.5, 0, 0), 0.5),            # 4 m side turned to lie along y
    (math.pi / 2, (0, 2.5, 0), 0.5),
])
def test_yawed_box_signed_distance(yaw, point, expected):
    size = (2, 2, 2) if yaw == math.pi / 4 else (4, 2, 2)
    box = Box((0, 0, 0), size, yaw)
    assert box.signed_distance(np.array([point], float))[0] == pytest.approx(expected, abs=1e-12)


@pytest.mark.parametrize('point, expected', [
    ((1, 1, 5), 2.0), ((4, 5, 1), 3.0), ((3, 1, 1), 0.0), ((1, 1, 1), -2.0), ((1, 1, 2.5), -0.5),
])
def test_sphere_signed_distance(point, expected):
    sphere = Sphere((1, 1, 1), 2.0)
    got = sphere.signed_distance(np.array([point], float))[0]
    assert got == pytest.approx(expected, abs=1e-12)


@pytest.mark.parametrize('point, expected', [
    ((3, 0, 2), 2.0),            # beside the side
    ((0.5, 0, 6), 2.0),          # above the top cap
    ((0, 0, -1), 1.0),           # below the bottom cap (the cylinder starts at z = 0)
    ((4, 0, 8), 5.0),            # off the top rim: (3, 4) from the rim circle
    ((0, -4, -4), 5.0),          # off the bottom rim
    ((0, 1, 4), 0.0),            # on the rim
    ((0.8, 0, 2), -0.2),         # inside, near the side
    ((0, 0, 3.9), -0.1),         # inside, near the top cap
    ((0, 0, 2), -1.0),           # on the axis, side nearer than the caps
])
def test_cylinder_signed_distance(point, expected):
    cyl = Cylinder((0, 0), 1.0, 0.0, 4.0)
    assert cyl.signed_distance(np.array([point], float))[0] == pytest.approx(expected, abs=1e-12)


def test_world_distance_is_min_over_obstacles_and_inf_when_empty():
    world = world_of(Sphere((0, 0, 0), 1.0), Box((10, 0, 0), (2, 2, 2)))
    assert world.distance([5, 0, 0]) == pytest.approx(4.0)
    assert world.distance([8, 0, 0]) == pytest.approx(1.0)
    assert list(world.is_occupied([[0, 0, 1], [9, 1, 1], [5, 0, 0]])) == [True, True, False]
    empty = World('e', [0, 0, 0], [1, 1, 1])
    assert np.all(np.isinf(empty.signed_distance(np.zeros((4, 3)))))
    assert not empty.is_occupied([0.5, 0.5, 0.5])[0]


def test_world_distance_of_one_point_is_the_minimum_over_every_obstacle():
    """distance() skips obstacles whose bounding box is farther than the nearest surface found:
    the value is exactly the minimum over every obstacle (signed_distance), inside or out, and
    follows a moved obstacle (a world event)."""
    rng = np.random.default_rng(5)
    obstacles = [Box(rng.uniform(-8, 8, 3), rng.uniform(0.5, 4, 3), yaw=float(rng.uniform(0, 3)))
                 for _ in range(4)]
    obstacles += [Sphere(rng.uniform(-8, 8, 3), float(rng.uniform(0.5, 2))) for _ in range(3)]
    obstacles += [Cylinder(rng.uniform(-8, 8, 2), float(rng.uniform(0.3, 2)), -1.0, 5.0)
                  for _ in range(3)]
    world = world_of(*obstacles)
    inside = [(*ob.center, 2.0) if isinstance(ob, Cylinder) else ob.center for ob in obstacles]
    points = np.vstack([rng.uniform(-12, 12, (400, 3)), np.array(inside, dtype=float)])
    for _ in range(2):
        for q in points:
            want = min(float(ob.signed_distance(q[None, :])[0]) for ob in world.obstacles)
            assert world.distance(q) == want == float(world.signed_distance(q)[0])
        world.replace_obstacle(0, Sphere((0.0, 0.0, 0.0), 3.0))


@pytest.mark.parametrize('ob', [
    Box((1, 2, 3), (2, 4, 6)), Box((0, 0, 1), (3, 1, 2), yaw=0.7), Sphere((1, 0, 2), 1.5),
    Cylinder((2, -1), 0.8, 1.0, 4.0),
])
def test_closest_surface_point_is_on_surface_and_at_signed_distance(ob):
    rng = np.random.default_rng(3)
    for p in rng.uniform(-6, 8, (200, 3)):
        q = ob.closest_surface_point(p)
        assert abs(ob.signed_distance(q[None])[0]) < 1e-9
        depth = abs(ob.signed_distance(p[None])[0])
        assert np.linalg.norm(q - p) == pytest.approx(depth, abs=1e-9)


# ----------------------------------------------------------------------------- sampling

def _faces_covered(ob, pts):
    """Which faces/caps/sides of a primitive hold sample points."""
    if isinstance(ob, Box):
        local = np.abs(ob._to_local(pts)) - 0.5 * np.asarray(ob.size)
        signs = np.sign(ob._to_local(pts))
        return {(a, s) for a in range(3) for s in (-1, 1)
                if np.any((np.abs(local[:, a]) < 1e-9) & (signs[:, a] == s))}
    if isinstance(ob, Cylinder):
        rho = np.linalg.norm(pts[:, :2] - np.asarray(ob.center), axis=1)
        z = pts[:, 2]
        return {name for name, m in [
            ('side', (np.abs(rho - ob.radius) < 1e-9) & (z > ob.z_min) & (z < ob.z_max)),
            ('bottom', (np.abs(z - ob.z_min) < 1e-9) & (rho < ob.radius)),
            ('top', (np.abs(z - ob.z_max) < 1e-9) & (rho < ob.radius))] if np.any(m)}
    return {'sphere'} if len(pts) else set()


PRIMITIVES = [Box((1, 2, 3), (2, 4, 6)), Box((0, 0, 1), (3, 1, 2), yaw=0.7),
              Sphere((1, 0, 2), 1.5), Cylinder((2, -1), 0.8, 1.0, 4.0)]
EXPECTED_FACES = [{(a, s) for a in range(3) for s in (-1, 1)}] * 2 + [{'sphere'},
                                                                      {'side', 'bottom', 'top'}]


@pytest.mark.parametrize('ob, faces', list(zip(PRIMITIVES, EXPECTED_FACES)))
def test_surface_points_lie_on_and_cover_each_primitive(ob, faces):
    spacing = 0.4
    world = world_of(ob)
    pts = world.surface_points(spacing)
    assert pts.dtype == np.float64 and pts.shape[1] == 3
    assert np.max(np.abs(ob.signed_distance(pts))) < 1e-9
    assert _faces_covered(ob, pts) == faces
    fine = ob.surface_points(0.1)  # every surface spot has a sample within ~spacing
    gaps = np.min(np.linalg.norm(fine[:, None, :] - pts[None, :, :], axis=2), axis=1)
    assert gaps.max() <= spacing
    assert world.surface_points(spacing) is pts  # cached


def test_surface_points_cover_every_obstacle_of_a_world():
    world = world_of(*PRIMITIVES)
    pts = world.surface_points(0.5)
    on = np.abs(np.stack([ob.signed_distance(pts) for ob in PRIMITIVES])) < 1e-9
    assert np.all(on.any(axis=0)) and np.all(on.any(axis=1))


def _near_world():
    """Obstacles whose closest point is 9.9 m from the origin but whose 2 m samples all lie
    farther than 10 m, plus one box 10.5 m away."""
    phi = math.radians(22.5)  # puts the origin's direction between two side sample columns
    return [Sphere((12.9, 0, 0), 3.0),
            Box((10.4, 0, 0), (1, 6, 6)),
            Cylinder((-10.9 * math.cos(phi), -10.9 * math.sin(phi)), 1.0, -1.0, 1.0),
            Box((0, 0, -11.0), (2, 2, 1))]


def test_points_within_includes_every_obstacle_in_range_despite_coarse_sampling():
    obstacles = _near_world()
    world = world_of(*obstacles)
    c, radius, spacing = np.zeros(3), 10.0, 2.0
    assert [round(ob.signed_distance(c[None])[0], 9) for ob in obstacles] == [9.9, 9.9, 9.9, 10.5]
    for ob in obstacles[:3]:  # the sampling alone would miss them
        assert np.all(np.linalg.norm(ob.surface_points(spacing), axis=1) > radius)
    pts = world.points_within(c, radius, spacing)
    assert len(pts) and np.all(np.linalg.norm(pts - c, axis=1) <= radius + 1e-12)
    on = [np.abs(ob.signed_distance(pts)) < 1e-9 for ob in obstacles]
    assert [bool(m.any()) for m in on] == [True, True, True, False]
    assert np.all(np.any(on, axis=0))  # every point is on some surface
    assert np.min(np.linalg.norm(pts, axis=1)) == pytest.approx(9.9, abs=1e-9)


def test_points_within_returns_all_samples_in_range():
    world = world_of(*PRIMITIVES)
    c = np.array([0.5, 0.5, 2.0])
    samples = world.surface_points(0.3)
    expected = samples[np.linalg.norm(samples - c, axis=1) <= 2.5]
    got = world.points_within(c, 2.5, 0.3)
    assert len(expected) > 20
    assert np.all(np.min(np.linalg.norm(expected[:, None] - got[None], axis=2), axis=1) == 0.0)


def test_points_within_is_empty_when_everything_is_out_of_range():
    world = world_of(*_near_world())
    pts = world.points_within([-30, 0, 0], 10.0, 2.0)
    assert pts.shape == (0, 3)
    assert world_of().points_within([0, 0, 0], 10.0, 1.0).shape == (0, 3)


def test_points_within_from_inside_an_obstacle_gives_its_nearest_surface():
    world = world_of(Box((0, 0, 0), (10, 10, 10)))
    pts = world.points_within([4.0, 0, 0], 1.5, 0.5)
    assert np.min(np.linalg.norm(pts - [4, 0, 0], axis=1)) == pytest.approx(1.0)
    assert world.points_within([0, 0, 0], 4.0, 0.5).shape == (0, 3)  # 5 m deep


# ----------------------------------------------------------------------------- voxel maps

def _brute_signed_distance(occ, r, p):
    """Signed distance to the union of closed voxel boxes; outside the grid is free."""
    def to_boxes(idx):
        if not len(idx):
            return math.inf
        gap = np.maximum(np.maximum(idx * r - p, p - (idx + 1) * r), 0.0)
        return float(np.linalg.norm(gap, axis=1).min())
    d = to_boxes(np.argwhere(occ))
    if d > 0:
        return d
    extent = np.asarray(occ.shape) * r
    return -min(to_boxes(np.argwhere(~occ)), float(np.minimum(p, extent - p).min()))


TINY = 'voxel 3 4 2\n0 0 0\n2 3 1\n1 1 0\n1 2 0\n'


def test_tiny_3dmap_bounds_occupancy_and_exact_distance(tmp_path):
    path = tmp_path / 'tiny.3dmap'
    path.write_text(TINY)
    r = 0.5
    world = load_world(str(path), resolution=r)
    assert world.name == 'tiny' and world.start is None
    np.testing.assert_array_equal(world.bounds_min, [0, 0, 0])
    np.testing.assert_array_equal(world.bounds_max, [1.5, 2.0, 1.0])
    (vox,) = world.obstacles
    assert isinstance(vox, VoxelSet) and vox.count == 4
    blocked = {(0, 0, 0), (2, 3, 1), (1, 1, 0), (1, 2, 0)}
    cells = list(itertools.product(range(3), range(4), range(2)))
    centres = (np.array(cells) + 0.5) * r
    assert list(world.is_occupied(centres)) == [c in blocked for c in cells]
    # faces and corners count as occupied: x = 0.5 is the -x face of voxel (1, 1, 0)
    on_faces = [[0.5, 0.75, 0.25], [1.0, 0.75, 0.25], [1.0, 1.5, 0.5], [1.5, 2.0, 1.0]]
    assert np.all(world.is_occupied(on_faces))
    assert not np.any(world.is_occupied([[1.2, 0.2, 0.2], [1.0, 0.25, 0.25], [1.5, 2.0, 0.4]]))
    assert world.distance([-1.0, 0.25, 0.25]) == pytest.approx(1.0)       # off voxel (0, 0, 0)
    assert world.distance([0.75, 1.25, 0.25]) == pytest.approx(-0.25)     # in voxel (1, 2, 0)
    assert world.distance([0.75, 1.0, 0.25]) == pytest.approx(-0.25)      # between two voxels
    rng = np.random.default_rng(0)
    pts = rng.uniform(-1.0, 2.5, (300, 3))
    expected = [_brute_signed_distance(vox.occupancy, r, p) for p in pts]
    np.testing.assert_allclose(world.signed_distance(pts), expected, atol=1e-12)


@pytest.mark.parametrize('shape, density, r', [
    ((13, 9, 11), 0.1, 0.7), ((6, 7, 5), 0.8, 1.3), ((9, 10, 8), 0.02, 0.25),
    ((3, 3, 3), 1.0, 1.0),
])
def test_voxel_distance_matches_brute_force(shape, density, r):
    rng = np.random.default_rng(11)
    occ = rng.random(shape) < density
    world = World('v', [0, 0, 0], np.asarray(shape) * r, (VoxelSet(occ, r),))
    extent = np.asarray(shape) * r
    pts = np.vstack([rng.uniform(-6 * r, extent + 6 * r, (150, 3)),
                     rng.integers(0, np.asarray(shape) + 1, (30, 3)) * r])  # grid corners
    expected = [_brute_signed_distance(occ, r, p) for p in pts]
    np.testing.assert_allclose(world.signed_distance(pts), expected, atol=1e-12)


def test_voxel_distance_far_from_a_single_voxel():
    occ = np.zeros((40, 40, 40), bool)
    occ[35, 2, 30] = True
    world = World('v', [0, 0, 0], [20, 20, 20], (VoxelSet(occ, 0.5),))
    # from (1, 19, 1) to the box [17.5, 18] x [1, 1.5] x [15, 15.5]
    assert world.distance([1, 19, 1]) == pytest.approx(math.sqrt(16.5 ** 2 + 17.5 ** 2 + 14 ** 2))
    assert world.distance([-100, 1.25, 15.25]) == pytest.approx(117.5)


def _voxel_world(seed=5, shape=(14, 12, 10), density=0.15, r=0.6):
    occ = np.random.default_rng(seed).random(shape) < density
    return World('v', [0, 0, 0], np.asarray(shape) * r, (VoxelSet(occ, r),)), occ, r


def test_voxel_surface_points_are_exposed_face_centres():
    world, occ, r = _voxel_world()
    pts = world.surface_points(r)
    assert np.max(np.abs(world.signed_distance(pts))) < 1e-9
    padded = np.pad(occ, 1)
    exposed = 0
    for axis, side in itertools.product(range(3), (-1, 1)):
        exposed += np.count_nonzero(occ & ~np.roll(padded, -side, axis)[1:-1, 1:-1, 1:-1])
    assert len(pts) == exposed
    # finer spacing splits every face into n x n points
    assert len(world.surface_points(r / 2)) == 4 * exposed


def test_voxel_points_within_matches_global_samples_and_finds_closest_point():
    world, occ, r = _voxel_world()
    samples = world.surface_points(r)
    rng = np.random.default_rng(2)
    for c in rng.uniform(-3.0, 15.0, (8, 3)):
        radius = 3.0
        got = world.points_within(c, radius, r)
        expected = samples[np.linalg.norm(samples - c, axis=1) <= radius]
        assert np.all(np.linalg.norm(got - c, axis=1) <= radius + 1e-12)
        assert np.max(np.abs(world.signed_distance(got)), initial=0.0) < 1e-9
        if len(expected):
            gaps = np.linalg.norm(expected[:, None] - got[None], axis=2)
            assert np.all(gaps.min(axis=1) == 0)
        d = abs(world.distance(c))
        if d <= radius:
            assert np.min(np.linalg.norm(got - c, axis=1)) == pytest.approx(d, abs=1e-9)


def test_voxel_points_within_reports_a_voxel_just_in_range():
    occ = np.zeros((30, 30, 30), bool)
    occ[20, 10, 10] = True  # box [20, 21] x [10, 11] x [10, 11]
    world = World('v', [0, 0, 0], [30, 30, 30], (VoxelSet(occ, 1.0),))
    c = np.array([10.1, 10.9, 10.9])
    assert world.distance(c) == pytest.approx(9.9)
    radius = 9.9 + 1e-9  # the nearest face's centre (20, 10.5, 10.5) is 9.916 m away
    pts = world.points_within(c, radius, 2.0)
    assert len(pts)
    np.testing.assert_allclose(pts, [[20, 10.9, 10.9]] * len(pts))
    b = math.sqrt(66.0)
    corner_c = np.array([12.0, 10.0 - b, 10.0 - b])  # nearest: the corner (20, 10, 10), 14 m away
    assert world.distance(corner_c) == pytest.approx(14.0)
    pts = world.points_within(corner_c, 14.0 + 1e-9, 2.0)
    assert len(pts)
    np.testing.assert_allclose(pts, [[20, 10, 10]] * len(pts))
    assert world.points_within(corner_c, 13.99, 2.0).shape == (0, 3)
    occ[5, 10, 10] = True  # a nearer voxel must not hide the one at the edge of the range
    world = World('v', [0, 0, 0], [30, 30, 30], (VoxelSet(occ, 1.0),))
    assert world.distance(c) == pytest.approx(4.1)
    pts = world.points_within(c, radius, 2.0)
    assert np.any(np.all(np.isclose(pts, [20, 10.9, 10.9]), axis=1))


def test_simple_benchmark_map(warframe_dir):
    path = warframe_dir / 'Simple.3dmap'
    world = load_world(str(path), resolution=1.0)
    (vox,) = world.obstacles
    assert vox.count == 512 and vox.occupancy.shape == (105, 132, 105)
    np.testing.assert_array_equal(world.bounds_max, [105, 132, 105])
    assert world.is_occupied([50.5, 50.5, 50.5])[0]  # first listed voxel: 50 50 50
    assert world.distance([50.5, 50.5, 45.0]) > 0.0


# ----------------------------------------------------------------------------- format errors

GOOD_BOUNDS = 'bounds: {min: [0, 0, 0], max: [10, 10, 10]}'


@pytest.mark.parametrize('body, where, message', [
    (f'world: {{{GOOD_BOUNDS}, obstacles: [{{type: cone, center: [1, 1, 1]}}]}}',
     'world.obstacles[0]', "unknown obstacle type 'cone'"),
    (f'world: {{{GOOD_BOUNDS}, obstacles: [{{type: box, center: [1, 1, 1], size: [1, 1, 1]}},'
     ' {type: sphere, center: [1, 1, 1]}]}',
     'world.obstacles[1] (sphere)', "missing key 'radius'"),
    (f'world: {{{GOOD_BOUNDS}, obstacles: [{{type: box, center: [1, .nan, 1],'
     ' size: [1, 1, 1]}]}',
     'world.obstacles[0] (box).center', 'finite'),
    (f'world: {{{GOOD_BOUNDS}, obstacles: [{{type: box, center: [1, 1, 1], size: [1, -2, 1]}}]}}',
     'world.obstacles[0] (box)', 'box size must be a positive'),
    (f'world: {{{GOOD_BOUNDS}, obstacles: [{{type: sphere, center: [1, 1, 1], radius: .inf}}]}}',
     'world.obstacles[0] (sphere).radius', 'finite'),
    (f'world: {{{GOOD_BOUNDS}, obstacles: [{{type: sphere, center: [1, 1, 1], radius: "2"}}]}}',
     'world.obstacles[0] (sphere).radius', 'finite number'),
    (f'world: {{{GOOD_BOUNDS}, obstacles: [{{type: sphere, center: [1, 1], radius: 1}}]}}',
     'world.obstacles[0] (sphere).center', 'list of 3'),
    (f'world: {{{GOOD_BOUNDS}, obstacles: [{{type: sphere, center: [1, 1, 1], radius: 1,'
     ' colour: red}]}', 'world.obstacles[0] (sphere)', "unknown key 'colour'"),
    (f'world: {{{GOOD_BOUNDS}, obstacles: [{{type: cylinder, center: [1, 1], radius: 1,'
     ' z_min: 3, z_max: 3}]}', 'world.obstacles[0] (cylinder)', 'must be greater than z_min'),
    ('world: {bounds: {min: [0, 0, 5], max: [10, 10, 5]}}', 'world.bounds', 'must be < max'),
    ('world: {bounds: {min: [0, 0], max: [10, 10, 5]}}', 'world.bounds.min', 'list of 3'),
    ('world: {bounds: {min: [0, 0, 0]}}', 'world.bounds', "missing key 'max'"),
    (f'world: {{{GOOD_BOUNDS}, start: [1, 1, 11]}}', 'world.start', 'outside the bounds'),
    (f'world: {{{GOOD_BOUNDS}, goal: [1, true, 1]}}', 'world.goal', 'finite numbers'),
    (f'world: {{{GOOD_BOUNDS}, obstacles: {{type: box}}}}', 'world.obstacles', 'expected a list'),
    (f'world: {{{GOOD_BOUNDS}, gravity: 9.81}}', 'world', "unknown key 'gravity'"),
    ('obstacles: []', 'top level', "unknown key 'obstacles'"),
    ('- just a list', 'top level', 'expected a mapping'),
    ('world: {bounds: [unclosed', 'YAML', ''),
    (f'world: {{{GOOD_BOUNDS}, random_columns: {{count: 5, seed: 1, radius: [0.5, 0.2],'
     ' height: [1, 2], region: {min: [0, 0], max: [5, 5]}}}',
     'world.random_columns.radius', '0 < min <= max'),
    (f'world: {{{GOOD_BOUNDS}, random_columns: {{count: 10, seed: 1, radius: [0.5, 0.5],'
     ' height: [1, 2], region: {min: [0, 0], max: [5, 5]}, min_gap: 2}}',
     'world.random_columns', 'could only place'),
    (f'world: {{{GOOD_BOUNDS}, random_columns: {{count: 2.5, seed: 1, radius: [0.5, 0.5],'
     ' height: [1, 2], region: {min: [0, 0], max: [5, 5]}}}',
     'world.random_columns.count', 'expected an integer'),
])
def test_yaml_format_errors_name_file_and_entry(tmp_path, body, where, message):
    path = tmp_path / 'broken_world.yaml'
    path.write_text(body + '\n')
    with pytest.raises(WorldFormatError) as info:
        load_world(str(path))
    text = str(info.value)
    assert 'broken_world.yaml' in text and where in text and message in text


@pytest.mark.parametrize('body, message', [
    ('voxels 2 2 2\n0 0 0\n', "expected 'voxel X Y Z'"),
    ('voxel 2 0 2\n', "expected 'voxel X Y Z'"),
    ('voxel 2 2 2\n0 0 0\n1 2 1\n', 'voxel entry 2: [1, 2, 1] is outside the grid'),
    ('voxel 2 2 2\n0 0 0\n1 -1 1\n', 'outside the grid'),
    ('voxel 2 2 2\n0 0 x\n', 'integer cell indices'),
    ('voxel 2 2 2\n0 0 0.5\n', 'integer cell indices'),
    ('voxel 2 2 2\n0 0 0\n1 1\n', 'not a whole number'),
])
def test_3dmap_format_errors(tmp_path, body, message):
    path = tmp_path / 'broken.3dmap'
    path.write_text(body)
    with pytest.raises(WorldFormatError, match='broken.3dmap') as info:
        load_world(str(path))
    assert message in str(info.value)


def test_3dmap_without_voxels_and_bad_resolution(tmp_path):
    path = tmp_path / 'open.3dmap'
    path.write_text('voxel 2 3 4\n\n')
    world = load_world(path, resolution=2.0)
    assert world.obstacles[0].count == 0 and world.distance([1, 1, 1]) == math.inf
    np.testing.assert_array_equal(world.bounds_max, [4, 6, 8])
    with pytest.raises(ValueError, match='resolution'):
        load_world(path, resolution=0.0)


def test_unknown_builtin_and_missing_file():
    with pytest.raises(FileNotFoundError, match='built-ins'):
        load_world('no_such_world')
    with pytest.raises(FileNotFoundError):
        load_world('/nonexistent/world.yaml')


# ----------------------------------------------------------------------------- built-in worlds

def _reachable(world, clearance, z_range, step=0.5):
    """Flood fill on a grid through start (assumed aligned with goal): True if the goal's cell
    is reached through cells whose clearance leaves >= ``clearance`` along every grid step."""
    lo = np.maximum(world.bounds_min, [-np.inf, -np.inf, z_range[0]])
    hi = np.minimum(world.bounds_max, [np.inf, np.inf, z_range[1]])
    k_lo = np.ceil((lo - world.start) / step).astype(int)
    k_hi = np.floor((hi - world.start) / step).astype(int)
    axes = [world.start[a] + step * np.arange(k_lo[a], k_hi[a] + 1) for a in range(3)]
    grid = np.stack(np.meshgrid(*axes, indexing='ij'), axis=-1)
    free = (world.signed_distance(grid.reshape(-1, 3)) >= clearance + step / 2).reshape(
        grid.shape[:3])
    start = tuple(-k_lo)
    goal = tuple(np.round((world.goal - world.start) / step).astype(int) - k_lo)
    assert free[start] and free[goal]
    reached = np.zeros_like(free)
    reached[start] = True
    while not reached[goal]:
        grown = reached.copy()
        for axis in range(3):
            for src, dst in ((slice(None, -1), slice(1, None)), (slice(1, None), slice(None, -1))):
                a, b = [slice(None)] * 3, [slice(None)] * 3
                a[axis], b[axis] = dst, src
                grown[tuple(a)] |= reached[tuple(b)]
        grown &= free
        if np.array_equal(grown, reached):
            return False
        reached = grown
    return True


BUILTINS = ['empty', 'paper_obstacles', 'forest', 'city']


def test_builtin_names():
    assert set(BUILTINS) <= set(builtin_world_names())


@pytest.mark.parametrize('name', BUILTINS)
def test_builtin_world_start_and_goal_are_free(name):
    world = load_world(name)
    assert world.name == name
    for p in (world.start, world.goal):
        assert p is not None
        assert world.in_bounds(p)[0]
        assert world.distance(p) > 1.5


def test_empty_world():
    world = load_world('empty')
    assert world.obstacles == ()
    assert world.points_within(world.start, 10.0, 1.0).shape == (0, 3)


def test_paper_obstacles_block_the_straight_segment_but_leave_a_path():
    world = load_world('paper_obstacles')
    kinds = {type(ob) for ob in world.obstacles}
    assert 4 <= len(world.obstacles) <= 6 and kinds == {Box, Sphere, Cylinder}
    assert 20.0 <= np.linalg.norm(world.goal - world.start) <= 26.0
    assert world.goal[2] > world.start[2]
    t = np.linspace(0.0, 1.0, 5000)[:, None]
    segment = world.start + t * (world.goal - world.start)
    assert world.signed_distance(segment).min() < 1.0
    surfaces = [ob.surface_points(0.1) for ob in world.obstacles]
    for i, j in itertools.combinations(range(len(world.obstacles)), 2):  # gaps >= 3 m
        assert world.obstacles[j].signed_distance(surfaces[i]).min() >= 3.0 - 0.01
    assert _reachable(world, clearance=1.0, z_range=(1.0, 15.0))


def test_forest_columns_are_seeded_sparse_and_passable():
    world = load_world('forest')
    columns = [ob for ob in world.obstacles if isinstance(ob, Cylinder)]
    assert len(columns) >= 40 and len(columns) == len(world.obstacles)
    xy = np.array([c.center for c in columns])
    radii = np.array([c.radius for c in columns])
    assert np.all((radii >= 0.3) & (radii <= 0.8))
    assert all(c.z_min == 0.0 and 4.0 <= c.z_max <= 12.0 for c in columns)
    assert np.all(np.abs(xy) <= 20.0)
    gaps = np.linalg.norm(xy[:, None] - xy[None], axis=2) - radii[:, None] - radii[None]
    assert gaps[~np.eye(len(columns), dtype=bool)].min() >= 2.0
    assert load_world('forest').obstacles == world.obstacles
    assert load_world('forest', seed=7).obstacles == world.obstacles  # the file's own seed
    other = load_world('forest', seed=8)
    assert other.obstacles != world.obstacles and load_world('forest', seed=8).obstacles == \
        other.obstacles
    assert _reachable(world, clearance=1.0, z_range=(1.0, 3.5))  # below every tree top


def test_city_blocks_streets_and_opposite_corners():
    world = load_world('city')
    boxes = world.obstacles
    assert len(boxes) >= 9 and all(isinstance(b, Box) and b.yaw == 0.0 for b in boxes)
    assert len({b.size[2] for b in boxes}) > 3
    assert all(b.center[2] - b.size[2] / 2 == 0.0 for b in boxes)  # on the ground
    for a, b in itertools.combinations(boxes, 2):
        street = max(abs(a.center[k] - b.center[k]) - (a.size[k] + b.size[k]) / 2 for k in (0, 1))
        assert street >= 4.0
    lo = np.min([np.subtract(b.center, np.divide(b.size, 2))[:2] for b in boxes], axis=0)
    hi = np.max([np.add(b.center, np.divide(b.size, 2))[:2] for b in boxes], axis=0)
    assert np.all(world.start[:2] < lo) and np.all(world.goal[:2] > hi)
    lowest = min(b.size[2] for b in boxes)
    assert _reachable(world, clearance=1.0, z_range=(1.0, lowest - 1.5))  # through the streets


@pytest.mark.parametrize('solid', [
    Box((1.0, -2.0, 3.0), (2.0, 0.5, 1.5), yaw=0.9),
    Box((0.0, 0.0, 1.0), (1.0, 3.0, 2.0)),
    Sphere((2.0, 1.0, -1.0), 0.7),
    Cylinder((-1.0, 4.0), 0.4, 0.5, 6.0),
])
def test_aabb_is_the_tight_bounding_box(solid):
    """Every surface point lies in the box, and the surface reaches each of its six faces."""
    lo, hi = solid.aabb()
    pts = solid.surface_points(0.02)
    assert np.all(pts >= lo - 1e-9) and np.all(pts <= hi + 1e-9)
    assert np.allclose(pts.min(axis=0), lo, atol=0.02)
    assert np.allclose(pts.max(axis=0), hi, atol=0.02)


def test_voxel_set_aabb_bounds_the_occupied_voxels():
    occ = np.zeros((6, 5, 4), dtype=bool)
    occ[1, 2, 3] = occ[4, 0, 1] = True
    lo, hi = VoxelSet(occ, 0.5).aabb()
    assert np.allclose(lo, [0.5, 0.0, 0.5]) and np.allclose(hi, [2.5, 1.5, 2.0])
