"""The stack on three "computers": the simulator on one host, the drone's planner and NMPC on a
second, the monitor and recorder (tools/demo.py) on a third -- Linux network namespaces joined
by a bridge (tools/netns.py), DDS over UDP with the discovery range that crosses hosts (SUBNET,
multicast discovery), nothing on loopback between them. The paper's flight reaches its goal, also
when the drone's link is cut for 2 s mid-flight, in both clock modes."""
import os
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest

pytestmark = [pytest.mark.ros, pytest.mark.slow]

REPO = Path(__file__).resolve().parent.parent
GOAL = np.array([20.0, 15.0, 6.0])


@pytest.fixture
def hosts():
    from netns import VirtualHosts, unavailable_reason
    reason = unavailable_reason()
    if reason:
        pytest.skip(f'no virtual hosts here: {reason}')
    with VirtualHosts(['sim', 'drone', 'monitor']) as made:
        yield made


def fly_across_hosts(hosts, tmp_path, clock: str, cut_within: float | None = None,
                     cut_for: float = 2.0):
    """Run the demo on the monitor host with the nodes on their hosts; cut the drone's link for
    `cut_for` wall seconds once the demo reports the vehicle within `cut_within` m of the goal
    (mid-flight: it starts 25.3 m away; a time would not do, the real-time clock runs before the
    start). Returns (exit code, output, bag, log dir)."""
    bag = tmp_path / 'bag'
    env = {**os.environ, 'ROS_AUTOMATIC_DISCOVERY_RANGE': 'SUBNET',
           'FASTDDS_BUILTIN_TRANSPORTS': 'UDPv4'}       # no shared memory between "hosts"
    cmd = [*hosts.exec_prefix('monitor'), sys.executable, str(REPO / 'tools' / 'demo.py'),
           '--no-figures', '--out', str(bag), '--clock', clock, '--duration', '60',
           '--netns', f"quadrotor_sim={hosts.namespace('sim')}",
           '--netns', f"hlt_planner={hosts.namespace('drone')}",
           '--netns', f"nmpc_controller={hosts.namespace('drone')}"]
    proc = subprocess.Popen(cmd, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True,
                            env=env)
    lines = []
    cut_done = cut_within is None
    deadline = time.monotonic() + 600
    for line in proc.stdout:
        lines.append(line)
        if not cut_done and 'to goal' in line and \
                float(line.split('to goal')[1].split('m')[0]) <= cut_within:
            hosts.link_down('drone')
            time.sleep(cut_for)
            hosts.link_up('drone')
            cut_done = True
        assert time.monotonic() < deadline, ''.join(lines)
    code = proc.wait()
    return code, ''.join(lines), bag, tmp_path / 'bag_logs'


def flight(bag):
    from sim_pkg.analysis.plot_run import read_run
    return read_run(bag)


@pytest.mark.parametrize('clock', ['lockstep', 'real_time'])
def test_flight_survives_a_cut_link_between_the_hosts(hosts, tmp_path, clock):
    code, out, bag, logs = fly_across_hosts(hosts, tmp_path, clock, cut_within=20.0)
    assert 'goal reached          yes' in out and 'collisions 0' in out, out
    if clock == 'lockstep':
        assert code == 0, out     # the same flight as without the cut: every bound held
    # real time: the recovery after 2 s without commands may exceed a soft bound of Table 1
    # (measured: |omega| up to 2.5 rad/s for a few steps), which the demo reports; the flight
    # still reaches the goal without a restart
    run = flight(bag)
    p = run['odom'][-1].pose.pose.position
    assert np.linalg.norm(np.array([p.x, p.y, p.z]) - GOAL) <= 0.5
    assert run['sim_status'][-1].collision_count == 0
    nmpc_log = next(logs.glob('nmpc_controller_*.log')).read_text()
    sim_log = next(logs.glob('quadrotor_sim_*.log')).read_text()
    if clock == 'lockstep':
        # simulated time waits for the drone; the simulator says so in its status
        assert run['sim_status'][-1].lockstep_timeouts > 0, sim_log
    else:
        assert 'STALE_INPUT' in nmpc_log or 'no odometry' in nmpc_log, nmpc_log
        assert max(s.command_losses for s in run['sim_status']) > 0, sim_log
