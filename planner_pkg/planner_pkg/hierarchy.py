"""Multi-level abstraction of a voxel grid for HLT* (hierarchical Lazy Theta*).

What each level holds
---------------------
Level 0 is the (inflated) fine grid itself.  Level l >= 1 has spacing K = cluster_size**l:
its cells are the blocks of K x K x K fine cells, and each block is represented by one
fine cell, its minimum corner ``K * c`` (the representatives of level l are a subset of
those of level l - 1, so levels nest).  A level-l cell is *free* iff its representative
fine cell is free, and a 26-neighbour move between two level-l cells is *allowed* iff
the fine segment between their representatives passes the exact line-of-sight test of
``line_of_sight`` (supercover, no corner cutting).

Why this abstraction: every edge of every level is a collision-free fine segment, so any
path found at any level is already a valid fine path -- refinement can only shorten it,
never has to repair it (sound by construction).  Unlike "a block is free iff all its fine
cells are free" it does not close passages narrower than a block (a segment between
representatives may thread a gap), and unlike "free iff any fine cell is free" it never
walks through thin walls.  It is incomplete (a passage can miss every lattice segment):
HLT* therefore falls back to finer levels and finally to flat Lazy Theta*.

The allowed moves of all nodes are precomputed with numpy (for every direction d, the
AND over the fine offsets of the supercover of the segment 0 -> K d of strided views of
the fine blocked mask) and stored as a 26-bit mask per node in an ``array('I')`` (4 bytes
per node; fast scalar reads from Python).  Cost ~ 50 N / K**2 element operations and
N / K**3 * 4 bytes for N fine cells; built once per (grid, cluster_size, level), on first
use, and cached on the grid.
"""
from __future__ import annotations

import time
from array import array

import numpy as np

from core_pkg.geometry.grid import OccupancyGrid
from planner_pkg.line_of_sight import supercover
from planner_pkg.search_grid import MOVES


class LatticeLevel:
    """One abstraction level: lattice spacing ``K`` (fine cells), free flags and move masks.

    Node ids are flat indices into the lattice padded by one node on every side (padding
    nodes have mask 0, so no bounds checks are needed).  Attributes: ``K``, ``shape``
    (lattice cells per axis), ``sx``/``sy`` flat strides, ``mask`` (array('I'): bit i set
    iff MOVES[i] is allowed), ``free`` (bool array of ``shape``), ``offsets`` (flat offset
    per move), ``moves`` (per move: flat offset, length in fine cells, fine dx, dy, dz),
    ``connectivity`` (mean fraction of allowed moves of free nodes).
    """

    def __init__(self, blocked, K):
        t0 = time.perf_counter()
        self.K = K = int(K)
        n = np.array(blocked.shape)
        m = -(-n // K)  # lattice points K*c with c < m are inside the grid
        self.shape = tuple(int(v) for v in m)
        pad = K + 1
        bpad = np.ones(tuple(n + 2 * pad), dtype=bool)
        bpad[pad:pad + n[0], pad:pad + n[1], pad:pad + n[2]] = blocked

        # contiguous copies of the K**3 sub-lattices ("phases") of the padded mask, so that the
        # fine cells K*c + o for all c are a contiguous slice of one phase
        phases = {}

        def strided(o):  # fine cells K*c + o for all lattice c (outside the grid = blocked)
            q = [pad + v for v in o]
            key = tuple(v % K for v in q)
            ph = phases.get(key)
            if ph is None:
                ph = np.ascontiguousarray(bpad[key[0]::K, key[1]::K, key[2]::K])
                phases[key] = ph
            b = [v // K for v in q]
            return ph[b[0]:b[0] + m[0], b[1]:b[1] + m[1], b[2]:b[2] + m[2]]

        self.free = ~strided((0, 0, 0))
        packed = np.zeros(tuple(m + 2), dtype=np.uint32)
        inner = packed[1:-1, 1:-1, 1:-1]
        index = {d: i for i, d in enumerate(MOVES)}
        hit = np.empty(self.shape, dtype=bool)
        for i, d in enumerate(MOVES):
            if d < (0, 0, 0):
                continue  # handled together with -d below
            np.copyto(hit, ~self.free)
            for o in supercover((0, 0, 0), np.array(d) * K):  # includes the target point
                np.logical_or(hit, strided(tuple(int(v) for v in o)), out=hit)
            ok = ~hit
            inner |= ok.astype(np.uint32) << np.uint32(i)
            # the move -d from c is the move d from c - d, read back shifted by d
            j = index[tuple(-v for v in d)]
            dst = tuple(slice(1 + max(0, v), 1 + mi + min(0, v)) for v, mi in zip(d, self.shape))
            src = tuple(slice(max(0, -v), mi - max(0, v)) for v, mi in zip(d, self.shape))
            packed[dst] |= ok[src].astype(np.uint32) << np.uint32(j)
        phases.clear()          # free the padded copies before packing the masks
        self.mask = array('I', packed.ravel().tobytes())
        # connectivity: mean fraction of the 26 moves allowed from a free node (1 in open
        # space, low where obstacles are dense relative to K: the abstraction is then lossy)
        n_free = int(self.free.sum())
        bits = int(np.unpackbits(inner.view(np.uint8)).sum()) if n_free else 0
        self.connectivity = bits / (26.0 * n_free) if n_free else 0.0
        self.sy = int(m[2] + 2)
        self.sx = int((m[1] + 2) * (m[2] + 2))
        self.offsets = [dx * self.sx + dy * self.sy + dz for dx, dy, dz in MOVES]
        self.moves = [(o, K * (dx * dx + dy * dy + dz * dz) ** 0.5, K * dx, K * dy, K * dz)
                      for o, (dx, dy, dz) in zip(self.offsets, MOVES)]
        self.build_time = time.perf_counter() - t0

    def node(self, c: tuple) -> int:
        """Node id of lattice cell c (level coordinates)."""
        return (int(c[0]) + 1) * self.sx + (int(c[1]) + 1) * self.sy + int(c[2]) + 1

    def fine_of(self, n: int) -> tuple:
        """Representative fine cell (tuple) of node n."""
        x, r = divmod(n, self.sx)
        y, z = divmod(r, self.sy)
        K = self.K
        return ((x - 1) * K, (y - 1) * K, (z - 1) * K)

    def is_free(self, c: tuple) -> bool:
        return all(0 <= c[i] < self.shape[i] for i in range(3)) and bool(self.free[tuple(c)])


class Hierarchy:
    """Levels 1..levels of spacing cluster_size**l over a blocked mask (level 0 is the fine grid).

    Levels are built on first use (``level(l)``) -- a query on a fresh map pays only for
    the levels it searches; ``build_all()`` builds them up front (benchmarks, or a node that
    prefers to pay at map-update time).
    """

    def __init__(self, blocked, cluster_size=2, levels=3):
        if int(cluster_size) < 2 or int(levels) < 1:
            raise ValueError('cluster_size must be >= 2 and levels >= 1')
        self.cluster_size = int(cluster_size)
        self.levels = int(levels)
        self._blocked = blocked
        self.lattice = {}  # level -> LatticeLevel, filled on demand

    def level(self, lvl: int) -> LatticeLevel:
        lv = self.lattice.get(lvl)
        if lv is None:
            if not 1 <= lvl <= self.levels:
                raise ValueError(f'no level {lvl} (levels 1..{self.levels})')
            lv = self.lattice[lvl] = LatticeLevel(self._blocked, self.cluster_size ** lvl)
        return lv

    def build_all(self) -> None:
        for lvl in range(1, self.levels + 1):
            self.level(lvl)
        return self

    @property
    def build_time(self) -> float:
        """Seconds spent building the levels built so far."""
        return sum(lv.build_time for lv in self.lattice.values())

    def spacing(self, lvl: int) -> int:
        return self.cluster_size ** lvl


def get_hierarchy(grid: OccupancyGrid, cluster_size: int = 2, levels: int = 3) -> Hierarchy:
    """The Hierarchy of ``grid.blocked`` for these parameters, created once and cached on the
    grid."""
    key = ('hierarchy', int(cluster_size), int(levels))
    h = grid.cache.get(key)
    if h is None:
        h = Hierarchy(grid.blocked, cluster_size, levels)
        grid.cache[key] = h
    return h
