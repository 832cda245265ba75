"""`campaign`: many seeded headless flights on Ray, scored, streamed to a results file, reported.

    campaign run FILE --out DIR [--address ADDR] [--workers N]   fly (or resume) a campaign
    campaign report DIR                                         report.md and plots of DIR
    campaign replay DIR ID [--dry-run]                          one flight through the ROS stack

``run``: ``ray.init()`` on this machine (all cores, or ``--workers N``), or ``--address`` for a
running cluster (``ray start --head`` / ``ray up``). One flight per Ray task (no retries: a
flight is a pure function of its spec, so a retry would only repeat a failure), at most one
per CPU in flight, each with the campaign's ``wall_limit`` counted from when it started on its
worker (a small Ray actor takes the starts; a worker's start-up and the queue do not count): a
task still running then is cancelled (its worker killed) and recorded as 'hung' (one never
started within ``START_GRACE`` s more too); a task whose worker died is 'crashed', a
task that raised is 'failed' (with the error); the campaign goes on. Every result is appended to
DIR/results.jsonl (the spec, the outcome, the scores) and DIR/results.csv (the scores, flat) as
it finishes, so an interrupted campaign resumes where it stopped (flights already in
results.jsonl are not flown again). A progress line (done, failures, rate, ETA) on stderr.
"""
from __future__ import annotations

import argparse
import csv
import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path
from typing import Callable, Optional

from campaign_pkg.campaign_file import (CampaignError, flight_spec, flight_spec_of,
                                        read_campaign, world_path)
from campaign_pkg.runner import FlightRunner
from campaign_pkg.scoring import score_flight

RESULTS, TABLE = 'results.jsonl', 'results.csv'
START_GRACE = 300.0     # wall s a submitted flight may take to start before it counts as hung
COLUMNS = ('id', 'outcome', 'world', 'density', 'vehicles', 'success', 'goal_reached',
           'collisions', 'min_clearance', 'tracking_p50', 'tracking_p95', 'tracking_max',
           'flight_time', 'length_ratio_straight', 'length_ratio_planned', 'planning_ms_max',
           'solve_ms_p95', 'solve_ms_max', 'slack_steps', 'failsafe_steps', 'odom_jump_steps',
           'steps', 'sim_time', 'wall_time', 'error')


def fly_spec(spec: dict) -> dict:
    """One flight of a spec: its scores. ``fault`` (tests only) makes it crash (the worker
    process exits), hang (never returns) or fail (raises) instead."""
    fault = spec.get('fault')
    if fault == 'crash':
        os._exit(3)
    if fault == 'hang':
        while True:
            time.sleep(1.0)
    if fault == 'fail':
        raise RuntimeError('made to fail (campaign fault injection)')
    runner = FlightRunner(flight_spec(spec))
    runner.run()
    return score_flight(runner)


def _flown_task(spec: dict, starts) -> dict:
    """The Ray task: say it started (``Starts``), then fly the spec."""
    starts.mark.remote(spec['id'])
    return fly_spec(spec)


class Starts:
    """A Ray actor: the ids of the flights whose task has started on a worker."""

    def __init__(self) -> None:
        self.started: list[int] = []

    def mark(self, index: int) -> None:
        self.started.append(index)

    def take(self) -> list[int]:
        """The ids marked since the last call."""
        out, self.started = self.started, []
        return out


def read_results(out: Path) -> list[dict]:
    """The records of DIR/results.jsonl (a last line cut by an interruption is dropped)."""
    path = out / RESULTS
    if not path.exists():
        return []
    records = []
    for line in path.read_text().splitlines():
        try:
            records.append(json.loads(line))
        except json.JSONDecodeError:
            continue
    return records


class ResultFile:
    """Appends records to results.jsonl and results.csv, flushed as each flight finishes."""

    def __init__(self, out: Path) -> None:
        """Opens the files for appending; the table is written anew from results.jsonl (the
        record of truth: a resumed campaign's table holds each flight once)."""
        out.mkdir(parents=True, exist_ok=True)
        earlier = read_results(out)
        with open(out / RESULTS, 'w') as f:       # drops a line cut by an interruption
            f.writelines(json.dumps(r, allow_nan=True) + '\n' for r in earlier)
        self.jsonl = open(out / RESULTS, 'a')
        self.table = open(out / TABLE, 'w', newline='')
        self.writer = csv.DictWriter(self.table, COLUMNS, extrasaction='ignore')
        self.writer.writeheader()
        for r in earlier:
            self._row(r)
        self.table.flush()

    def write(self, record: dict) -> None:
        self.jsonl.write(json.dumps(record, allow_nan=True) + '\n')
        self.jsonl.flush()
        self._row(record)
        self.table.flush()

    def _row(self, record: dict) -> None:
        labels = record['spec'].get('labels', {}) if record.get('spec') else {}
        self.writer.writerow({'id': record['id'], 'outcome': record['outcome'],
                              'error': record['error'], **labels,
                              **{k: v for k, v in (record.get('scores') or {}).items()
                                 if k != 'vehicles'}})

    def close(self) -> None:
        self.jsonl.close()
        self.table.close()


def record(spec: Optional[dict], index: int, outcome: str, error: str = '',
           scores: Optional[dict] = None) -> dict:
    return {'id': index, 'outcome': outcome, 'error': error, 'spec': spec, 'scores': scores}


class Progress:
    """The progress line: flights done of all, failures, rate, ETA (every `period` s)."""

    def __init__(self, total: int, already: int, stream=sys.stderr, period: float = 1.0):
        self.total, self.already, self.stream, self.period = total, already, stream, period
        self.done = self.failures = 0
        self.t0 = self.shown = time.monotonic()

    def count(self, outcome: str) -> None:
        self.done += 1
        self.failures += outcome != 'ok'

    def show(self, force: bool = False) -> None:
        now = time.monotonic()
        if not force and now - self.shown < self.period:
            return
        self.shown = now
        rate = self.done / max(now - self.t0, 1e-9)
        left = self.total - self.already - self.done
        eta = f'{left / rate:.0f} s' if rate > 0 else '?'
        self.stream.write(f'\r{self.already + self.done}/{self.total} flights, '
                          f'{self.failures} not flown, {rate:.2f} flights/s, ETA {eta}   ')
        self.stream.flush()


def run_campaign(c: dict, out: Path, address: Optional[str] = None,
                 workers: Optional[int] = None, stream=sys.stderr,
                 stop: Callable[[], bool] = lambda: False) -> list[dict]:
    """Fly campaign `c` into `out` (module docstring); returns every record of `out`."""
    import ray
    out.mkdir(parents=True, exist_ok=True)
    (out / 'campaign.json').write_text(json.dumps(c, indent=1))
    done = {r['id'] for r in read_results(out)}
    todo = [i for i in range(int(c['flights'])) if i not in done]
    progress = Progress(int(c['flights']), len(done), stream)
    if not todo:
        return read_results(out)
    results = ResultFile(out)
    fly = ray.remote(max_retries=0)(_flown_task)
    if address:
        ray.init(address=address, log_to_driver=False)
    else:
        ray.init(num_cpus=workers, include_dashboard=False, log_to_driver=False)
    try:
        capacity = max(1, int(ray.cluster_resources().get('CPU', 1)))
        starts = ray.remote(num_cpus=0)(Starts).remote()
        started: dict = {}                           # flight id -> when its start was seen
        running: dict = {}                           # ObjectRef -> (spec, submitted)
        while (todo or running) and not stop():
            while todo and len(running) < capacity:
                index = todo.pop(0)
                try:
                    spec = flight_spec_of(c, index)
                    flown = flight_spec(spec)         # a bad override: refused here
                    flown.sim_parameters(), flown.nmpc_parameters()
                    [flown.planner_parameters(v) for v in flown.vehicles]
                except (CampaignError, ValueError) as exc:
                    results.write(record(None, index, 'failed', f'spec: {exc}'))
                    progress.count('failed')
                    continue
                running[fly.remote(spec, starts)] = (spec, time.monotonic())
            ready, _ = ray.wait(list(running), num_returns=1, timeout=0.2)
            for ref in ready:
                spec, _t = running.pop(ref)
                done_record = _collect(ray, ref, spec)
                results.write(done_record)
                progress.count(done_record['outcome'])
            now = time.monotonic()
            for index in ray.get(starts.take.remote()):
                started.setdefault(index, now)
            limit = float(c['wall_limit'])
            for ref, (spec, submitted) in list(running.items()):
                began = started.get(spec['id'])
                if (now - began > limit) if began is not None \
                        else (now - submitted > limit + START_GRACE):
                    ray.cancel(ref, force=True)
                    del running[ref]
                    results.write(record(spec, spec['id'], 'hung', (
                        f'no result within wall_limit {limit} s of its start' if began is not None
                        else f'not started within {limit + START_GRACE} s')))
                    progress.count('hung')
            progress.show()
        progress.show(force=True)
        stream.write('\n')
    finally:
        results.close()
        ray.shutdown()
    return read_results(out)


def _collect(ray, ref, spec: dict) -> dict:
    """The record of a finished task: ok, failed (raised) or crashed (its worker died)."""
    try:
        scores = ray.get(ref)
        return record(spec, spec['id'], 'ok', '', scores)
    except ray.exceptions.RayTaskError as exc:
        cause = exc.cause if getattr(exc, 'cause', None) is not None else exc
        return record(spec, spec['id'], 'failed', f'{type(cause).__name__}: {cause}'[:2000])
    except ray.exceptions.RayError as exc:          # WorkerCrashedError, NodeDiedError, OOM
        return record(spec, spec['id'], 'crashed', f'{type(exc).__name__}: {exc}'[:2000])


# --- replay through the ROS stack ------------------------------------------------------------
def demo_command(spec: dict, out: Path, repo: Path) -> list[str]:
    """tools/demo.py flying `spec` through the full ROS stack (lockstep, recorded), so the bag
    holds the same flight as the runner's (the equivalence tests check it)."""
    cmd = [sys.executable, str(repo / 'tools' / 'demo.py'), '--no-figures', '--world',
           _replay_world(spec, out), '--set', f"quadrotor_sim.seed={int(spec['seed'])}",
           '--duration', str(spec['duration']), '--out',
           str(out / 'replays' / f"flight_{spec['id']}")]
    vehicles = spec['vehicles']
    if len(vehicles) == 1 and not vehicles[0]['name']:
        start = [float(c) for c in vehicles[0]['start']]
        cmd += ['--set', 'quadrotor_sim.start_from_world=false',
                '--set', f'quadrotor_sim.initial_position={json.dumps(start)}',
                '--set', f"quadrotor_sim.initial_yaw={float(vehicles[0].get('yaw', 0.0))}",
                '--goal', *map(str, vehicles[0]['goal'])]
    else:
        import yaml
        fleet = out / 'replays' / f"flight_{spec['id']}_fleet.yaml"
        fleet.parent.mkdir(parents=True, exist_ok=True)
        fleet.write_text(yaml.safe_dump({'vehicles': vehicles}))
        sim = flight_spec(spec).sim_parameters()
        cmd += ['--fleet', str(fleet), '--lookahead', str(sim.vehicle_lookahead),
                '--cloud-rate', str(sim.obstacles_rate)]
    for node, part in (('quadrotor_sim', 'sim'), ('hlt_planner', 'planner'),
                       ('nmpc_controller', 'nmpc')):
        for name, value in sorted(spec[part].items()):
            cmd += ['--set', f'{node}.{name}={json.dumps(_one_type(value))}']
    return cmd


def _one_type(value):
    """A list of numbers with a float among them as floats: a ROS parameter array has one
    type (``[2.0, 0, 1.5]`` is refused by rcl), the schema reads either."""
    if isinstance(value, (list, tuple)) and any(isinstance(v, float) for v in value) \
            and all(isinstance(v, (int, float)) and not isinstance(v, bool) for v in value):
        return [float(v) for v in value]
    return value


def _replay_world(spec: dict, out: Path) -> str:
    if spec.get('world_yaml') is None:
        return spec['world']
    path = out / 'worlds' / Path(world_path(spec)).name
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text(spec['world_yaml'])
    return str(path)


def replay_line(out: Path, index: int) -> str:
    """The one command that replays flight `index` of `out` through the ROS stack (after
    ``source tools/bootstrap.sh``; ``ros2 run campaign_pkg campaign`` is the same program)."""
    return f'python -m campaign_pkg.campaign replay {out} {index}'


def _repo() -> Path:
    for base in (os.environ.get('QB_ROOT'), os.getcwd()):
        if base and (Path(base) / 'tools' / 'demo.py').is_file():
            return Path(base)
    raise FileNotFoundError('tools/demo.py not found: run from the repository or source '
                            'tools/bootstrap.sh (QB_ROOT)')


def _interrupt(_signum, _frame) -> None:
    raise KeyboardInterrupt


def main(argv: Optional[list] = None) -> int:
    """The console entry. Ctrl-C and SIGTERM end a run cleanly (the results written so far
    flushed, Ray shut down), also where a shell started us with SIGINT ignored (background)."""
    signal.signal(signal.SIGINT, _interrupt)
    signal.signal(signal.SIGTERM, _interrupt)
    try:
        return _main(argv)
    except KeyboardInterrupt:
        print('\ninterrupted: the same command resumes the campaign', file=sys.stderr)
        return 130


def _main(argv: Optional[list]) -> int:
    ap = argparse.ArgumentParser(prog='campaign', description=__doc__,
                                 formatter_class=argparse.RawDescriptionHelpFormatter)
    sub = ap.add_subparsers(dest='command', required=True)
    run = sub.add_parser('run', help='fly (or resume) a campaign')
    run.add_argument('file', type=Path)
    run.add_argument('--out', type=Path, required=True)
    run.add_argument('--address', help='a running Ray cluster (default: a local one)')
    run.add_argument('--workers', type=int, help='local: this many CPUs (default: all)')
    run.add_argument('--no-report', action='store_true')
    rep = sub.add_parser('report', help='report.md and plots of a results folder')
    rep.add_argument('out', type=Path)
    rep.add_argument('--publish', type=Path, metavar='DEST',
                     help='a small copy to commit: the report, results.csv, the worst flights')
    rep.add_argument('--title', default='', help='the report page title')
    play = sub.add_parser('replay', help='one flight through the full ROS stack, recorded')
    play.add_argument('out', type=Path)
    play.add_argument('id', type=int)
    play.add_argument('--dry-run', action='store_true', help='print the command only')
    args = ap.parse_args(argv)
    if args.command == 'run':
        try:
            c = read_campaign(args.file)
        except CampaignError as exc:
            print(f'error: {exc}', file=sys.stderr)
            return 2
        records = run_campaign(c, args.out, args.address, args.workers)
        if not args.no_report:
            from campaign_pkg.report import write_report
            print(f'report: {write_report(args.out, records)}')
        return 0
    if args.command == 'report':
        from campaign_pkg.report import publish, write_report
        page = (publish(args.out, args.publish, args.title) if args.publish
                else write_report(args.out, read_results(args.out), args.title))
        print(f'report: {page}')
        return 0
    spec = next((r['spec'] for r in read_results(args.out) if r['id'] == args.id), None)
    if spec is None:
        print(f'error: flight {args.id} is not in {args.out / RESULTS}', file=sys.stderr)
        return 2
    cmd = demo_command(spec, args.out.resolve(), _repo())
    print(' '.join(cmd), flush=True)
    return 0 if args.dry_run else subprocess.call(cmd)


if __name__ == '__main__':
    sys.exit(main())
