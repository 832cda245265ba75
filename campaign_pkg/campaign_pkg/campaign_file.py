"""A campaign file (YAML) and the flight specs it stands for, without ROS.

```yaml
name: paper_density                 # names the results
seed: 7                             # campaign seed: flight i draws from default_rng((seed, i))
flights: 1000
duration: 60.0                      # simulated s per flight at most
wall_limit: 120.0                   # wall s per flight; a flight still running then is 'hung'
worlds:                             # one is drawn per flight (uniformly)
  - builtin: paper_obstacles        # a built-in world (sim_pkg/worlds)
  - map: maps/DA1.3dmap             # a Moving AI voxel map, with its voxel edge [m]
    resolution: 1.0
  - random:                         # the world generator (random_columns), a new seed per flight
      bounds: {min: [-10, -10, 0], max: [30, 25, 15]}
      count: [3, 5, 8]              # columns; one value drawn per flight (the density)
      radius: [0.5, 2.0]
      height: [4.0, 12.0]
      region: {min: [0, 0], max: [20, 15]}
      min_gap: 3.0
sampling:                           # start and goal of every vehicle, drawn per flight
  clearance: 1.5                    # [m] from every obstacle surface (>= the planner's d_safe)
  altitude: [1.5, 6.0]              # [m] z range
  min_distance: 10.0                # [m] start to goal at least
  max_distance: 25.0                # [m] and at most (default: no limit)
  separation: 3.0                   # [m] between the vehicles' starts (and goals) of a fleet
  margin: 2.0                       # [m] inside the world's bounds
fleet: [1]                          # vehicles per flight, one drawn per flight
sim: {}                             # parameter overrides of quadrotor_sim, hlt_planner and
planner: {}                         #   nmpc_controller (names of their schemas)
nmpc: {}
sweep: {nmpc.v_cruise: [1.0, 2.0]}  # optional: one value drawn per flight for each key
variants:                           # optional: one drawn per flight (weight: draws, default 1),
  - {name: surface}                 #   its overrides on top (a sensor set-up is several nodes')
  - name: lidar_no_map
    weight: 1
    sim: {sensor_model: lidar, publish_map: false}
    planner: {plan_without_map: true, map_update: rays}
    nmpc: {map_update: rays}
faults: {crash: [3], hang: [5]}     # tests only: flights made to crash or to hang
```

A parameter the schemas lack is refused before any flight (never flown without it).
A spec is a plain dict (JSON): ``flight_spec(spec)`` gives the runner's FlightSpec. Generated
worlds travel in the spec as YAML text, so any worker can fly it.
"""
from __future__ import annotations

import hashlib
import os
import tempfile
from pathlib import Path

import numpy as np
import yaml

from campaign_pkg.runner import FlightSpec, VehicleSpec
from sim_pkg.sim.worlds import load_world
from sim_pkg.sim.worlds.primitives import WorldFormatError

KEYS = {'name', 'seed', 'flights', 'duration', 'wall_limit', 'worlds', 'sampling', 'fleet', 'sim',
        'planner', 'nmpc', 'sweep', 'variants', 'faults'}
VARIANT_KEYS = {'name', 'weight', 'sim', 'planner', 'nmpc'}
SAMPLING = {'clearance': 1.5, 'altitude': [1.5, 6.0], 'min_distance': 10.0,
            'max_distance': float('inf'), 'separation': 3.0, 'margin': 2.0}
TRIES = 2000                         # rejection-sampling draws per start or goal
WORLD_TRIES = 20                     # generator seeds per flight until every column fits


class CampaignError(ValueError):
    """A campaign file that cannot be used; the message names the entry."""


def read_campaign(path: str | Path) -> dict:
    """The campaign file with its defaults, checked (CampaignError naming what is wrong)."""
    path = Path(path)
    try:
        doc = yaml.safe_load(path.read_text())
    except (OSError, yaml.YAMLError) as exc:
        raise CampaignError(f'{path}: {exc}') from None
    if not isinstance(doc, dict):
        raise CampaignError(f'{path}: expected a mapping')
    unknown = set(doc) - KEYS
    if unknown:
        raise CampaignError(f'{path}: unknown keys {sorted(unknown)} (allowed: {sorted(KEYS)})')
    c = {'name': path.stem, 'seed': 0, 'flights': 10, 'duration': 60.0, 'wall_limit': 120.0,
         'fleet': [1], 'sim': {}, 'planner': {}, 'nmpc': {}, 'sweep': {}, 'variants': [],
         'faults': {}, **doc}
    c['sampling'] = {**SAMPLING, **(doc.get('sampling') or {})}
    if not c.get('worlds'):
        raise CampaignError(f'{path}: no worlds')
    for i, w in enumerate(c['worlds']):
        if not isinstance(w, dict) or len(set(w) & {'builtin', 'map', 'random'}) != 1:
            raise CampaignError(f'{path}: worlds[{i}] needs one of builtin, map, random: {w}')
        if 'map' in w:
            w['map'] = str((path.parent / w['map']).resolve())
    for key in c['sweep']:
        if key.split('.')[0] not in ('sim', 'planner', 'nmpc') or '.' not in key:
            raise CampaignError(f'{path}: sweep key {key!r} is not sim.NAME, planner.NAME or '
                                'nmpc.NAME')
    for i, v in enumerate(c['variants']):
        if not isinstance(v, dict) or 'name' not in v or set(v) - VARIANT_KEYS \
                or not (isinstance(v.get('weight', 1), int) and v.get('weight', 1) >= 1):
            raise CampaignError(f'{path}: variants[{i}] needs a name, an integer weight >= 1 '
                                f'and only {sorted(VARIANT_KEYS)}: {v}')
    c['source'] = str(path.resolve())
    return c


def random_world_yaml(option: dict, count: int, name: str) -> str:
    """A world file of the generator (sim_pkg/worlds/README.md: random_columns), as text."""
    columns = {k: option[k] for k in ('radius', 'height', 'region')}
    columns.update(count=int(count), seed=0, min_gap=option.get('min_gap', 0.0))
    world = {'name': name, 'bounds': option['bounds'], 'random_columns': columns}
    return yaml.safe_dump({'world': world}, sort_keys=False)


def _draw_point(rng, world, s: dict, away: list, apart: float) -> np.ndarray:
    lo = np.asarray(world.bounds_min, dtype=float) + s['margin']
    hi = np.asarray(world.bounds_max, dtype=float) - s['margin']
    z_lo, z_hi = max(lo[2], s['altitude'][0]), min(hi[2], s['altitude'][1])
    for _ in range(TRIES):
        p = np.append(rng.uniform(lo[:2], hi[:2]), rng.uniform(z_lo, z_hi))
        if world.distance(p) < s['clearance']:
            continue
        if all(np.linalg.norm(p - q) >= apart for q in away):
            return np.round(p, 3)
    raise CampaignError(f'no free point {s["clearance"]} m from the obstacles of '
                        f"'{world.name}' in {TRIES} draws")


def _flight_world(c: dict, rng, index: int) -> tuple[dict, dict]:
    """(spec fields of the world, labels) of flight `index`."""
    option = c['worlds'][int(rng.integers(len(c['worlds'])))]
    if 'builtin' in option:
        return {'world': option['builtin'], 'seed': -1}, {'world': option['builtin']}
    if 'map' in option:
        return ({'world': option['map'], 'seed': -1,
                 'sim': {'world_resolution': float(option.get('resolution', 1.0))}},
                {'world': Path(option['map']).name})
    r = option['random']
    counts = r['count'] if isinstance(r['count'], list) else [r['count']]
    count = int(counts[int(rng.integers(len(counts)))])
    text = random_world_yaml(r, count, f'random_{count}')
    for _ in range(WORLD_TRIES):      # a seed whose columns do not all fit: the next seed
        fields = {'world_yaml': text, 'seed': int(rng.integers(2 ** 31))}
        try:
            load_flight_world({**fields, 'sim': {}})
        except WorldFormatError:
            continue
        return fields, {'world': f'random_{count}', 'density': count}
    raise CampaignError(f'{count} columns do not fit the region in {WORLD_TRIES} seeds')


def flight_spec_of(c: dict, index: int) -> dict:
    """Flight `index` of campaign `c`: a pure function of (campaign, index)."""
    rng = np.random.default_rng((int(c['seed']), index))
    world_fields, labels = _flight_world(c, rng, index)
    spec = {'id': index, 'duration': float(c['duration']), 'sim': dict(c['sim']),
            'planner': dict(c['planner']), 'nmpc': dict(c['nmpc']), 'fault': None,
            'labels': labels, 'world': None, 'world_yaml': None}
    sim_extra = world_fields.pop('sim', {})
    spec.update(world_fields)
    spec['sim'].update(sim_extra)
    for key, values in sorted(c['sweep'].items()):
        part, name = key.split('.', 1)
        value = values[int(rng.integers(len(values)))]
        spec[part][name] = value
        spec['labels'][key] = value
    if c.get('variants'):
        drawn = [v for v in c['variants'] for _ in range(int(v.get('weight', 1)))]
        variant = drawn[int(rng.integers(len(drawn)))]
        for part in ('sim', 'planner', 'nmpc'):
            spec[part].update(variant.get(part) or {})
        spec['labels']['variant'] = variant['name']
    for fault, ids in c['faults'].items():
        if index in ids:
            spec['fault'] = fault
    world = load_flight_world(spec)
    s = c['sampling']
    n = int(c['fleet'][int(rng.integers(len(c['fleet'])))])
    starts, goals = [], []
    for _ in range(n):
        starts.append(_draw_point(rng, world, s, starts, s['separation']))
    for k in range(n):
        goal = None
        for _ in range(TRIES):
            goal = _draw_point(rng, world, s, goals, s['separation'])
            if s['min_distance'] <= np.linalg.norm(goal - starts[k]) <= s['max_distance']:
                break
        else:
            raise CampaignError(f"no goal {s['min_distance']} to {s['max_distance']} m from the "
                                f'start in {TRIES} draws')
        goals.append(goal)
    names = [''] if n == 1 else [f'drone{k + 1}' for k in range(n)]
    spec['vehicles'] = [{'name': m, 'start': a.tolist(), 'goal': b.tolist()}
                        for m, a, b in zip(names, starts, goals)]
    spec['labels']['vehicles'] = n
    return spec


def world_path(spec: dict) -> str:
    """The world a spec names; generated text goes to a file named by its hash (a worker's
    temporary folder), so the simulator's loader and the demo read it like any world file."""
    if spec.get('world_yaml') is None:
        return spec['world']
    text = spec['world_yaml']
    folder = Path(tempfile.gettempdir()) / 'campaign_worlds'
    folder.mkdir(exist_ok=True)
    path = folder / f'{hashlib.sha1(text.encode()).hexdigest()[:16]}.yaml'
    if not path.exists():
        partial = path.with_suffix(f'.{os.getpid()}.part')
        partial.write_text(text)
        partial.replace(path)           # atomic: parallel workers never read half a file
    return str(path)


def load_flight_world(spec: dict):
    return load_world(world_path(spec), resolution=spec['sim'].get('world_resolution', 1.0),
                      seed=spec['seed'] if spec['seed'] >= 0 else None)


def flight_spec(spec: dict) -> FlightSpec:
    """The runner's FlightSpec of a spec dict."""
    vehicles = tuple(VehicleSpec(v['name'], tuple(v['start']), tuple(v['goal']),
                                 float(v.get('yaw', 0.0))) for v in spec['vehicles'])
    return FlightSpec(world_path(spec), vehicles, seed=int(spec['seed']),
                      duration=float(spec['duration']), sim=dict(spec['sim']),
                      planner=dict(spec['planner']), nmpc=dict(spec['nmpc']))
