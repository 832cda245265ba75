"""Closed-loop speed of the lockstep stack: goal -> goal reached, wall vs simulated time.

Flies the demo (``tools/demo.py``: simulator, planner, NMPC and recorder as separate processes,
lockstep, compiled NMPC, recording on) `--runs` times per world and reads the recorded bag, not
the demo's own summary (its "wall / sim" includes the start-up and the paused start):

- **window**: from the first step the NMPC flies the path (the first ``mpc_status`` that is not
  NO_REFERENCE / STALE_INPUT) to the first GOAL_REACHED; simulated time from the stamps, wall
  time from the DDS source timestamps the bag keeps as publish times (one machine, one clock);
  ``speed = simulated / wall`` (10 = ten times faster than real time);
- **critical path per step** (median over the window, ms): a lockstep step is a chain of two
  hops, each one DDS hop + the receiving node's callbacks + its work + its publications:
  ``sim``: rotor_thrusts k (NMPC) -> sim_status k+1 (simulator: command callback, Eq. (5)
  step, packing, /clock, obstacles, odom, sim_status); ``control``: sim_status k ->
  rotor_thrusts k (the NMPC, which flies by the planner's ack of step k-1, docs/lockstep.md),
  of which the solve is MpcStatus's ``solve_time_ms`` (the rest is its inputs, conversions,
  the hop and publishing). Beside it, off the critical path: ``planner``: sim_status k ->
  step_ack k, and ``after ack``: step_ack k -> rotor_thrusts k (the NMPC hop when it waited
  for ack k, before issue 19; negative when the command goes out before the ack);
- **CPU per step** (``--profile``): CPU seconds of each process over the flight (from
  /proc/<pid>/stat) and, with py-spy installed (``pip install py-spy``), where each process
  spends it (sampled stacks, grouped into categories), in ms per step.

Each run's figures and the medians over the runs are printed, and written as JSON with
``--json``. The machine is usually shared: run an A/B comparison with alternating runs
(``--runs 3`` per world is what the README reports) and read the load average printed with it.

    python tools/benchmark_closed_loop.py                         # paper_obstacles and forest
    python tools/benchmark_closed_loop.py --worlds forest --runs 1 --profile
"""
from __future__ import annotations

import argparse
import json
import os
import shutil
import statistics
import subprocess
import sys
import tempfile
import threading
import time
from collections import Counter, defaultdict
from pathlib import Path

REPO = Path(__file__).resolve().parent.parent
NODES = ('quadrotor_sim', 'hlt_planner', 'nmpc_controller', 'bag_record')
DURATION = {'paper_obstacles': 60.0, 'forest': 120.0, 'city': 120.0}
CLK_TCK = os.sysconf('SC_CLK_TCK')
# py-spy stack categories: the first pattern found, innermost frame first, names the sample
CATEGORIES = (
    ('NMPC solve', ('control_loop.py', 'nmpc.py', 'sqp_step.py', 'hpipm_qp.py', 'tracking.py',
                    'reference.py', 'bezier.py')),
    ('planner (Replanner, sync)', ('replanner.py', 'lockstep.py', 'occupancy', 'planner.py',
                                   'line_of_sight.py')),
    ('sim physics + sensor', ('simulator.py', 'quadrotor_model.py', 'worlds/', 'failsafe.py',
                              'command_gate.py')),
    ('recorder write', ('writer.py', 'mcap/', 'steps.py', 'zstandard')),
    ('msg packing/unpacking', ('point_cloud.py', 'odometry.py', 'path_msg.py', 'frames.py',
                               '_msg.py', '/msg/_', 'path_cdr.py')),
    ('DDS publish / take', ('publish (', 'serialize', 'take', '_take', 'handle')),
    ('logging', ('logging', 'rcutils')),
    ('executor (wait set, dispatch)', ('executors.py', 'task.py', 'timer.py', 'qos_event',
                                       'waitable', 'guard_condition')),
)


def _stamp(msg) -> int:
    return msg.header.stamp.sec * 1_000_000_000 + msg.header.stamp.nanosec


def read_bag(bag: Path) -> dict:
    """Per topic, {step stamp ns: (first publish time ns, message)} of the per-step topics."""
    from rclpy.serialization import deserialize_message
    from sim_pkg.bag.reader import BagReader
    from sim_pkg.bag.ros import import_message_type
    wanted = ('/sim_status', '/planner_status', '/rotor_thrusts', '/mpc_status')
    out = {t: {} for t in wanted}
    with BagReader(bag) as reader:
        types = {t.name: import_message_type(t.type) for t in reader.topics() if t.name in out}
        for m in reader.messages(sorted(types)):
            msg = deserialize_message(m.data, types[m.topic])
            if m.topic == '/planner_status' and not msg.step_ack:
                continue
            out[m.topic].setdefault(_stamp(msg), (m.publish_time, msg))
    return out


def analyse(bag: Path) -> dict:
    """The window's wall and simulated time and the per-step critical path (module doc)."""
    from msgs_pkg.msg import MpcStatus
    d = read_bag(bag)
    mpc = d['/mpc_status']
    steps = sorted(mpc)
    idle = (MpcStatus.NO_REFERENCE, MpcStatus.STALE_INPUT)
    start = next(k for k in steps if mpc[k][1].status not in idle)
    end = next(k for k in steps if k >= start and mpc[k][1].status == MpcStatus.GOAL_REACHED)
    wall = (mpc[end][0] - mpc[start][0]) * 1e-9
    sim = (end - start) * 1e-9
    window = [k for k in steps if start <= k < end]
    status, ack, cmd = d['/sim_status'], d['/planner_status'], d['/rotor_thrusts']
    seg = defaultdict(list)
    dt = window[1] - window[0]
    for k in window:
        nxt = k + dt
        if k in cmd and nxt in status:
            seg['sim'].append(status[nxt][0] - cmd[k][0])
        if k in status and k in ack:
            seg['planner'].append(ack[k][0] - status[k][0])
        if k in ack and k in cmd:
            seg['nmpc'].append(cmd[k][0] - ack[k][0])
        if k in status and k in cmd:
            seg['control'].append(cmd[k][0] - status[k][0])
        if k in status and nxt in status:
            seg['step'].append(status[nxt][0] - status[k][0])
        seg['solve'].append(mpc[k][1].solve_time_ms * 1e6)
    per_step = {name: statistics.median(v) * 1e-6 for name, v in seg.items() if v}
    mean_step = {name: statistics.fmean(v) * 1e-6 for name, v in seg.items() if v}
    return {'steps': len(window), 'wall_s': wall, 'sim_s': sim, 'speed': sim / wall,
            'median_ms': per_step, 'mean_ms': mean_step}


# --------------------------------------------------------------------------------- profiling
def _children(pid: int) -> dict[str, int]:
    """The node processes the demo started: {node name: pid}."""
    found = {}
    for entry in Path('/proc').iterdir():
        if not entry.name.isdigit():
            continue
        try:
            stat = (entry / 'stat').read_text()
            ppid = int(stat.rsplit(')', 1)[1].split()[1])
            cmd = (entry / 'cmdline').read_bytes().split(b'\0')
        except (OSError, IndexError, ValueError):
            continue
        if ppid != pid:
            continue
        for name in NODES:
            if any(part.endswith(name.encode()) for part in cmd[:2]):
                found[name] = int(entry.name)
    return found


def cpu_s(pid: int) -> float:
    """CPU seconds (user + system) process `pid` has used; NaN once it is gone."""
    try:
        fields = Path(f'/proc/{pid}/stat').read_text().rsplit(')', 1)[1].split()
    except OSError:
        return float('nan')
    return (int(fields[11]) + int(fields[12])) / CLK_TCK


def _category(stack: str) -> str:
    frames = stack.split(';')[::-1]          # innermost first
    for frame in frames:
        for name, patterns in CATEGORIES:
            if any(p in frame for p in patterns):
                return name
    return 'other Python / native'


def _read_pyspy(path: Path, rate: int) -> dict[str, float]:
    """{category: CPU seconds} of a py-spy raw (collapsed) profile."""
    out: Counter = Counter()
    if not path.exists():
        return {}
    for line in path.read_text().splitlines():
        stack, _, count = line.rpartition(' ')
        if stack and count.isdigit():
            out[_category(stack)] += int(count) / rate
    return dict(out)


class Profiler:
    """Attaches to the node processes once the flight runs: their CPU time (/proc, sampled
    until the simulator, stopped first, exits) and py-spy's stacks."""

    def __init__(self, demo_pid: int, folder: Path, rate: int = 200) -> None:
        self.rate, self.folder = rate, folder
        self.pids = _children(demo_pid)
        self.cpu0 = {n: cpu_s(p) for n, p in self.pids.items()}
        self.cpu = dict(self.cpu0)
        self.t0 = self.t1 = time.monotonic()
        self.spies = {}
        pyspy = Path(sys.executable).parent / 'py-spy'   # the venv's, else one on PATH
        pyspy = pyspy if pyspy.exists() else Path(shutil.which('py-spy') or pyspy)
        if pyspy.exists():
            for name, pid in self.pids.items():
                out = folder / f'{name}.txt'
                self.spies[name] = (out, subprocess.Popen(
                    [str(pyspy), 'record', '--pid', str(pid), '--rate', str(rate), '--gil',
                     '--nonblocking', '--format', 'raw', '--output', str(out)],
                    stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL))
        self._thread = threading.Thread(target=self._sample, daemon=True)
        self._thread.start()

    def _sample(self) -> None:
        sim = self.pids.get('quadrotor_sim')
        while sim is not None:
            now = {n: cpu_s(p) for n, p in self.pids.items()}
            if now['quadrotor_sim'] != now['quadrotor_sim']:     # NaN: the simulator exited
                return
            self.cpu, self.t1 = now, time.monotonic()
            time.sleep(0.02)

    def stop(self) -> dict:
        self._thread.join()
        cats = {}
        for name, (out, proc) in self.spies.items():
            try:
                proc.wait(30)
            except subprocess.TimeoutExpired:
                proc.kill()
            cats[name] = _read_pyspy(out, self.rate)
        return {'cpu_s': {n: self.cpu[n] - self.cpu0[n] for n in self.pids},
                'wall_s': self.t1 - self.t0, 'categories': cats}


def fly(world: str, folder: Path, profile: bool) -> dict:
    """One demo flight of `world` into `folder`; its analysis (and profile)."""
    bag = folder / 'bag'
    cmd = [sys.executable, str(REPO / 'tools' / 'demo.py'), '--no-figures', '--world', world,
           '--duration', str(DURATION.get(world, 120.0)), '--out', str(bag)]
    demo = subprocess.Popen(cmd, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True,
                            bufsize=1)
    lines, prof = [], None
    for line in demo.stdout:
        lines.append(line)
        if profile and prof is None and line.startswith('  t='):   # flying: unpaused
            prof = Profiler(demo.pid, folder)
    code = demo.wait()
    if code != 0:
        raise RuntimeError(f'demo failed ({code}):\n' + ''.join(lines[-40:]))
    out = analyse(bag)
    if prof is not None:
        out['profile'] = prof.stop()
    return out


def _table(rows: list[tuple], head: tuple) -> str:
    text = ['| ' + ' | '.join(head) + ' |', '|' + '---|' * len(head)]
    text += ['| ' + ' | '.join(str(c) for c in r) + ' |' for r in rows]
    return '\n'.join(text)


def report(results: dict) -> str:
    """Markdown: goal -> reached per world (median of the runs) and the per-step budget."""
    lines = []
    rows = []
    for world, runs in results.items():
        med = {k: statistics.median(r[k] for r in runs) for k in ('wall_s', 'sim_s', 'speed')}
        rows.append((world, len(runs), runs[0]['steps'], f"{med['sim_s']:.2f}",
                     f"{med['wall_s']:.2f}", f"{med['speed']:.2f}x",
                     ' / '.join(f"{r['speed']:.2f}" for r in runs)))
    lines.append(_table(rows, ('world', 'runs', 'steps', 'sim s', 'wall s (median)',
                               'sim / wall (median)', 'per run')))
    lines.append('')
    seg_rows = []
    names = ('step', 'sim', 'control', 'solve', 'planner', 'nmpc')
    for world, runs in results.items():
        for stat in ('mean_ms', 'median_ms'):
            seg_rows.append((world, stat.split('_')[0], *(
                f"{statistics.median(r[stat].get(n, float('nan')) for r in runs):.2f}"
                for n in names)))
    lines.append('critical path per step, ms (median over the runs of the mean / median over '
                 'the steps; the means of sim and control add up to the step): sim = '
                 'rotor_thrusts k -> sim_status k+1, control = sim_status k -> rotor_thrusts k, '
                 'of which NMPC solve; beside it: planner = sim_status k -> step_ack k, after '
                 'ack = step_ack k -> rotor_thrusts k')
    lines.append(_table(seg_rows, ('world', 'over steps', 'step', 'sim', 'control',
                                   'NMPC solve', 'planner', 'after ack')))
    for world, runs in results.items():
        profs = [r['profile'] for r in runs if 'profile' in r]
        if not profs:
            continue
        p, steps = profs[0], runs[0]['steps']
        per = max(1, round(p['wall_s'] / (runs[0]['wall_s'] / steps)))   # steps in the window
        lines.append('')
        lines.append(f'{world}: CPU per step over {per} steps (ms): /proc total per process, '
                     'split by the py-spy samples that hold the GIL (first run)')
        cats = [name for name, _p in CATEGORIES] + ['other Python / native']
        rows = []
        for name in NODES:
            if name not in p['cpu_s']:
                continue
            c = p['categories'].get(name, {})
            total = 1e3 * p['cpu_s'][name] / per
            share = sum(c.values()) or 1.0         # samples holding the GIL, scaled to CPU
            rows.append((name, f'{total:.2f}', *(f'{total * c.get(k, 0.0) / share:.2f}'
                                                 for k in cats)))
        rows.append(('all', f"{sum(1e3 * v / per for v in p['cpu_s'].values()):.2f}",
                     *([''] * len(cats))))
        lines.append(_table(rows, ('process', 'CPU total', *cats)))
    return '\n'.join(lines)


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__,
                                 formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument('--worlds', nargs='+', default=['paper_obstacles', 'forest'])
    ap.add_argument('--runs', type=int, default=3)
    ap.add_argument('--profile', action='store_true',
                    help='CPU per process and py-spy categories (the first run of each world)')
    ap.add_argument('--json', type=Path, help='write every run to this file')
    ap.add_argument('--keep', type=Path, help='keep bags and profiles in this folder')
    args = ap.parse_args()
    os.environ.setdefault('ROS_AUTOMATIC_DISCOVERY_RANGE', 'LOCALHOST')
    results: dict[str, list] = {w: [] for w in args.worlds}
    base = args.keep or Path(tempfile.mkdtemp(prefix='closed_loop_'))
    print(f'load average before: {os.getloadavg()}', flush=True)
    for i in range(args.runs):
        for world in args.worlds:      # worlds alternate: a load change hits both
            folder = base / f'{world}_{i}'
            folder.mkdir(parents=True, exist_ok=True)
            r = fly(world, folder, args.profile and i == 0)
            results[world].append(r)
            print(f"{world} run {i + 1}: {r['steps']} steps, sim {r['sim_s']:.2f} s, wall "
                  f"{r['wall_s']:.2f} s: {r['speed']:.2f}x real time; per step (median ms) "
                  + ', '.join(f'{k} {v:.2f}' for k, v in r['median_ms'].items())
                  + f'; load {os.getloadavg()[0]:.2f}', flush=True)
    print()
    print(report(results))
    print(f'\nload average after: {os.getloadavg()}')
    if args.json:
        args.json.write_text(json.dumps(results, indent=1))
    return 0


if __name__ == '__main__':
    sys.exit(main())
