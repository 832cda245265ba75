"""quadrotor_sim + nmpc_controller as real processes, spiral mode (the paper's Section 4.1)."""
import math

import numpy as np
import pytest

pytestmark = pytest.mark.ros

HOVER = 0.8 * 9.81 / 4
R, W, CLIMB, DT = 3.0, 0.4, 0.1, 0.05
SECONDS = 30.0      # [s] simulated, of the spiral flight
# every step of the flight fits the readers' history: a lockstep simulator runs ahead of a test
# process that a loaded machine descheduled (depth 50 lost 52 steps once under a CPU hog)
DEPTH = 5000


def fly_spiral(ros_node, procs, seconds, extra_nmpc=None, namespace=None):
    from msgs_pkg.msg import MpcStatus, SimStatus
    from nav_msgs.msg import Odometry
    from ros_processes import spin_until

    ns = ['-r', f'__ns:={namespace}'] if namespace else []
    sim = procs('sim_pkg', 'quadrotor_sim', params={
        'world': 'empty', 'clock_mode': 'lockstep', 'start_from_world': False,
        'initial_position': [0.0, 0.0, 2.0], 'obstacles_rate': 0.0}, ros_args=ns)
    prefix = (namespace.rstrip('/') + '/') if namespace else ''
    odom, status, mpc = {}, {}, {}

    def keyed(store):
        def add(m):
            store.setdefault(round((m.header.stamp.sec + m.header.stamp.nanosec * 1e-9) / DT), m)
        return add

    ros_node.create_subscription(Odometry, prefix + 'odom', keyed(odom), DEPTH)
    ros_node.create_subscription(SimStatus, prefix + 'sim_status', keyed(status), DEPTH)
    ros_node.create_subscription(MpcStatus, prefix + 'mpc_status', keyed(mpc), DEPTH)
    # The simulator holds step 0 until the first command: start the controller once we hear it.
    assert spin_until(ros_node, lambda: 0 in odom and 0 in status, timeout=20.0), sim.output()
    nmpc = procs('mpc_pkg', 'nmpc_controller', params={
        'mode': 'spiral', 'use_sim_time': True, 'compiled': False, 'spiral_radius': R,
        'spiral_angular_speed': W, 'spiral_climb_rate': CLIMB, 'spiral_duration': 120.0,
        **(extra_nmpc or {})}, ros_args=ns)
    steps = int(round(seconds / DT))
    ok = spin_until(ros_node, lambda: len(odom) > steps and len(status) > steps,
                    timeout=30 + 2 * seconds)
    assert ok, sim.output() + nmpc.output()
    return odom, status, mpc, sim, nmpc


def test_spiral_30_s_every_bound_at_every_step(ros_node, procs):
    """The paper's Section 4.1 for the 30 s of simulated time of the NMPC issue (almost two
    turns of the helix: 2 pi / W = 15.7 s)."""
    odom, status, mpc, sim, nmpc = fly_spiral(ros_node, procs, SECONDS)
    last = int(round(SECONDS / DT))
    steps = range(1, last + 1)
    missing = [k for k in steps if k not in odom or k not in status]
    assert not missing, f'steps not received: {missing[:20]} ({len(missing)})'
    centre = np.array([-R, 0.0, 2.0])
    worst = {'err': 0.0, 'du': 0.0, 'v': 0.0, 'w': 0.0}
    for k in steps:
        t = k * DT
        ref = centre + [R * math.cos(W * t), R * math.sin(W * t), CLIMB * t]   # independent helix
        p = odom[k].pose.pose.position
        err = np.abs(np.array([p.x, p.y, p.z]) - ref)
        lin, ang = odom[k].twist.twist.linear, odom[k].twist.twist.angular
        du = np.abs(np.array(status[k].applied_thrust) - HOVER)      # thrust applied up to step k
        worst['err'] = max(worst['err'], err.max())
        worst['du'] = max(worst['du'], du.max())
        worst['v'] = max(worst['v'], max(abs(lin.x), abs(lin.y), abs(lin.z)))
        worst['w'] = max(worst['w'], max(abs(ang.x), abs(ang.y), abs(ang.z)))
    assert worst['err'] <= 2.5, worst
    assert worst['du'] <= 1.96 + 1e-9, worst
    assert worst['v'] <= 5.0, worst
    assert worst['w'] <= 2.0, worst
    # it really tracks: after the transient the error is small, and the controller reported OK
    late = [np.abs(np.array([odom[k].pose.pose.position.x, odom[k].pose.pose.position.y,
                             odom[k].pose.pose.position.z]) - (centre + [R * math.cos(W * k * DT),
                                                                         R * math.sin(W * k * DT),
                                                                         CLIMB * k * DT])).max()
            for k in range(400, last + 1)]
    assert max(late) < 1.0
    assert all(mpc[k].status == 0 for k in range(1, last) if k in mpc)
    assert status[last].collision_count == 0 and status[last].lockstep_timeouts == 0
