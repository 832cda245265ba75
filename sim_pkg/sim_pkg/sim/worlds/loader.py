"""Loading worlds: built-in names, ``.yaml`` world files (primitives and seeded random columns)
and Moving AI ``.3dmap`` voxel maps. Formats: ``sim_pkg/worlds/README.md``.
"""
from __future__ import annotations

import math
from pathlib import Path
from typing import Any

import numpy as np
import yaml

from sim_pkg.sim.worlds.primitives import Box, Cylinder, Sphere, WorldFormatError, _positive
from sim_pkg.sim.worlds.voxel_set import VoxelSet
from sim_pkg.sim.worlds.world import Obstacle, World


def _builtin_dir() -> Path:
    """Installed ``share/sim_pkg/worlds`` if the package is installed, else the source tree.

    ament_index raises OSError when no ROS workspace is sourced (AMENT_PREFIX_PATH unset).
    """
    source = Path(__file__).resolve().parents[3] / 'worlds'
    try:
        from ament_index_python.packages import PackageNotFoundError, get_package_share_directory
    except ImportError:
        return source
    try:
        share = Path(get_package_share_directory('sim_pkg')) / 'worlds'
    except (PackageNotFoundError, OSError):
        return source
    return share if share.is_dir() else source


def builtin_world_names() -> list[str]:
    """Names accepted by ``load_world`` besides paths, e.g. ['city', 'empty', ...]."""
    return sorted(p.stem for p in _builtin_dir().glob('*.yaml'))


def load_world(name_or_path: str | Path, *, resolution: float = 1.0,
               seed: int | None = None) -> World:
    """Load a built-in world by name, or a ``.yaml`` world file, or a ``.3dmap`` voxel map.

    ``resolution`` (m per voxel) applies to ``.3dmap`` only; ``seed``, if given, replaces the
    file's seed of random generators so runs can be varied yet stay reproducible.
    """
    path = Path(name_or_path)
    if path.suffix == '.3dmap':
        return _load_3dmap(path, resolution)
    if path.suffix not in ('.yaml', '.yml') and len(path.parts) == 1:
        path = _builtin_dir() / f'{name_or_path}.yaml'
        if not path.is_file():
            raise FileNotFoundError(f'no built-in world {str(name_or_path)!r}; '
                                    f'built-ins: {builtin_world_names()}')
    return _load_yaml(path, seed)


class _Source:
    """Names the file being parsed in error messages."""

    def __init__(self, path: Path) -> None:
        self.path = path

    def fail(self, where: str, message: str) -> WorldFormatError:
        return WorldFormatError(f'{self.path}: {where}: {message}')

    def mapping(self, where: str, value: Any, required: tuple[str, ...],
                optional: tuple[str, ...] = ()) -> dict[str, Any]:
        if not isinstance(value, dict):
            raise self.fail(where, f'expected a mapping, got {value!r}')
        for key in value:
            if key not in required and key not in optional:
                allowed = ', '.join(required + optional)
                raise self.fail(where, f'unknown key {key!r} (allowed: {allowed})')
        for key in required:
            if key not in value:
                raise self.fail(where, f'missing key {key!r}')
        return value

    def numbers(self, where: str, value: Any, n: int) -> tuple[float, ...]:
        items = [value] if n == 1 else value
        if not isinstance(items, list) or len(items) != n or not all(
                isinstance(v, (int, float)) and not isinstance(v, bool) and math.isfinite(v)
                for v in items):
            what = 'a finite number' if n == 1 else f'a list of {n} finite numbers'
            raise self.fail(where, f'expected {what}, got {value!r}')
        return tuple(float(v) for v in items)

    def number(self, where: str, value: Any) -> float:
        return self.numbers(where, value, 1)[0]

    def integer(self, where: str, value: Any) -> int:
        if not isinstance(value, int) or isinstance(value, bool):
            raise self.fail(where, f'expected an integer, got {value!r}')
        return value

    def range(self, where: str, value: Any) -> tuple[float, float]:
        lo, hi = self.numbers(where, value, 2)
        if not 0.0 < lo <= hi:
            raise self.fail(where, f'expected [min, max] with 0 < min <= max, got {value!r}')
        return lo, hi


_OBSTACLE_KEYS = {
    'box': (('center', 'size'), ('yaw',)),
    'sphere': (('center', 'radius'), ()),
    'cylinder': (('center', 'radius', 'z_min', 'z_max'), ()),
}


def _parse_obstacle(src: _Source, where: str, entry: Any) -> Obstacle:
    if not isinstance(entry, dict) or 'type' not in entry:
        raise src.fail(where, f"expected a mapping with a 'type' key, got {entry!r}")
    kind = entry['type']
    if kind not in _OBSTACLE_KEYS:
        allowed = ', '.join(_OBSTACLE_KEYS)
        raise src.fail(where, f'unknown obstacle type {kind!r} (allowed: {allowed})')
    required, optional = _OBSTACLE_KEYS[kind]
    where = f'{where} ({kind})'
    src.mapping(where, entry, ('type',) + required, optional)
    try:
        if kind == 'box':
            return Box(src.numbers(f'{where}.center', entry['center'], 3),
                       src.numbers(f'{where}.size', entry['size'], 3),
                       src.number(f'{where}.yaw', entry.get('yaw', 0.0)))
        if kind == 'sphere':
            return Sphere(src.numbers(f'{where}.center', entry['center'], 3),
                          src.number(f'{where}.radius', entry['radius']))
        return Cylinder(src.numbers(f'{where}.center', entry['center'], 2),
                        src.number(f'{where}.radius', entry['radius']),
                        src.number(f'{where}.z_min', entry['z_min']),
                        src.number(f'{where}.z_max', entry['z_max']))
    except WorldFormatError:
        raise
    except ValueError as err:
        raise src.fail(where, str(err)) from None


def _random_columns(src: _Source, spec: Any, seed: int | None) -> list[Cylinder]:
    """Vertical columns standing on the ground, placed by rejection sampling so that they keep
    ``keep_clear`` spheres free and are at least ``min_gap`` m apart (horizontal surface gap)."""
    where = 'world.random_columns'
    src.mapping(where, spec, ('count', 'seed', 'radius', 'height', 'region'),
                ('keep_clear', 'min_gap'))
    count = src.integer(f'{where}.count', spec['count'])
    if count < 0:
        raise src.fail(f'{where}.count', f'must be >= 0, got {count}')
    file_seed = src.integer(f'{where}.seed', spec['seed'])
    if file_seed < 0:
        raise src.fail(f'{where}.seed', f'must be >= 0, got {file_seed}')
    rng = np.random.default_rng(file_seed if seed is None else seed)
    r_lo, r_hi = src.range(f'{where}.radius', spec['radius'])
    h_lo, h_hi = src.range(f'{where}.height', spec['height'])
    region = src.mapping(f'{where}.region', spec['region'], ('min', 'max'))
    lo = np.array(src.numbers(f'{where}.region.min', region['min'], 2))
    hi = np.array(src.numbers(f'{where}.region.max', region['max'], 2))
    if not np.all(lo < hi):
        raise src.fail(f'{where}.region', f'min {lo.tolist()} must be < max {hi.tolist()}')
    keep = spec.get('keep_clear', [])
    if not isinstance(keep, list):
        raise src.fail(f'{where}.keep_clear', f'expected a list of [x, y, z, r], got {keep!r}')
    clear = [src.numbers(f'{where}.keep_clear[{i}]', k, 4) for i, k in enumerate(keep)]
    if any(c[3] < 0.0 for c in clear):
        raise src.fail(f'{where}.keep_clear', 'radii must be >= 0')
    min_gap = src.number(f'{where}.min_gap', spec.get('min_gap', 0.0))
    if min_gap < 0.0:
        raise src.fail(f'{where}.min_gap', f'must be >= 0, got {min_gap}')
    columns: list[Cylinder] = []
    xy = np.empty((0, 2))
    radii = np.empty(0)
    for _ in range(100 * count):
        if len(columns) == count:
            break
        c, rad, height = rng.uniform(lo, hi), rng.uniform(r_lo, r_hi), rng.uniform(h_lo, h_hi)
        col = Cylinder(c, rad, 0.0, height)
        if any(col.signed_distance(np.array([k[:3]]))[0] < k[3] for k in clear):
            continue
        if np.any(np.linalg.norm(xy - c, axis=1) - radii - rad < min_gap):
            continue
        columns.append(col)
        xy, radii = np.vstack([xy, c]), np.append(radii, rad)
    if len(columns) < count:
        raise src.fail(where, f'could only place {len(columns)} of {count} columns; '
                              'lower count or min_gap, or enlarge the region')
    return columns


def _load_yaml(path: Path, seed: int | None) -> World:
    src = _Source(path)
    try:
        doc = yaml.safe_load(path.read_text())
    except yaml.YAMLError as err:
        raise src.fail('YAML', str(err)) from None
    doc = src.mapping('top level', doc, ('world',))
    w = src.mapping('world', doc['world'], ('bounds',),
                    ('name', 'description', 'start', 'goal', 'obstacles', 'random_columns'))
    name = w.get('name', path.stem)
    description = w.get('description', '')
    for key, value in (('name', name), ('description', description)):
        if not isinstance(value, str):
            raise src.fail(f'world.{key}', f'expected a string, got {value!r}')
    bounds = src.mapping('world.bounds', w['bounds'], ('min', 'max'))
    b_min = np.array(src.numbers('world.bounds.min', bounds['min'], 3))
    b_max = np.array(src.numbers('world.bounds.max', bounds['max'], 3))
    if not np.all(b_min < b_max):
        raise src.fail('world.bounds',
                       f'min {b_min.tolist()} must be < max {b_max.tolist()} on every axis')
    ends = {}
    for key in ('start', 'goal'):
        if key in w:
            p = np.array(src.numbers(f'world.{key}', w[key], 3))
            if np.any(p < b_min) or np.any(p > b_max):
                raise src.fail(f'world.{key}', f'{p.tolist()} is outside the bounds')
            ends[key] = p
    entries = w.get('obstacles', [])
    if not isinstance(entries, list):
        raise src.fail('world.obstacles', f'expected a list, got {entries!r}')
    obstacles = [_parse_obstacle(src, f'world.obstacles[{i}]', e) for i, e in enumerate(entries)]
    if 'random_columns' in w:
        obstacles += _random_columns(src, w['random_columns'], seed)
    return World(name, b_min, b_max, tuple(obstacles), ends.get('start'), ends.get('goal'),
                 description)


def read_3dmap(path: str | Path) -> np.ndarray:
    """Occupancy (X, Y, Z) bool of a Moving AI ``.3dmap`` file: header ``voxel X Y Z`` then one
    ``x y z`` line per blocked voxel. Raises WorldFormatError naming the file and the entry."""
    path = Path(path)
    src = _Source(path)
    header, _, body = path.read_bytes().partition(b'\n')
    words = header.split()
    if (len(words) != 4 or words[0] != b'voxel'
            or not all(w.isdigit() and int(w) > 0 for w in words[1:])):
        raise src.fail('line 1',
                       f"expected 'voxel X Y Z' with positive integers, got {header[:80]!r}")
    dims = np.array([int(w) for w in words[1:]])
    body = body.strip()
    try:
        flat = np.fromstring(body, dtype=np.int64, sep=' ') if body else np.empty(0, np.int64)
    except ValueError:
        raise src.fail('voxel lines', 'expected integer cell indices only') from None
    if flat.size % 3:
        raise src.fail('voxel lines',
                       f'{flat.size} indices is not a whole number of x y z triples')
    idx = flat.reshape(-1, 3)
    bad = np.flatnonzero(np.any((idx < 0) | (idx >= dims), axis=1))
    if bad.size:
        raise src.fail(f'voxel entry {bad[0] + 1}',
                       f'{idx[bad[0]].tolist()} is outside the grid {dims.tolist()}')
    occ = np.zeros(tuple(dims), dtype=bool)
    occ[idx[:, 0], idx[:, 1], idx[:, 2]] = True
    return occ


def _load_3dmap(path: Path, resolution: float) -> World:
    """A ``.3dmap`` as a World of one VoxelSet, ``resolution`` m per voxel, origin at 0."""
    resolution = _positive(resolution, 'resolution')
    occ = read_3dmap(path)
    return World(path.stem, np.zeros(3), np.asarray(occ.shape) * resolution,
                 (VoxelSet(occ, resolution),),
                 description=f'Moving AI voxel map {path.name}, {resolution} m per voxel')
