"""`ros2 run sim_pkg plot_run BAG [--out DIR] [--ns /drone1]`: the paper's figures from a bag alone.

Reads odom, sim_status, mpc_status, rotor_thrusts, reference_path / planned_path and map_cloud
from a bag recorded by bag_record (or `ros2 bag record -s mcap`) and writes PNGs beside it:
trajectory_3d (Figs. 1, 5), position_tracking (Figs. 2, 6), control_inputs (Figs. 3, 7),
velocities (Figs. 4, 8), obstacle_distance (Fig. 9), solve_time and, from the simulator's
ground truth, disturbance (wind, true_disturbance vs disturbance_estimate). Positions are map (ENU),
velocities body (FLU), as recorded. A figure whose topics are not in the bag is skipped with a
printed note naming them; messages are deduplicated by stamp (lockstep re-announcements).
"""
from __future__ import annotations

import argparse
import sys
from pathlib import Path

import numpy as np

from sim_pkg.analysis import plot_disturbance
from sim_pkg.bag.reader import BagError, BagReader
from sim_pkg.bag.ros import import_message_type
from core_pkg.model import frames
from core_pkg.model.quadrotor_model import QuadrotorParams
from core_pkg.model.state import RATES, VELOCITY
from core_pkg.ros_io.odometry import OdometryError, odometry_state, stamp_ns
from core_pkg.ros_io.point_cloud import cloud_to_xyz

MODEL = QuadrotorParams()          # Table 1 (core_pkg/model/quadrotor_model.yaml)
# The NMPC's bounds drawn on the figures: the paper's Table 1 values (the NMPC's defaults; the
# bag does not hold parameters): |v| <= 5 m/s, |omega| <= 2 rad/s, |p - p_ref| <= 2.5 m per axis,
# d_safe = 1 m; distances are capped at 12 m (nothing sensed within r_det), Fig. 9.
V_MAX, W_MAX, ERR_MAX, D_SAFE, CAP = 5.0, 2.0, 2.5, 1.0, 12.0
SAMPLE_TIME_MS = 50.0              # Table 1: control period

WANTED = ('odom', 'sim_status', 'mpc_status', 'rotor_thrusts', 'reference_path', 'map_cloud',
          'planned_path', *plot_disturbance.TOPICS)


def _t(msg) -> float:
    return stamp_ns(msg.header.stamp) * 1e-9


def _dedupe(msgs: list) -> list:
    """One message per header stamp (the first), in stamp order."""
    seen = {}
    for m in msgs:
        seen.setdefault(stamp_ns(m.header.stamp), m)
    return [seen[k] for k in sorted(seen)]


def read_run(bag: Path, ns: str = '') -> dict:
    """Deserialised messages of the topics the figures need, by topic (without namespace)."""
    from rclpy.serialization import deserialize_message
    prefix = '/' + ns.strip('/') + '/' if ns.strip('/') else '/'
    out: dict[str, list] = {w: [] for w in WANTED}
    with BagReader(bag) as reader:
        types = {t.name: t.type for t in reader.topics()}
        names = [prefix + w for w in WANTED if prefix + w in types]
        classes = {n: import_message_type(types[n]) for n in names}
        for m in reader.messages(names, on_damaged=lambda c: print(f'plot_run: note: {c}')):
            out[m.topic[len(prefix):]].append(deserialize_message(m.data, classes[m.topic]))
    for key in ('odom', 'sim_status', 'mpc_status', 'rotor_thrusts', *plot_disturbance.TOPICS):
        out[key] = _dedupe(out[key])
    out['prefix'] = prefix
    if not out['odom']:
        raise BagError(f'{bag}: no {prefix}odom messages; is this a flight of our stack?')
    return out


def _states(odom: list, notes: list[str]) -> tuple[list, list]:
    """(messages, OdometryState) of the usable odometry (ros_io.odometry is THE conversion)."""
    msgs, states = [], []
    frame = odom[0].header.frame_id or 'map'      # the run's world frame (map, ENU)
    for m in odom:
        try:
            states.append(odometry_state(m, frame_id=frame))
            msgs.append(m)
        except OdometryError as exc:
            notes.append(f'odom at t = {_t(m):.3f} s skipped: {exc}')
    if not states:
        raise BagError('no usable odom message: ' + '; '.join(notes[:3]))
    return msgs, states


def plot(run: dict, out_dir: Path) -> tuple[list[Path], list[str]]:
    """Writes the figures; returns (files, notes about skipped figures or messages)."""
    import matplotlib
    matplotlib.use('Agg')
    import matplotlib.pyplot as plt

    out_dir.mkdir(parents=True, exist_ok=True)
    notes: list[str] = []
    prefix = run.get('prefix', '/')

    def topic(name: str) -> str:
        return prefix + name

    odom, states = _states(run['odom'], notes)
    t0 = _t(odom[0])
    t = np.array([s.stamp_ns * 1e-9 for s in states]) - t0
    p = np.array([s.position for s in states])
    v = np.array([frames.frd_to_flu(s.x[VELOCITY]) for s in states])     # body FLU
    w = np.array([frames.frd_to_flu(s.x[RATES]) for s in states])
    by_stamp = {s.stamp_ns: s for s in states}
    pairs = [(m, by_stamp.get(stamp_ns(m.header.stamp))) for m in run['mpc_status']]
    pairs = [(m, o) for m, o in pairs if o is not None]     # statuses of a control step only
    mpc = [m for m, _ in pairs]
    tm = np.array([_t(m) for m in mpc]) - t0
    err = np.array([[m.tracking_error.x, m.tracking_error.y, m.tracking_error.z]
                    for m in mpc]).reshape(-1, 3)
    p_ref = np.array([o.position for _, o in pairs]).reshape(-1, 3) - err
    files = []

    def save(fig, name):
        path = out_dir / f'{name}.png'
        fig.tight_layout()
        fig.savefig(path, dpi=110)
        plt.close(fig)
        files.append(path)

    def skip(name: str, missing: str) -> None:
        notes.append(f'{name} skipped: no {missing} in the bag')

    # Figs. 1 / 5: 3D reference vs flown trajectory, with the obstacles
    fig = plt.figure(figsize=(7, 6))
    ax = fig.add_subplot(projection='3d')
    if run['map_cloud']:
        cloud = cloud_to_xyz(run['map_cloud'][-1])
        if len(cloud):
            low = np.minimum(p.min(0), p_ref.min(0)) if len(p_ref) else p.min(0)
            lo, hi = low - 3, p.max(0) + 3
            cloud = cloud[np.all((cloud >= lo) & (cloud <= hi), axis=1)]
            cloud = cloud[:: max(1, len(cloud) // 4000)]
            ax.scatter(cloud[:, 0], cloud[:, 1], cloud[:, 2], s=1, c='0.6', alpha=0.35,
                       label='obstacles')
    path_msg, label = ((run['reference_path'], 'reference (smoothed)') if run['reference_path']
                       else (run['planned_path'], 'planned path'))
    if path_msg:
        ref = np.array([[q.pose.position.x, q.pose.position.y, q.pose.position.z]
                        for q in path_msg[-1].poses]).reshape(-1, 3)
        ax.plot(ref[:, 0], ref[:, 1], ref[:, 2], 'r--', lw=1.2, label=label)
    elif len(p_ref):
        notes.append(f"trajectory_3d: no {topic('reference_path')} or {topic('planned_path')}; "
                     f"reference from {topic('mpc_status')}")
        ax.plot(p_ref[:, 0], p_ref[:, 1], p_ref[:, 2], 'r--', lw=1.2, label='reference')
    else:
        notes.append(f"trajectory_3d: no {topic('reference_path')}, {topic('planned_path')} or "
                     f"{topic('mpc_status')}: flown trajectory only")
    ax.plot(p[:, 0], p[:, 1], p[:, 2], 'b', lw=1.5, label='flown')
    ax.scatter(*p[0], c='g', s=30, label='start')
    ax.scatter(*p[-1], c='k', s=30, label='end')
    ax.set_xlabel('x east [m]')
    ax.set_ylabel('y north [m]')
    ax.set_zlabel('z up [m]')
    ax.set_title('Reference and flown trajectory (map, ENU)')
    ax.legend(loc='upper left', fontsize=8)
    save(fig, 'trajectory_3d')

    # Figs. 2 / 6: position vs reference per axis, and the tracking error with its bounds
    if not mpc:
        skip('position_tracking', topic('mpc_status'))
    else:
        fig, axes = plt.subplots(3, 2, figsize=(10, 7), sharex=True)
        for i, name in enumerate('xyz'):
            axes[i, 0].plot(t, p[:, i], 'b', label='flown')
            axes[i, 0].plot(tm, p_ref[:, i], 'r--', label='reference')
            axes[i, 1].plot(tm, err[:, i], 'b')
            axes[i, 0].set_ylabel(f'{name} [m]')
            axes[i, 1].axhline(ERR_MAX, color='r', ls=':')
            axes[i, 1].axhline(-ERR_MAX, color='r', ls=':')
            axes[i, 1].set_ylabel(f'e_{name} [m]')
        axes[0, 0].legend(fontsize=8)
        axes[0, 0].set_title('position vs reference')
        axes[0, 1].set_title(f'tracking error p - p_ref, bounds +-{ERR_MAX:g} m')
        axes[2, 0].set_xlabel('t [s]')
        axes[2, 1].set_xlabel('t [s]')
        save(fig, 'position_tracking')

    # Figs. 3 / 7: du = F - m g / 4 per rotor, with its bounds
    thr = run['rotor_thrusts']
    if not thr:
        skip('control_inputs', topic('rotor_thrusts'))
    else:
        fig, ax = plt.subplots(figsize=(8, 4))
        tt = np.array([_t(m) for m in thr]) - t0
        du = np.array([list(m.thrust) for m in thr]) - MODEL.hover_thrust
        for i in range(4):
            ax.plot(tt, du[:, i], lw=1, label=f'rotor {i + 1}')
        ax.axhline(MODEL.du_max, color='r', ls=':')
        ax.axhline(-MODEL.du_max, color='r', ls=':', label=f'+-{MODEL.du_max:g} N')
        ax.set_xlabel('t [s]')
        ax.set_ylabel('du [N]')
        ax.set_title('control input difference du = F - mg/4')
        ax.legend(fontsize=8, ncol=5)
        save(fig, 'control_inputs')

    # Figs. 4 / 8: body velocities and rates, with their bounds
    fig, axes = plt.subplots(2, 1, figsize=(8, 6), sharex=True)
    for i, name in enumerate('xyz'):
        axes[0].plot(t, v[:, i], label=f'v_{name}')
        axes[1].plot(t, w[:, i], label=f'omega_{name}')
    for ax, bound, unit in ((axes[0], V_MAX, 'm/s'), (axes[1], W_MAX, 'rad/s')):
        ax.axhline(bound, color='r', ls=':')
        ax.axhline(-bound, color='r', ls=':')
        ax.legend(fontsize=8, ncol=3)
        ax.set_ylabel(unit)
    axes[0].set_title(f'velocity (body FLU), bounds +-{V_MAX:g} m/s')
    axes[1].set_title(f'angular velocity (body FLU), bounds +-{W_MAX:g} rad/s')
    axes[1].set_xlabel('t [s]')
    save(fig, 'velocities')

    # Fig. 9: distance to the nearest obstacle, capped at 12 m when nothing is within r_det
    sim = run['sim_status']
    if not mpc and not sim:
        skip('obstacle_distance', f"{topic('mpc_status')} or {topic('sim_status')}")
    else:
        fig, ax = plt.subplots(figsize=(8, 4))
        if mpc:
            d = np.minimum(np.array([m.nearest_obstacle_distance for m in mpc]), CAP)
            ax.plot(tm, d, 'b', label=f'nearest sensed obstacle point (capped at {CAP:g} m)')
        if sim:
            ts = np.array([_t(m) for m in sim]) - t0
            ax.plot(ts, np.minimum([m.clearance for m in sim], CAP), 'g--', lw=1,
                    label='true clearance (simulator)')
        ax.axhline(D_SAFE, color='r', ls=':', label=f'd_safe = {D_SAFE:g} m')
        ax.set_ylim(0, CAP + 0.5)
        ax.set_xlabel('t [s]')
        ax.set_ylabel('distance [m]')
        ax.set_title('shortest distance to obstacles')
        ax.legend(fontsize=8)
        save(fig, 'obstacle_distance')

    if not mpc:
        skip('solve_time', topic('mpc_status'))
    else:
        fig, ax = plt.subplots(figsize=(8, 3.5))
        ax.plot(tm, [m.solve_time_ms for m in mpc], 'b.', ms=2)
        ax.axhline(SAMPLE_TIME_MS, color='r', ls=':', label=f'sample time {SAMPLE_TIME_MS:g} ms')
        ax.set_yscale('log')
        ax.set_xlabel('t [s]')
        ax.set_ylabel('solve time [ms]')
        ax.set_title('NMPC solve time per step')
        ax.legend(fontsize=8)
        save(fig, 'solve_time')
    plot_disturbance.draw(plt, run, t0, save, skip, topic)
    return files, notes


def main(argv=None) -> int:
    from rclpy.utilities import remove_ros_args
    argv = remove_ros_args(list(sys.argv if argv is None else argv))[1:]
    ap = argparse.ArgumentParser(prog='plot_run', description=__doc__,
                                 formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument('bag', type=Path, help='bag folder or .mcap file')
    ap.add_argument('--out', type=Path, help='directory for the PNGs (default: <bag>_figures)')
    ap.add_argument('--ns', default='', help='namespace of the recorded stack, e.g. /drone1')
    args = ap.parse_args(argv)
    out = args.out or args.bag.parent / f'{args.bag.name.removesuffix(".mcap")}_figures'
    try:
        files, notes = plot(read_run(args.bag, args.ns), out)
    except (BagError, OSError) as exc:
        print(f'plot_run: error: {exc}', file=sys.stderr)
        return 1
    for note in notes:
        print(f'plot_run: note: {note}')
    print(f'figures: {", ".join(f.name for f in files)} in {out}')
    return 0


if __name__ == '__main__':
    sys.exit(main())
