"""A small campaign on a local Ray cluster of 2 workers: 22 short flights in generated worlds,
one made to crash (its worker process exits) and one made to hang (cancelled at the wall
limit, counted from its start on a worker); the campaign goes on, every flight is recorded
once in results.jsonl and results.csv with its outcome, a flight's scores are those of its
spec flown alone, and an interrupted campaign resumes with only the missing flights."""
import csv
import io
import json

import numpy as np
import pytest
import yaml

pytestmark = pytest.mark.slow

CAMPAIGN = {
    'name': 'ci', 'seed': 3, 'flights': 22, 'duration': 12.0, 'wall_limit': 15.0,
    'worlds': [{'random': {'bounds': {'min': [-5, -5, 0], 'max': [15, 15, 8]}, 'count': [2],
                           'radius': [0.5, 1.0], 'height': [3.0, 6.0],
                           'region': {'min': [2, 2], 'max': [8, 8]}, 'min_gap': 3.0}}],
    'sampling': {'clearance': 1.5, 'min_distance': 4.0, 'altitude': [1.5, 4.0], 'margin': 1.0},
    'faults': {'crash': [3], 'hang': [5]}}


def test_a_campaign_with_a_crash_and_a_hang_on_two_workers(tmp_path):
    from campaign_pkg.campaign import RESULTS, TABLE, fly_spec, read_results, run_campaign
    from campaign_pkg.campaign_file import read_campaign
    path = tmp_path / 'ci.yaml'
    path.write_text(yaml.safe_dump(CAMPAIGN))
    c = read_campaign(path)
    out = tmp_path / 'out'
    progress = io.StringIO()
    records = run_campaign(c, out, workers=2, stream=progress)
    assert sorted(r['id'] for r in records) == list(range(22))
    by_id = {r['id']: r for r in records}
    outcomes = {i: (r['outcome'], r['error'][:200]) for i, r in by_id.items()}
    assert by_id[3]['outcome'] == 'crashed' and 'Worker' in by_id[3]['error'], outcomes
    assert by_id[5]['outcome'] == 'hung' and 'wall_limit' in by_id[5]['error'], outcomes
    flown = [r for r in records if r['id'] not in (3, 5)]
    assert all(r['outcome'] == 'ok' for r in flown), [r['error'] for r in flown]
    assert sum(r['scores']['success'] for r in flown) >= 10
    assert '22/22 flights, 2 not flown' in progress.getvalue(), progress.getvalue()[-300:]
    rows = list(csv.DictReader(open(out / TABLE)))
    assert sorted(int(r['id']) for r in rows) == list(range(22))
    assert {r['id']: r['outcome'] for r in rows}['3'] == 'crashed'
    # a flight is a pure function of its spec: flown again here, the same trajectory
    again = fly_spec(by_id[7]['spec'])
    for key in ('success', 'min_clearance', 'tracking_p95', 'steps', 'flight_time'):
        assert again[key] == by_id[7]['scores'][key]
    np.testing.assert_array_equal(again['vehicles'][0]['trajectory'],
                                  by_id[7]['scores']['vehicles'][0]['trajectory'])
    # interrupted: the last four records lost, the one before cut in half
    lines = (out / RESULTS).read_text().splitlines()
    kept = lines[:-5] + [lines[-5][:40]]
    (out / RESULTS).write_text('\n'.join(kept) + '\n')
    lost = {json.loads(line)['id'] for line in lines[-5:]}
    c['faults'] = {}                              # the crash and the hang are recorded already
    resumed = run_campaign(c, out, workers=2, stream=io.StringIO())
    assert sorted(r['id'] for r in resumed) == list(range(22))
    assert {r['id'] for r in read_results(out)[-5:]} == lost
    rows = list(csv.DictReader(open(out / TABLE)))
    assert sorted(int(r['id']) for r in rows) == list(range(22))
