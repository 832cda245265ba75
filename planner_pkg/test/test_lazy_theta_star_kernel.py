"""The compiled Lazy Theta* kernels (planner_pkg._lts) against the pure-Python reference.

Both implement one algorithm step for step (heap order, moves, lazy parent checks, caps),
so on every query they must return the same path, cost (to the bit), status and counts;
the reference is the Python code the planners ran before the kernel existed.
"""
import numpy as np
import pytest

from planner_pkg import lattice_search, lazy_theta_star as lts
from planner_pkg.hierarchy import Hierarchy
from planner_pkg.search_grid import SearchGrid

kernel = pytest.importorskip('planner_pkg._lts', reason='compiled kernel not built')
if lts._search_c is None:
    pytest.skip('compiled kernels disabled (PLANNER_PKG_PURE_PYTHON)', allow_module_level=True)


def _clutter(rng, shape, density):
    """Random blocked voxels plus a few walls with one-voxel holes (the Complex pattern)."""
    occ = rng.random(shape) < density
    for _ in range(3):
        ax = int(rng.integers(3))
        idx = [slice(None)] * 3
        idx[ax] = int(rng.integers(2, shape[ax] - 2))
        occ[tuple(idx)] = True
        hole = [int(rng.integers(s)) for s in shape]
        hole[ax] = idx[ax]
        occ[tuple(hole)] = False
    return occ


def _same(a, b):
    assert (a.status, a.path, a.expansions, a.los_checks) == \
        (b.status, b.path, b.expansions, b.los_checks)
    assert a.cost == b.cost or (np.isinf(a.cost) and np.isinf(b.cost))


def test_flat_search_equals_python_reference(rng):
    n_found = n_capped = 0
    for trial in range(40):
        occ = _clutter(rng, (14, 12, 10), 0.1 + 0.25 * rng.random())
        sg = SearchGrid(occ)
        free = np.argwhere(~occ)
        for _ in range(5):
            s, g = (sg.node(free[rng.integers(len(free))]) for _ in range(2))
            w = (1.0, 1.3, 2.0)[trial % 3]
            cap = None if trial % 4 else int(rng.integers(5, 60))
            got = lts.lazy_theta_star(sg, s, g, heuristic_weight=w, max_expansions=cap)
            ref = lts._lazy_theta_star_python(sg, s, g, heuristic_weight=w, max_expansions=cap)
            _same(got, ref)
            n_found += got.status == 'found'
            n_capped += got.status == 'capped'
    assert n_found > 50 and n_capped > 5


def test_lattice_search_equals_python_reference(rng, monkeypatch):
    n_found = 0
    for trial in range(25):
        occ = _clutter(rng, (24, 20, 18), 0.03 + 0.1 * rng.random())
        fine = SearchGrid(occ)
        h = Hierarchy(occ, 2, 2)
        free = [tuple(int(v) for v in c) for c in np.argwhere(~occ)]
        for _ in range(6):
            s, g = (free[rng.integers(len(free))] for _ in range(2))
            lvl = h.level(1 + trial % 2)
            kw = dict(weight=(1.0, 1.15)[trial % 2],
                      max_expansions=None if trial % 3 else int(rng.integers(5, 40)))
            got = lattice_search.lattice_lazy_theta_star(lvl, fine, s, g, **kw)
            with monkeypatch.context() as m:
                m.setattr(lattice_search, '_lattice_search_c', None)
                ref = lattice_search.lattice_lazy_theta_star(lvl, fine, s, g, **kw)
            _same(got, ref)
            assert got.extra == ref.extra
            n_found += got.status == 'found'
    assert n_found > 40


def test_kernel_refuses_bad_input():
    sg = SearchGrid(np.zeros((4, 4, 4), dtype=bool))
    n = sg.node((1, 1, 1))
    with pytest.raises(IndexError):
        kernel.search(sg.blk, sg.sx, sg.sy, sg.moves, n, len(sg.blk), 1.0, -1, -1.0)
    with pytest.raises(ValueError):
        kernel.search(sg.blk, sg.sx, sg.sy, sg.moves[:25], n, n, 1.0, -1, -1.0)
    with pytest.raises(TypeError):
        kernel.search(bytearray(sg.blk), sg.sx, sg.sy, sg.moves, n, n, 1.0, -1, -1.0)
    lvl = Hierarchy(np.zeros((4, 4, 4), dtype=bool), 2, 1).level(1)
    with pytest.raises(IndexError):
        kernel.lattice_search(sg.blk, sg.sx, sg.sy, lvl.mask, lvl.sx, lvl.sy, lvl.K, lvl.moves,
                              (0, 0, 0), (3, 3, 3), [(10 ** 6, 1.0)], [], 1.0, -1, -1.0)
