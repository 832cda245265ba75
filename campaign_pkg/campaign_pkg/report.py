"""The campaign's report: one Markdown page (DIR/report.md) with its plots beside it.

Headline (success rate with its Wilson 95 % interval, outcomes), success against the wind speed
(the ``sim.disturbance`` profile's label when the campaign sweeps one; without disturbances on
the simulator, against the obstacle density of the generated worlds), the histogram of the
least true clearance, the distributions of tracking error and flight time,
the path length against the straight line and the planner's path, the NMPC solve times, and
the worst ten flights: their trajectories (top view, with the world's obstacles) and the one
command that replays each through the full ROS stack.
"""
from __future__ import annotations

import math
from collections import defaultdict
from pathlib import Path

import numpy as np

from campaign_pkg.campaign import replay_line
from campaign_pkg.campaign_file import load_flight_world
from campaign_pkg.scoring import summarise, wilson_interval, worst

WIND_KEYS = ('sim.wind_steady', 'sim.disturbance')


def _fmt(x, digits: int = 2) -> str:
    if isinstance(x, float):
        return 'nan' if math.isnan(x) else f'{x:.{digits}f}'
    return str(x)


def _wind_speed(key: str, value) -> float:
    """The steady wind speed [m/s] of a sweep value (a profile's, or the vector itself)."""
    if key == 'sim.disturbance':
        from sim_pkg.sim.disturbance_params import profile
        value = profile(value).get('wind_steady', (0.0, 0.0, 0.0))
    return float(np.linalg.norm(value))


def _tick(key: str, value) -> str:
    if key == 'sim.disturbance':
        return f'{value}\n{_wind_speed(key, value):.1f} m/s'
    if key == 'sim.wind_steady':
        return f'{_wind_speed(key, value):.1f}'
    return str(value)


def _by(records: list[dict], key: str) -> dict:
    groups = defaultdict(list)
    for r in records:
        if r.get('spec') and key in r['spec'].get('labels', {}):
            groups[r['spec']['labels'][key]].append(r)
    return dict(sorted(groups.items(), key=lambda kv: str(kv[0])))


def _rates(groups: dict) -> list[tuple]:
    """(value, successes, flights, Wilson low, high) per group."""
    rows = []
    for value, group in groups.items():
        ok = sum(r['outcome'] == 'ok' and r['scores']['success'] for r in group)
        rows.append((value, ok, len(group), *wilson_interval(ok, len(group))))
    return rows


def _group_tables(records: list[dict], plotted: str) -> list[str]:
    """Markdown tables of the success rate by every other label the campaign varies (the
    variant, the density, the disturbance profile) and by variant x profile."""
    lines = []
    for key in ('variant', 'density', *WIND_KEYS):
        groups = _by(records, key)
        if key == plotted or len(groups) < 2:
            continue
        lines += ['', f'By {key}:', '', '| value | successes | flights | Wilson 95 % |',
                  '|---|---|---|---|']
        lines += [f'| {v} | {ok} | {n} | {100 * lo:.0f} to {100 * hi:.0f} % |'
                  for v, ok, n, lo, hi in _rates(groups)]
    wind = next((k for k in WIND_KEYS if _by(records, k)), None)
    if wind and len(_by(records, 'variant')) > 1:
        lines += ['', f'By variant and {wind}:', '', '| variant | profile | successes | '
                  'flights | Wilson 95 % |', '|---|---|---|---|---|']
        for variant, group in _by(records, 'variant').items():
            lines += [f'| {variant} | {v} | {ok} | {n} | {100 * lo:.0f} to {100 * hi:.0f} % |'
                      for v, ok, n, lo, hi in _rates(_by(group, wind))]
    return lines


def _success_plot(plt, records: list[dict], out: Path) -> tuple[Path, str, str, list]:
    key = next((k for k in WIND_KEYS if _by(records, k)), 'density')
    groups = _by(records, key)
    if key in WIND_KEYS:
        groups = dict(sorted(groups.items(), key=lambda kv: _wind_speed(key, kv[0])))
    rows = _rates(groups)
    fig, ax = plt.subplots(figsize=(6, 3.5))
    if rows:
        xs = np.arange(len(rows))
        rate = np.array([r[1] / r[2] for r in rows])
        low, high = np.array([r[3] for r in rows]), np.array([r[4] for r in rows])
        yerr = np.clip([rate - low, high - rate], 0.0, None)    # rounding at 0 and 1
        ax.errorbar(xs, rate, yerr=yerr, fmt='o-', capsize=4)
        ax.set_xticks(xs, [_tick(key, r[0]) for r in rows], fontsize=8)
    label = {'sim.disturbance': 'disturbance profile (steady wind speed)',
             'sim.wind_steady': 'steady wind speed [m/s]'}.get(key,
                                                            'obstacles per world (density)')
    ax.set_xlabel(label)
    ax.set_ylabel('success rate (Wilson 95 %)')
    ax.set_ylim(-0.02, 1.02)
    ax.grid(alpha=0.3)
    path = out / 'success.png'
    fig.tight_layout()
    fig.savefig(path, dpi=90)
    plt.close(fig)
    return path, label, key, rows


def _histograms(plt, flown: list[dict], out: Path) -> Path:
    fig, axes = plt.subplots(2, 3, figsize=(11, 6.0))
    axes = axes.ravel()
    values = [('min_clearance', 'least true clearance [m]'),
              ('tracking_p95', 'tracking error p95 [m]'), ('flight_time', 'flight time [s]'),
              ('length_ratio_straight', 'path flown / straight line'),
              ('length_ratio_planned', "path flown / planner's path"),
              ('solve_ms_p95', 'NMPC solve p95 [ms]')]
    for ax, (key, label) in zip(axes, values):
        data = [r['scores'][key] for r in flown if np.isfinite(r['scores'][key])]
        ax.hist(data, bins=30, color='tab:blue', alpha=0.8)
        ax.set_xlabel(label)
        ax.grid(alpha=0.3)
    axes[0].set_ylabel('flights')
    axes[3].set_ylabel('flights')
    path = out / 'distributions.png'
    fig.tight_layout()
    fig.savefig(path, dpi=90)
    plt.close(fig)
    return path


def _trajectories(plt, bad: list[dict], out: Path) -> Path:
    shown = [r for r in bad if r['outcome'] == 'ok'][:10]
    cols = 5
    rows = max(1, math.ceil(len(shown) / cols))
    fig, axes = plt.subplots(rows, cols, figsize=(3.2 * cols, 3.0 * rows), squeeze=False)
    for ax in axes.ravel():
        ax.set_axis_off()
    for ax, r in zip(axes.ravel(), shown):
        ax.set_axis_on()
        spec = r['spec']
        try:
            pts = load_flight_world(spec).surface_points(0.5)
            ax.scatter(pts[:, 0], pts[:, 1], s=0.3, c='0.6')
        except (OSError, ValueError):
            pass
        for v, vs in zip(r['scores']['vehicles'], spec['vehicles']):
            t = np.asarray(v['trajectory'])
            ax.plot(t[:, 0], t[:, 1], lw=1.2)
            ax.plot(*vs['start'][:2], 'go', ms=4)
            ax.plot(*vs['goal'][:2], 'r*', ms=7)
        s = r['scores']
        ax.set_title(f"#{r['id']} {spec['labels'].get('world', '')}: "
                     f"{'ok' if s['success'] else 'FAIL'}, {s['min_clearance']:.2f} m",
                     fontsize=8)
        ax.set_aspect('equal')
        ax.tick_params(labelsize=6)
    path = out / 'worst.png'
    fig.tight_layout()
    fig.savefig(path, dpi=80)
    plt.close(fig)
    return path


def write_report(out: Path, records: list[dict], title: str = '') -> Path:
    """DIR/report.md and its plots; returns the page's path."""
    import matplotlib
    matplotlib.use('Agg')
    import matplotlib.pyplot as plt
    out = Path(out)
    s = summarise(records)
    flown = [r for r in records if r['outcome'] == 'ok']
    bad = worst(records, 10)
    success_png, label, key, rows = _success_plot(plt, records, out)
    dist_png = _histograms(plt, flown, out) if flown else None
    worst_png = _trajectories(plt, bad, out)
    low, high = s['wilson95']
    lines = [f'# Campaign report: {title or out.name}', '',
             f"{s['flights']} flights: **{s['successes']} succeeded "
             f"({100 * s['success_rate']:.1f} %, Wilson 95 % interval "
             f'{100 * low:.1f} to {100 * high:.1f} %)**; outcomes {s["outcomes"]}; '
             f"{s['collision_flights']} flights with a collision, {s['goal_missed']} flown "
             f'without reaching the goal.', '',
             f"Least true clearance, 5th percentile over flights: {_fmt(s['min_clearance_p5'])} m;"
             f" median tracking-error p95: {_fmt(s['tracking_p95_median'], 3)} m. Simulated "
             f"{s['sim_time']:.0f} s in {s['flight_wall_time']:.0f} s of worker wall time "
             f"({_fmt(s['sim_per_wall'], 1)}x real time per worker).", '',
             f'## Success against {label}', '', f'![success]({success_png.name})', '',
             '| value | successes | flights | Wilson 95 % |', '|---|---|---|---|']
    lines += [f"| {_tick(key, v).replace(chr(10), ' ')} | {ok} | {n} | {100 * lo:.0f} to "
              f'{100 * hi:.0f} % |' for v, ok, n, lo, hi in rows]
    lines += _group_tables(records, key)
    if dist_png is not None:
        lines += ['', '## Distributions', '', f'![distributions]({dist_png.name})']
    lines += ['', '## The worst ten flights', '', f'![worst]({worst_png.name})', '',
              '| flight | world | variant, profile | outcome | success | least clearance [m] | '
              'collisions | tracking p95 [m] | error | replay |',
              '|---|---|---|---|---|---|---|---|---|---|']
    for r in bad:
        sc = r.get('scores') or {}
        labels = (r.get('spec') or {}).get('labels', {})
        kind = ', '.join(str(labels[k]) for k in ('variant', *WIND_KEYS) if k in labels)
        lines.append(f"| {r['id']} | {labels.get('world', '')} | {kind} | {r['outcome']} | "
                     f"{sc.get('success', '')} | "
                     f"{_fmt(sc.get('min_clearance', ''))} | {sc.get('collisions', '')} | "
                     f"{_fmt(sc.get('tracking_p95', ''), 3)} | {r['error'][:80]} | "
                     f"`{replay_line(out, r['id'])}` |")
    page = out / 'report.md'
    page.write_text('\n'.join(lines) + '\n')
    return page


def publish(src: Path, dest: Path, title: str = '') -> Path:
    """A small copy of a campaign's results to commit: the report and its plots, results.csv,
    and results.jsonl with only the worst ten flights (their specs: each replays from `dest`
    with the command the report names)."""
    import json
    import shutil
    from campaign_pkg.campaign import RESULTS, TABLE, read_results
    records = read_results(Path(src))
    dest = Path(dest)
    dest.mkdir(parents=True, exist_ok=True)
    shutil.copyfile(Path(src) / TABLE, dest / TABLE)
    (dest / RESULTS).write_text(''.join(json.dumps(r) + '\n' for r in worst(records, 10)))
    return write_report(dest, records, title)
