"""Padded, flattened view of a blocked-voxel mask: the data structure every search runs on.

Why: in pure Python the cost of a search is the per-node work, so nodes are plain ints
(flat indices into a C-ordered array padded with one blocked cell on every side, which
removes all bounds checks) and the blocked test is ``blk[n]`` on a ``bytes`` object (the
fastest scalar lookup Python offers).  Coordinates used here are *padded local cell
coordinates* ``(x, y, z) = cell - offset + 1``; ``offset`` is the global cell index (at
the grid's own level) of local cell (0, 0, 0), so sub-grids (corridors) and full grids
share one code path.
"""
from __future__ import annotations

import numpy as np

# 26-neighbourhood in a fixed order: 6 faces, 12 edges (2D diagonals), 8 corners (3D).
FACES = [(1, 0, 0), (-1, 0, 0), (0, 1, 0), (0, -1, 0), (0, 0, 1), (0, 0, -1)]
EDGES = [(a, b, 0) for a in (1, -1) for b in (1, -1)] + \
        [(a, 0, c) for a in (1, -1) for c in (1, -1)] + \
        [(0, b, c) for b in (1, -1) for c in (1, -1)]
CORNERS = [(a, b, c) for a in (1, -1) for b in (1, -1) for c in (1, -1)]
MOVES = FACES + EDGES + CORNERS


def _component_faces(d):
    return [FACES.index(tuple(v if i == j else 0 for j, v in enumerate(d)))
            for i in range(3) if d[i] != 0]


def _component_edges(d):
    out = []
    for drop in range(3):
        e = tuple(0 if i == drop else v for i, v in enumerate(d))
        out.append(6 + EDGES.index(e))
    return out


#: for each edge move (index 6..17): the two face moves it sweeps past
EDGE_FACES = [tuple(_component_faces(e)) for e in EDGES]
#: for each corner move (index 18..25): the three edge moves it sweeps past.  A corner
#: move is allowed iff its cell is free and those three edge moves are allowed -- which
#: together cover all 7 other cells of the 2x2x2 block (no corner cutting).
CORNER_EDGES = [tuple(_component_edges(c)) for c in CORNERS]

SQRT2 = 2.0 ** 0.5
SQRT3 = 3.0 ** 0.5
MOVE_COST = [1.0] * 6 + [SQRT2] * 12 + [SQRT3] * 8


def _make_allowed_fn():
    """Build ``allowed(blk, n, o) -> tuple of 26 bools`` as straight-line code.

    Generated once at import from EDGE_FACES / CORNER_EDGES (so it cannot disagree with
    them); unrolled because this runs once per expanded node and a Python loop over the
    26 moves costs several times more.  ``and`` short-circuits, so near obstacles most
    edge/corner cells are never looked up.
    """
    lines = ['def allowed(blk, n, o):']
    for i in range(6):
        lines.append(f'    m{i} = not blk[n + o[{i}]]')
    for i, (a, b) in enumerate(EDGE_FACES, 6):
        lines.append(f'    m{i} = m{a} and m{b} and not blk[n + o[{i}]]')
    for i, (a, b, c) in enumerate(CORNER_EDGES, 18):
        lines.append(f'    m{i} = m{a} and m{b} and m{c} and not blk[n + o[{i}]]')
    lines.append('    return (' + ', '.join(f'm{i}' for i in range(26)) + ')')
    env = {}
    exec('\n'.join(lines), env)  # noqa: S102 - source is generated above, not user input
    return env['allowed']


#: allowed(blk, n, offsets) -> 26 bools: move i from flat node n is allowed (no corner cutting)
allowed = _make_allowed_fn()


class SearchGrid:
    """Blocked mask padded by one blocked cell, flattened, plus index arithmetic.

    Attributes: ``shape`` (unpadded cells), ``pshape`` (padded), ``sx``/``sy`` flat
    strides of x and y (z stride is 1), ``blk`` (bytes, 1 = blocked), ``arr`` (read-only
    uint8 numpy view of ``blk`` for vectorised line of sight), ``offset`` (global cell of
    local cell (0,0,0)), ``offsets`` (flat offset of each of the 26 MOVES).
    """

    __slots__ = ('shape', 'pshape', 'sx', 'sy', 'blk', 'arr', 'offset', 'offsets', 'moves')

    def __init__(self, blocked, offset=(0, 0, 0)):
        blocked = np.asarray(blocked, dtype=bool)
        nx, ny, nz = blocked.shape
        padded = np.ones((nx + 2, ny + 2, nz + 2), dtype=np.uint8)
        padded[1:-1, 1:-1, 1:-1] = blocked
        self.shape = (nx, ny, nz)
        self.pshape = padded.shape
        self.sy = nz + 2
        self.sx = (ny + 2) * (nz + 2)
        self.blk = padded.tobytes()
        del padded
        self.arr = np.frombuffer(self.blk, dtype=np.uint8)
        self.offset = tuple(int(o) for o in offset)
        self.offsets = [dx * self.sx + dy * self.sy + dz for dx, dy, dz in MOVES]
        #: per move: (flat offset, cost, dx, dy, dz), aligned with ``allowed(...)``
        self.moves = [(o, c, d[0], d[1], d[2]) for o, c, d in zip(self.offsets, MOVE_COST, MOVES)]

    # -- index arithmetic (local padded coordinates) -------------------------------
    def node(self, cell: tuple) -> int:
        """Flat node of a *global* cell index (at this grid's level)."""
        return ((int(cell[0]) - self.offset[0] + 1) * self.sx
                + (int(cell[1]) - self.offset[1] + 1) * self.sy
                + (int(cell[2]) - self.offset[2] + 1))

    def cell(self, n: int) -> tuple:
        """Global cell index (tuple of ints) of a flat node."""
        x, r = divmod(n, self.sx)
        y, z = divmod(r, self.sy)
        return (x - 1 + self.offset[0], y - 1 + self.offset[1], z - 1 + self.offset[2])

    def allowed_moves(self, n: int) -> list:
        """The 26 booleans 'move i (see MOVES) from node n is allowed' (no corner cutting)."""
        return allowed(self.blk, n, self.offsets)
