"""Campaign files and flight specs, no ROS: every spec is a pure function of (campaign, index),
its starts and goals are free, far enough apart and inside the bounds, generated worlds travel
as text, and a bad file is refused with the entry named."""
import numpy as np
import pytest
import yaml

from campaign_pkg.campaign_file import (CampaignError, flight_spec, flight_spec_of,
                                        load_flight_world, read_campaign)

CAMPAIGN = {
    'name': 'unit', 'seed': 5, 'flights': 30, 'duration': 20.0,
    'worlds': [{'builtin': 'paper_obstacles'},
               {'random': {'bounds': {'min': [-10, -10, 0], 'max': [30, 25, 15]},
                           'count': [3, 8], 'radius': [0.5, 2.0], 'height': [4.0, 10.0],
                           'region': {'min': [0, 0], 'max': [20, 15]}, 'min_gap': 3.0}}],
    'sampling': {'clearance': 1.5, 'min_distance': 8.0, 'max_distance': 30.0, 'separation': 3.0},
    'fleet': [1, 3], 'sweep': {'nmpc.v_cruise': [1.0, 2.0]}, 'faults': {'crash': [2]}}


@pytest.fixture
def campaign(tmp_path):
    path = tmp_path / 'unit.yaml'
    path.write_text(yaml.safe_dump(CAMPAIGN))
    return read_campaign(path)


def test_specs_are_pure_functions_of_the_campaign_and_the_index(campaign):
    specs = [flight_spec_of(campaign, i) for i in range(30)]
    assert specs == [flight_spec_of(campaign, i) for i in range(30)]
    assert len({str(s['vehicles']) for s in specs}) == 30            # every flight its own
    kinds = {s['labels']['world'] for s in specs}
    assert 'paper_obstacles' in kinds and {'random_3', 'random_8'} & kinds
    assert {s['labels']['vehicles'] for s in specs} == {1, 3}
    assert {s['nmpc']['v_cruise'] for s in specs} == {1.0, 2.0}
    assert [s['id'] for s in specs if s['fault']] == [2]
    generated = [s for s in specs if s['world_yaml']]
    assert generated and len({s['seed'] for s in generated}) == len(generated)


def test_starts_and_goals_are_free_apart_and_in_bounds(campaign):
    s = campaign['sampling']
    for i in range(30):
        spec = flight_spec_of(campaign, i)
        world = load_flight_world(spec)
        starts = np.array([v['start'] for v in spec['vehicles']])
        goals = np.array([v['goal'] for v in spec['vehicles']])
        for p in np.vstack([starts, goals]):
            assert world.distance(p) >= s['clearance']
            assert np.all(p >= world.bounds_min + s['margin'])
            assert np.all(p <= world.bounds_max - s['margin'])
            assert s['altitude'][0] <= p[2] <= s['altitude'][1]
        d = np.linalg.norm(goals - starts, axis=1)
        assert np.all(d >= s['min_distance']) and np.all(d <= s['max_distance'])
        for group in (starts, goals):
            d = np.linalg.norm(group[:, None] - group[None], axis=2) + np.eye(len(group)) * 99
            assert d.min() >= s['separation']
        names = [v.name for v in flight_spec(spec).vehicles]
        assert names == ([''] if len(names) == 1 else [f'drone{k + 1}'
                                                         for k in range(len(names))])


def test_a_generated_world_is_its_text_and_seed(campaign):
    spec = next(s for s in (flight_spec_of(campaign, i) for i in range(30)) if s['world_yaml'])
    a = load_flight_world(spec)
    count = spec['labels']['density']
    assert len(a.obstacles) == count
    other = dict(spec, seed=spec['seed'] + 1)
    b = load_flight_world(other)
    assert not np.array_equal(a.surface_points(1.0), b.surface_points(1.0))
    np.testing.assert_array_equal(a.surface_points(1.0),
                                  load_flight_world(dict(spec)).surface_points(1.0))


@pytest.mark.parametrize('change, message', [
    ({'worlds': []}, 'no worlds'), ({'worlds': [{'planet': 'mars'}]}, 'worlds\\[0\\]'),
    ({'wind': 3}, 'unknown keys'), ({'sweep': {'v_cruise': [1.0]}}, 'sweep key')])
def test_bad_campaign_files_are_refused_with_the_entry(tmp_path, change, message):
    path = tmp_path / 'bad.yaml'
    path.write_text(yaml.safe_dump({**CAMPAIGN, **change}))
    with pytest.raises(CampaignError, match=message):
        read_campaign(path)


def test_an_unknown_parameter_override_is_refused_by_the_schema(campaign):
    campaign['sim'] = {'disturbance': 'gusts'}
    with pytest.raises(ValueError, match='disturbance'):
        flight_spec(flight_spec_of(campaign, 0)).sim_parameters()


def test_variants_are_drawn_by_weight_and_set_several_nodes(tmp_path):
    """A variant sets parameters of several nodes at once (a LiDAR without a map: simulator,
    planner and NMPC), drawn per flight in proportion to its weight, labelled; bad ones refused."""
    doc = {**CAMPAIGN, 'fleet': [1], 'faults': {}, 'variants': [
        {'name': 'surface'},
        {'name': 'lidar_no_map', 'weight': 3, 'sim': {'sensor_model': 'lidar',
                                                      'publish_map': False},
         'planner': {'plan_without_map': True, 'map_update': 'rays'},
         'nmpc': {'map_update': 'rays'}}]}
    path = tmp_path / 'v.yaml'
    path.write_text(yaml.safe_dump(doc))
    c = read_campaign(path)
    specs = [flight_spec_of(c, i) for i in range(200)]
    lidar = [s for s in specs if s['labels']['variant'] == 'lidar_no_map']
    assert 0.65 < len(lidar) / len(specs) < 0.85                    # weight 3 of 4
    for s in specs:
        flown = flight_spec(s)
        p, planner = flown.sim_parameters(), flown.planner_parameters(flown.vehicles[0])
        is_lidar = s['labels']['variant'] == 'lidar_no_map'
        assert (p.sensor_model == 'lidar') == is_lidar and p.publish_map != is_lidar
        assert (planner.map_update == 'rays') == is_lidar == planner.plan_without_map
        assert (flown.nmpc_parameters().map_update == 'rays') == is_lidar
    for bad in ({'sim': {}}, {'name': 'x', 'weight': 0}, {'name': 'x', 'sensor': 'lidar'}):
        path.write_text(yaml.safe_dump({**doc, 'variants': [bad]}))
        with pytest.raises(CampaignError, match='variants'):
            read_campaign(path)
