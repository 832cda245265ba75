"""Fixtures of the planner tests: the Warframe benchmark maps and a seeded generator."""
import os
from pathlib import Path

import numpy as np
import pytest

PKG_ROOT = Path(__file__).resolve().parents[1]


def warframe_dir():
    env = os.environ.get('WARFRAME_DIR')
    d = Path(env) if env else PKG_ROOT.parents[1] / 'shared' / 'benchmarks' / 'warframe'
    return d


@pytest.fixture(scope='session')
def warframe():
    """Directory of the Warframe benchmark; skips the test if it is not available."""
    d = warframe_dir()
    if not (d / 'Complex.3dmap').is_file():
        pytest.skip(f'Warframe benchmark not found at {d} (set WARFRAME_DIR to its directory)')
    return d


_maps = {}


@pytest.fixture(scope='session')
def load_map(warframe):
    """Cached loader: load_map('DA1') -> OccupancyGrid (maps are big: load each once)."""
    from core_pkg.geometry.grid import OccupancyGrid
    from sim_pkg.sim.worlds import read_3dmap

    def get(name):
        if name not in _maps:
            _maps[name] = OccupancyGrid(read_3dmap(warframe / f'{name}.3dmap'))
        return _maps[name]
    return get


@pytest.fixture
def rng():
    return np.random.default_rng(12345)
