"""The two LiDAR flights without a map that known_radius stopped in the paper_density campaign
(flown 2026-12-24 on bb1331b; their records are kept in data/blind_zone_flights.jsonl), flown
again from their specs by the headless runner: 353 (random_3, calm) found no path avoiding its
blind zone at step 0 and hovered, 181 (random_8, breezy) replanned 21 times near a column and
ended 9.5 m short. Both reach their goal now, without a collision and with the clearance the
no-map flights keep."""
import json
from pathlib import Path

import pytest

from campaign_pkg.campaign import fly_spec

RESULTS = Path(__file__).parent / 'data' / 'blind_zone_flights.jsonl'


def spec_of(flight: int) -> dict:
    for line in RESULTS.read_text().splitlines():
        record = json.loads(line)
        if record['id'] == flight:
            return record['spec']
    raise KeyError(flight)


@pytest.mark.parametrize('flight', [353, 181])
def test_lidar_flights_without_a_map_reach_their_goal(flight):
    spec = spec_of(flight)
    assert spec['sim']['sensor_model'] == 'lidar' and spec['planner']['map_update'] == 'rays'
    scores = fly_spec(spec)
    assert scores['success'], scores
    assert scores['collisions'] == 0 and scores['min_clearance'] >= 1.0 - 0.15
