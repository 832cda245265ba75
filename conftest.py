"""Fixtures for every test of the repository (pytest loads this file for each test below it):
the Moving AI Warframe benchmark maps, one fixture for the packages' tests and tests/."""
import os
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parent


def warframe_path() -> Path:
    """$WARFRAME_DIR, else ../shared/benchmarks/warframe beside the repository."""
    env = os.environ.get('WARFRAME_DIR')
    return Path(env) if env else REPO.parent / 'shared' / 'benchmarks' / 'warframe'


@pytest.fixture(scope='session')
def warframe_dir() -> Path:
    """The directory of the Warframe maps (*.3dmap, *.3dmap.3dscen); skips the test without it."""
    path = warframe_path()
    if not any(path.glob('*.3dmap')):
        pytest.skip(f'Warframe benchmark maps not found at {path} (set WARFRAME_DIR)')
    return path


@pytest.fixture(scope='session')
def load_map(warframe_dir):
    """load_map('DA1') -> core_pkg OccupancyGrid of that map, each loaded once (they are big);
    skips the test when that map is missing."""
    from core_pkg.geometry.grid import OccupancyGrid
    from sim_pkg.sim.worlds import read_3dmap
    maps = {}

    def get(name: str):
        if name not in maps:
            path = warframe_dir / f'{name}.3dmap'
            if not path.is_file():
                pytest.skip(f'Warframe map {path} not found')
            maps[name] = OccupancyGrid(read_3dmap(path))
        return maps[name]
    return get
