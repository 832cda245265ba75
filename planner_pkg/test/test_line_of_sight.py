"""Fast exact line of sight vs the independent Fraction-based reference (conftest)."""
import itertools

import numpy as np
import pytest
from los_reference import random_grid, ref_touched_centres, ref_visible_cells, touched_voxels

from planner_pkg import line_of_sight as los
from planner_pkg.search_grid import MOVES, SearchGrid


def _special_targets(rng, a, shape):
    """Axis-aligned, exact diagonals (through voxel corners/edges) and near-diagonal grazers."""
    out = []
    k = int(rng.integers(1, max(shape)))
    for d in MOVES:  # exact 2D/3D diagonals pass through voxel edges/corners at every step
        out.append(tuple(int(a[i] + d[i] * k) for i in range(3)))
    for _ in range(4):  # grazing: slopes 1:2, 2:3, n:n+1 pass through many edges
        m = int(rng.integers(1, 5))
        sgn = rng.choice([-1, 1], 3)
        d = rng.permutation([m, m + 1, rng.choice([0, m, 2 * m])])
        out.append(tuple(int(a[i] + sgn[i] * d[i]) for i in range(3)))
    return [t for t in out if all(0 <= t[i] < shape[i] for i in range(3))]


def test_supercover_matches_reference(rng):
    for _ in range(2000):
        a = rng.integers(-3, 4, 3)
        b = a + rng.integers(-6, 7, 3) * (rng.random(3) < 0.8)
        if rng.random() < 0.3:
            k = int(rng.integers(-5, 6))
            b = a + np.array([k, k * rng.choice([-1, 1]), k * rng.choice([-1, 0, 1])])
        got = set(map(tuple, los.supercover(a, b).tolist()))
        assert got == ref_touched_centres(a, b), (a, b)


def test_visible_matches_reference_on_random_grids(rng):
    n_checked = 0
    n_blocked = 0
    for _ in range(80):
        occ = random_grid(rng)
        sg = SearchGrid(occ)
        shape = occ.shape
        free = np.argwhere(~occ)
        if len(free) < 2:
            continue
        for _ in range(12):
            a = free[rng.integers(len(free))]
            targets = [tuple(free[rng.integers(len(free))])] + _special_targets(rng, a, shape)
            for b in targets:
                ref = ref_visible_cells(occ, a, b)
                pa, pb = [int(v) + 1 for v in a], [int(v) + 1 for v in b]
                fast_scalar = los._visible_scalar(sg.blk, sg.sx, sg.sy, *pa, *pb)
                fast_numpy = los._visible_numpy(sg.arr, sg.sx, sg.sy, *pa, *pb)
                dispatch = los.visible(sg, sg.node(a), sg.node(b))
                assert fast_scalar == ref == fast_numpy == dispatch, (shape, a, b, ref)
                n_checked += 1
                n_blocked += not ref
    assert n_checked > 5000 and 0.1 < n_blocked / n_checked < 0.9


def test_long_segments_numpy_path(rng):
    """Segments longer than the scalar/numpy threshold, on a sparse larger grid."""
    occ = np.zeros((70, 60, 50), dtype=bool)
    idx = rng.integers(0, [70, 60, 50], size=(300, 3))
    occ[tuple(idx.T)] = True
    sg = SearchGrid(occ)
    free = np.argwhere(~occ)
    for _ in range(25):
        a = free[rng.integers(len(free))]
        b = free[rng.integers(len(free))]
        if np.abs(a - b).sum() <= los.NUMPY_MIN_CROSSINGS // 2:
            continue
        assert los.visible(sg, sg.node(a), sg.node(b)) == ref_visible_cells(occ, a, b)


def test_neighbour_moves_equal_no_corner_cutting_rule(rng):
    """A 26-neighbour segment is visible iff every cell of its 2x2(x2) sweep block is free."""
    for _ in range(30):
        occ = random_grid(rng, (5, 5, 5), 0.35)
        sg = SearchGrid(occ)
        for c in itertools.product(range(1, 4), repeat=3):
            if occ[c]:
                continue
            allowed = sg.allowed_moves(sg.node(c))
            for i, d in enumerate(MOVES):
                block = itertools.product(*[(0, v) if v else (0,) for v in d])
                rule = all(not occ[tuple(np.add(c, e))] for e in block)
                t = tuple(np.add(c, d))
                assert allowed[i] == rule == los.visible(sg, sg.node(c), sg.node(t))


@pytest.mark.parametrize('axis', range(3))
def test_axis_aligned_wall(axis):
    occ = np.zeros((9, 9, 9), dtype=bool)
    sl = [slice(None)] * 3
    sl[axis] = 4
    occ[tuple(sl)] = True
    sg = SearchGrid(occ)
    a = [4, 4, 4]
    b = [4, 4, 4]
    a[axis], b[axis] = 0, 8
    assert not los.visible(sg, sg.node(a), sg.node(b))
    occ[tuple(np.array(a) + (np.array(b) - np.array(a)) // 2)] = False  # a one-cell hole
    sg = SearchGrid(occ)
    assert los.visible(sg, sg.node(a), sg.node(b))


def test_diagonal_through_corner_is_blocked_by_either_side():
    """The segment (0,0,0)->(2,2,2) passes the corner shared by 8 voxels: any of them blocks it."""
    for blocked in itertools.product((0, 1), repeat=3):
        if blocked in ((0, 0, 0), (1, 1, 1)):
            continue
        occ = np.zeros((3, 3, 3), dtype=bool)
        occ[blocked] = True
        sg = SearchGrid(occ)
        assert not los.visible(sg, sg.node((0, 0, 0)), sg.node((1, 1, 1)))
        assert ref_visible_cells(occ, (0, 0, 0), (1, 1, 1)) is False


def test_reference_integer_and_fraction_versions_agree(rng):
    """Self-check of the two reference formulations in conftest."""
    from los_reference import _touches_centres
    for _ in range(300):
        a = rng.integers(0, 6, 3)
        b = rng.integers(0, 6, 3)
        exact = touched_voxels(a + 0.5, b + 0.5)
        p0 = [2 * int(c) + 1 for c in a]
        d = [2 * int(cb - ca) for ca, cb in zip(a, b)]
        for v in itertools.product(range(-1, 7), repeat=3):
            assert _touches_centres(p0, d, v) == (v in exact)


def test_compiled_kernel_matches_python_reference(rng):
    """The optional C kernel (planner_pkg._los) equals the pure-Python walk and the reference."""
    try:
        from planner_pkg import _los
    except ImportError:
        pytest.skip('compiled kernel planner_pkg._los not built (pure-Python line of sight in use)')
    n = 0
    for _ in range(60):
        occ = random_grid(rng)
        sg = SearchGrid(occ)
        free = np.argwhere(~occ)
        if len(free) < 2:
            continue
        for _ in range(10):
            a = free[rng.integers(len(free))]
            for b in [tuple(free[rng.integers(len(free))])] + _special_targets(rng, a, occ.shape):
                pa, pb = [int(v) + 1 for v in a], [int(v) + 1 for v in b]
                c = _los.visible(sg.blk, sg.sx, sg.sy, *pa, *pb)
                assert c == los._visible_scalar(sg.blk, sg.sx, sg.sy, *pa, *pb) == \
                    ref_visible_cells(occ, a, b), (occ.shape, a, b)
                n += 1
    assert n > 2000
    # memory safety: any cell of the segment's box outside the buffer is refused
    for bad in [(0, 0, 0, 10 ** 6, 0, 0), (-1, 1, 1, 1, 1, 1), (1, 1, 1, 1, 1, -1),
                (1, 1, 1, sg.pshape[0] - 1, sg.pshape[1] - 1, sg.pshape[2])]:
        with pytest.raises(IndexError):
            _los.visible(sg.blk, sg.sx, sg.sy, *bad)
    with pytest.raises(TypeError):
        _los.visible(bytearray(sg.blk), sg.sx, sg.sy, 1, 1, 1, 1, 1, 1)


def test_compiled_kernel_matches_numpy_walk_on_a_warframe_map(load_map, rng):
    """Long segments on a real map (large integer keys, many edge/corner crossings)."""
    try:
        from planner_pkg import _los
    except ImportError:
        pytest.skip('compiled kernel planner_pkg._los not built (pure-Python line of sight in use)')
    grid = load_map('Complex')
    sg = SearchGrid(grid.blocked)
    free = np.argwhere(~grid.blocked)
    seen = set()
    for _ in range(600):
        a, b = (free[i] + 1 for i in rng.integers(len(free), size=2))
        if rng.random() < 0.3:  # an exact diagonal from a: edge/corner crossings all the way
            d = np.array(MOVES[int(rng.integers(len(MOVES)))])
            b = np.clip(a + d * int(rng.integers(5, 150)), 1, np.array(sg.shape))
        pa, pb = [int(v) for v in a], [int(v) for v in b]
        c = _los.visible(sg.blk, sg.sx, sg.sy, *pa, *pb)
        assert c == los._visible_numpy(sg.arr, sg.sx, sg.sy, *pa, *pb), (pa, pb)
        seen.add(c)
    assert seen == {True, False}


def test_make_visible_fn_padded_and_unpadded(rng):
    occ = random_grid(rng, (9, 8, 7), 0.2)
    sg = SearchGrid(occ)
    vp = los.make_visible_fn(sg, padded=True)
    vu = los.make_visible_fn(sg, padded=False)
    free = np.argwhere(~occ)
    for _ in range(300):
        a = free[rng.integers(len(free))]
        b = free[rng.integers(len(free))]
        ref = ref_visible_cells(occ, a, b)
        assert vu(*[int(v) for v in a], *[int(v) for v in b]) == ref
        assert vp(*[int(v) + 1 for v in a], *[int(v) + 1 for v in b]) == ref
