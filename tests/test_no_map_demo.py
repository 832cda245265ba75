"""./demo.sh --no-map --sensor lidar: no map_cloud, the planner and the NMPC know only the
LiDAR's clouds; the recorded flight reaches the goal without a collision, with the true
clearance of the in-process flights (tests/test_no_map_flights.py)."""
from pathlib import Path

import numpy as np
import pytest

from test_scenarios import check_flight, fly, recorded

pytestmark = [pytest.mark.ros, pytest.mark.slow]

DEMO = Path(__file__).resolve().parent.parent / 'tools' / 'demo.py'


@pytest.mark.skipif('--no-map' not in DEMO.read_text(), reason='demo.py has no --no-map yet')
def test_the_demo_flies_paper_obstacles_on_the_lidar_alone(tmp_path):
    run, bag = fly(tmp_path, '--world', 'paper_obstacles', '--no-map', '--sensor', 'lidar')
    assert run.returncode == 0, run.stdout + run.stderr
    data = recorded(bag)
    assert all(s.map_count == 0 for s in data['sim_status'])        # no map_cloud at all
    check_flight(data, np.array([20.0, 15.0, 6.0]), clearance_min=1.0 - 0.15,
                 check_bounds=False)
