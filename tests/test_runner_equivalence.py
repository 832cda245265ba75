"""The headless runner (campaign_pkg.runner, no DDS) flies the same flight as the real nodes in
lockstep over DDS (tools/demo.py: simulator, planner, NMPC and recorder as processes): for the
same world, start, goal and seed, the bag's planned paths (stamp and every waypoint) and rotor
thrusts at every recorded step equal the runner's to 1e-9 N: paper_obstacles, forest (with its
replan), a fleet of three, the field disturbance profile, and a LiDAR flight without a map (rays
maps, a world event) in a generated world, replayed from a campaign spec with the command the
campaign's report gives (demo --world FILE --goal --set). One DDS flight per case; the paper,
fleet and field flights are the session's (conftest.py), which test_scenarios, test_fleet and
test_disturbance_scenarios check too."""
import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

pytestmark = [pytest.mark.ros, pytest.mark.slow]

REPO = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(REPO / 'tools'))
STEP_NS = 50_000_000


def demo(cmd: list, reach: bool = True, timeout: float = 600.0) -> None:
    """Fly the demo; `reach`: it must report the goal reached (exit 0), else only a clean run
    (a flight cut short by --duration exits 1 with every node's exit code 0)."""
    check_run(subprocess.run(cmd, capture_output=True, text=True, timeout=timeout,
                             env=os.environ.copy()), reach)


def check_run(run, reach: bool) -> None:
    """A finished demo run (see `demo`)."""
    text = run.stdout[-3000:] + run.stderr[-3000:]
    if reach:
        assert run.returncode == 0, text
    else:
        assert 'exit codes' in run.stdout and ': 1' not in run.stdout.split('exit codes')[1] \
            and 'error:' not in run.stderr, text


def recorded(bag: Path, ns: str) -> tuple[dict, list]:
    """({step: rotor thrusts (4,)}, [(step, waypoints (n, 3))]) of one vehicle of a bag."""
    from rclpy.serialization import deserialize_message
    from msgs_pkg.msg import RotorThrust
    from nav_msgs.msg import Path as PathMsg
    from sim_pkg.bag.reader import BagReader
    prefix = f'/{ns}/' if ns else '/'
    thrusts, paths = {}, []
    with BagReader(bag) as reader:
        for m in reader.messages([prefix + 'rotor_thrusts', prefix + 'planned_path']):
            if m.topic.endswith('rotor_thrusts'):
                msg = deserialize_message(m.data, RotorThrust)
                t = msg.header.stamp.sec * 1_000_000_000 + msg.header.stamp.nanosec
                assert t % STEP_NS == 0
                thrust = np.array(msg.thrust)
                # a re-announced step is answered again with the same command
                assert np.array_equal(thrusts.setdefault(t // STEP_NS, thrust), thrust)
            else:
                msg = deserialize_message(m.data, PathMsg)
                t = msg.header.stamp.sec * 1_000_000_000 + msg.header.stamp.nanosec
                paths.append((t // STEP_NS, np.array([[p.pose.position.x, p.pose.position.y,
                                                       p.pose.position.z] for p in msg.poses])))
    return thrusts, paths


def check_same_flight(bag: Path, spec) -> None:
    from campaign_pkg.runner import FlightRunner
    records = {v.name: recorded(bag, v.name) for v in spec.vehicles}
    steps = max(max(thrusts) for thrusts, _p in records.values()) + 1
    runner = FlightRunner(spec)
    runner.run(steps)
    for v in runner.vehicles:
        thrusts, paths = records[v.spec.name]
        assert sorted(thrusts) == list(range(steps)), 'the bag misses steps'
        ours = np.array([s.thrust for s in v.steps])
        theirs = np.array([thrusts[k] for k in range(steps)])
        off = np.flatnonzero(np.abs(ours - theirs).max(axis=1) > 1e-9)
        assert not len(off), f'{v.spec.name}: thrusts differ from step {off[:1]} on'
        planned = [(r.step, r.waypoints) for r in v.reports if r.waypoints is not None]
        assert [k for k, _w in planned] == [k for k, _w in paths]
        for (_k, a), (_j, b) in zip(planned, paths):
            assert a.shape == b.shape and np.abs(a - b).max() <= 1e-9
    return runner


def demo_cmd(out: Path, *args) -> list:
    return [sys.executable, str(REPO / 'tools' / 'demo.py'), '--no-figures', '--out', str(out),
            *args]


def test_paper_obstacles(paper_demo):
    from campaign_pkg.runner import FlightSpec, VehicleSpec
    run, bag = paper_demo                       # demo --world paper_obstacles (conftest)
    check_run(run, reach=True)
    runner = check_same_flight(bag, FlightSpec(
        'paper_obstacles', (VehicleSpec('', (0.0, 0.0, 2.0), (20.0, 15.0, 6.0)),)))
    assert len(runner.vehicles[0].steps) > 250


def test_forest_with_its_replan(tmp_path):
    from campaign_pkg.runner import FlightSpec, VehicleSpec
    demo(demo_cmd(tmp_path / 'bag', '--world', 'forest', '--duration', '16'), reach=False)
    runner = check_same_flight(tmp_path / 'bag', FlightSpec(
        'forest', (VehicleSpec('', (-18.0, -18.0, 2.0), (18.0, 18.0, 3.0)),)))
    paths = [r for r in runner.vehicles[0].reports if r.waypoints is not None]
    assert len(paths) >= 2, 'the forest flight replans around a sensed column'


def test_a_fleet_of_three(fleet_demo):
    from campaign_pkg.runner import FlightSpec, VehicleSpec
    from demo import FLEET_CLOUD_RATE, FLEET_LOOKAHEAD, fleet_layout
    run, bag = fleet_demo                       # demo --drones 3 (conftest)
    check_run(run, reach=True)
    fleet = fleet_layout('crossing', 3, 'paper_obstacles')
    check_same_flight(bag, FlightSpec(
        'paper_obstacles', tuple(VehicleSpec(v['name'], tuple(v['start']), tuple(v['goal']))
                                 for v in fleet),
        sim={'vehicle_lookahead': FLEET_LOOKAHEAD, 'obstacles_rate': FLEET_CLOUD_RATE}))


def test_a_lidar_flight_without_a_map_replayed_from_a_campaign(tmp_path):
    """A generated world (random_columns, a seed of its own), a sampled start and goal, its
    disturbance profile, a spinning LiDAR without a map_cloud (planner and NMPC on log-odds
    maps that clear along the rays, map_update rays), a world event that moves an obstacle and
    a parameter override: the replay command the campaign report gives flies the same flight."""
    from campaign_pkg.campaign import demo_command
    from campaign_pkg.campaign_file import flight_spec, flight_spec_of, read_campaign
    c = read_campaign(REPO / 'campaign_pkg' / 'campaigns' / 'paper_density.yaml')
    c['sim'] = {'sensor_model': 'lidar', 'publish_map': False,
                'world_events': [2.0, 0, 0.0, 2.0, 0.0]}
    c['planner'] = {'plan_without_map': True, 'map_update': 'rays'}
    c['nmpc'] = {'map_update': 'rays', 'v_cruise': 2.5}
    spec = flight_spec_of(c, 4)
    spec['duration'] = 8.0
    cmd = demo_command(spec, tmp_path, REPO)
    assert 'quadrotor_sim.sensor_model="lidar"' in cmd and 'nmpc_controller.v_cruise=2.5' in cmd
    demo(cmd, reach=False)
    runner = check_same_flight(tmp_path / 'replays' / 'flight_4', flight_spec(spec))
    assert runner.p.sensor_model == 'lidar' and not runner.p.publish_map
    assert runner.vehicles[0].loop.obstacles.map is not None          # the NMPC's rays map
    assert not runner.events.pending                      # the world event of t = 2 s moved it


def test_paper_obstacles_in_the_field_disturbance_profile(field_demo):
    """The richest profile of sim_pkg/config/disturbance_profiles.yaml: Dryden turbulence on a
    cross wind, drag, motor lag, payload, odometry noise and bias drift (seeded)."""
    from campaign_pkg.runner import FlightSpec, VehicleSpec
    run, bag = field_demo                       # 15 s of it (conftest FIELD_ARGS)
    check_run(run, reach=False)
    check_same_flight(bag, FlightSpec(
        'paper_obstacles', (VehicleSpec('', (0.0, 0.0, 2.0), (20.0, 15.0, 6.0)),),
        sim={'disturbance': 'field'}))
