"""OccupancyGrid construction, conversions, EDT and inflation."""
import itertools

import numpy as np
import pytest

from core_pkg.geometry.edt import squared_edt
from core_pkg.geometry.errors import EmptyMapError, InvalidInputError
from core_pkg.geometry.grid import OccupancyGrid


def test_world_cell_roundtrip():
    g = OccupancyGrid(np.zeros((10, 20, 5), bool), origin=(-1.0, 2.0, 0.5), resolution=0.25)
    cells = np.array([[0, 0, 0], [9, 19, 4], [3, 7, 2]])
    centres = g.cell_to_world(cells)
    assert np.allclose(centres[0], [-0.875, 2.125, 0.625])
    assert np.array_equal(g.world_to_cell(centres), cells)
    # the max face belongs to the last cell, the min corner to cell 0
    assert np.array_equal(g.world_to_cell(g.bounds_max[None])[0], [9, 19, 4])
    assert np.array_equal(g.world_to_cell(g.origin[None])[0], [0, 0, 0])
    assert g.contains_points(g.bounds_max) and not g.contains_points(g.bounds_max + 1e-6)


def test_from_points_marks_cells_and_ignores_outside():
    pts = np.array([[0.05, 0.05, 0.05], [0.95, 0.51, 0.2], [5.0, 0, 0], [np.nan, 0, 0]])
    g = OccupancyGrid.from_points(pts, (0, 0, 0), (1, 1, 1), 0.1)
    assert g.shape == (10, 10, 10)
    assert set(map(tuple, np.argwhere(g.blocked).tolist())) == {(0, 0, 0), (9, 5, 2)}
    assert g.known is None  # complete cloud: everything known


def test_from_points_unknown_space():
    """With a sensor origin, only cells seen through (and hits) are known."""
    pts = np.array([[0.95, 0.05, 0.05]])
    g = OccupancyGrid.from_points(pts, (0, 0, 0), (1, 1, 1), 0.1, sensor_origin=(0.05, 0.05, 0.05),
                                  unknown_is_occupied=True)
    assert g.known[:, 0, 0].all() and g.known.sum() == 10
    assert g.occupied.sum() == 1
    assert g.blocked.sum() == 1000 - 9  # unknown counts as blocked, the seen ray is free
    g2 = OccupancyGrid(g.occupied, g.origin, g.resolution, known=g.known, unknown_is_occupied=False)
    assert g2.blocked.sum() == 1


def test_from_occupancy_fn_and_thin_obstacles():
    def thin_wall(p):  # a 1 cm wall at x = 0.52 m: between the centres of 10 cm cells
        return np.abs(p[:, 0] - 0.52) < 0.005

    coarse = OccupancyGrid.from_occupancy_fn(thin_wall, (0, 0, 0), (1, 1, 1), 0.1)
    assert coarse.blocked.sum() == 0  # sampled at cell centres: missed (documented)
    fine = OccupancyGrid.from_occupancy_fn(thin_wall, (0, 0, 0), (1, 1, 1), 0.1, subsamples=8)
    assert fine.blocked[5].all() and fine.blocked.sum() == 100

    def ball(p):
        return np.linalg.norm(p - 0.5, axis=1) < 0.3

    g = OccupancyGrid.from_occupancy_fn(ball, (0, 0, 0), (1, 1, 1), 0.1)
    centres = g.cell_to_world(np.argwhere(np.ones(g.shape, bool)))
    assert np.array_equal(g.blocked.ravel(), ball(centres))



@pytest.mark.parametrize('world_name, resolution', [('paper_obstacles', 0.5), ('forest', 1.0)])
def test_from_solids_equals_sampling_everywhere(world_name, resolution):
    """Bounding-box culling changes the cost, not the grid: same cells as sampling every cell."""
    from sim_pkg.sim.worlds import load_world
    world = load_world(world_name)
    args = (world.bounds_min, world.bounds_max, resolution)
    culled = OccupancyGrid.from_solids(world.obstacles, *args, subsamples=2)
    full = OccupancyGrid.from_occupancy_fn(world.is_occupied, *args, subsamples=2)
    assert full.blocked.any() and np.array_equal(culled.blocked, full.blocked)


def test_from_solids_rotated_and_clipped_solids():
    from sim_pkg.sim.worlds import Box, Cylinder, Sphere, World
    solids = (Box((1.0, 1.0, 1.0), (3.0, 0.4, 1.0), yaw=0.7),      # rotated, sticks out of the box
              Sphere((4.3, 4.1, 0.2), 0.6),                        # cut by the floor and a corner
              Cylinder((2.5, 3.6, ), 0.3, 0.5, 9.0),               # taller than the grid
              Box((-5.0, 2.0, 1.0), (1.0, 1.0, 1.0)))              # entirely outside
    world = World('solids', (0, 0, 0), (5, 5, 3), solids)
    for res, sub in ((0.1, 1), (0.25, 3)):
        culled = OccupancyGrid.from_solids(solids, (0, 0, 0), (5, 5, 3), res, subsamples=sub)
        full = OccupancyGrid.from_occupancy_fn(world.is_occupied, (0, 0, 0), (5, 5, 3), res,
                                               subsamples=sub, chunk_points=50_000)
        assert np.array_equal(culled.blocked, full.blocked)
        assert culled.blocked[:, :, -1].any() and culled.blocked.sum() > 100

def test_bad_construction():
    with pytest.raises(EmptyMapError):
        OccupancyGrid(np.zeros((0, 3, 3), bool))
    with pytest.raises(EmptyMapError):
        OccupancyGrid.from_points(np.zeros((0, 3)), (0, 0, 0), (0, 1, 1), 0.1)
    with pytest.raises(InvalidInputError):
        OccupancyGrid(np.zeros((3, 3, 3), bool), resolution=0.0)
    with pytest.raises(InvalidInputError):
        OccupancyGrid(np.zeros((3, 3), bool))


def test_squared_edt_matches_brute_force(rng):
    for _ in range(40):
        shape = tuple(int(v) for v in rng.integers(1, 10, 3))
        m = rng.random(shape) < rng.random() * 0.2
        d = squared_edt(m)
        if not m.any():
            assert (d > 1e19).all()
            continue
        cells = np.indices(shape).reshape(3, -1).T
        obst = np.argwhere(m)
        ref = ((cells[:, None, :] - obst[None]) ** 2).sum(-1).min(1).reshape(shape)
        assert np.array_equal(d, ref)


@pytest.mark.parametrize('r_cells', [0.5, 1.0, 1.5, 2.0, 2.9, 3.0, 4.3])
def test_inflation_is_a_euclidean_ball(r_cells):
    """A single blocked cell inflated by r marks exactly the cells whose centre is within r."""
    res = 0.2
    n = 13
    occ = np.zeros((n, n, n), bool)
    occ[6, 6, 6] = True
    g = OccupancyGrid(occ, resolution=res).inflate(r_cells * res)
    expect = np.zeros_like(occ)
    for c in itertools.product(range(n), repeat=3):
        expect[c] = (np.linalg.norm(np.subtract(c, 6)) * res) <= r_cells * res + 1e-12
    assert np.array_equal(g.blocked, expect)
    k = int(r_cells)
    if k >= 1:  # a ball, not a cube: the corner (k, k, k) of the enclosing cube is outside
        assert g.blocked[6 + k, 6, 6] and not g.blocked[6 + k, 6 + k, 6 + k]


def test_inflation_of_two_obstacles_and_identity():
    occ = np.zeros((20, 10, 10), bool)
    occ[2, 5, 5] = occ[17, 5, 5] = True
    g = OccupancyGrid(occ, resolution=1.0)
    assert g.inflate(0.0) is g
    inf = g.inflate(3.0)
    c = np.indices(occ.shape).reshape(3, -1).T
    d = np.minimum(np.linalg.norm(c - [2, 5, 5], axis=1), np.linalg.norm(c - [17, 5, 5], axis=1))
    assert np.array_equal(inf.blocked.ravel(), d <= 3.0)
    with pytest.raises(InvalidInputError):
        g.inflate(float('nan'))


def test_distance_to_obstacle():
    occ = np.zeros((5, 5, 5), bool)
    occ[0, 0, 0] = True
    d = OccupancyGrid(occ, resolution=0.5).distance_to_obstacle()
    assert d[0, 0, 0] == 0 and np.isclose(d[4, 4, 4], 0.5 * np.sqrt(48))
    assert np.isinf(OccupancyGrid(np.zeros((2, 2, 2), bool)).distance_to_obstacle()).all()


@pytest.mark.parametrize('shape, density, radius', [
    ((20, 17, 70), 0.01, 2.5), ((9, 9, 5), 0.05, 1.0), ((12, 11, 64), 0.01, 3.0),
    ((6, 5, 130), 0.003, 4.0), ((5, 5, 3), 0.2, 0.0), ((7, 8, 9), 0.02, 2.0)])
def test_ball_dilation_equals_the_thresholded_distance_transform(shape, density, radius):
    """The bit-packed z-column dilation that inflates grids against the exact distance transform
    (and, where small, plain loops): z lengths across 64-bit words, radii exactly on cells."""
    from core_pkg.geometry.grid import dilate_ball
    m = np.random.default_rng(int(radius * 10) + shape[2]).random(shape) < density
    got = dilate_ball(m, radius)
    assert np.array_equal(got, squared_edt(m) <= radius * radius + 1e-9)
    if m.size <= 600:
        idx = np.indices(shape).reshape(3, -1).T
        occ = np.argwhere(m)
        want = [bool(len(occ)) and bool((((occ - c) ** 2).sum(axis=1) <= radius ** 2 + 1e-9).any())
                for c in idx]
        assert got.reshape(-1).tolist() == want
