"""tools/foxglove/flight_layout.json opens the sample bags: every topic and message path it names
is in the bags' recorded schemas (read from the MCAP, not from the installed messages), the
markers and /diagnostics included (test_health_process also checks them in the graph of a
running flight). The Foxglove app itself cannot run here (no GUI, no network install)."""
import json
import re
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parent.parent
LAYOUT = REPO / 'tools' / 'foxglove' / 'flight_layout.json'
BAGS = [REPO / 'bags' / 'paper_obstacles', REPO / 'bags' / 'spiral']
PRIMITIVES = {'bool', 'byte', 'char', 'float32', 'float64', 'int8', 'uint8', 'int16', 'uint16',
              'int32', 'uint32', 'int64', 'uint64', 'string', 'wstring'}


def parse_schema(type_name: str, text: str) -> dict[str, dict[str, str]]:
    """ros2msg schema data (the main definition, then '=====' / 'MSG: pkg/Type' sections)
    -> {type: {field: field type}}; constants and comments skipped."""
    out, current, package = {}, type_name, type_name.split('/')[0]
    out[current] = {}
    for raw in text.splitlines():
        line = raw.split('#', 1)[0].strip()
        if raw.startswith('MSG: '):
            current = raw[5:].strip()
            package = current.split('/')[0]
            out[current] = {}
            continue
        if not line or line.startswith('===') or '=' in line:
            continue
        ftype, name = line.split()[:2]
        base = re.sub(r'\[.*\]$', '', ftype).split('<=')[0]
        if base not in PRIMITIVES and '/' not in base:
            base = 'std_msgs/Header' if base == 'Header' else f'{package}/{base}'
        out[current][name] = base + ('[]' if ftype.endswith(']') else '')
    return out


def bag_types(bag: Path) -> tuple[dict[str, str], dict[str, dict[str, str]]]:
    from sim_pkg.bag.reader import BagReader
    topics, schemas = {}, {}
    with BagReader(bag) as reader:
        for t in reader.topics():
            name = t.type.replace('/msg/', '/')
            topics[t.name] = name
            schemas.update(parse_schema(name, t.schema_data))
    return topics, schemas


def resolve(path: str, topics, schemas) -> str:
    """The type of a Foxglove message path like /mpc_status.tracking_error.x or
    /rotor_thrusts.thrust[0]; raises KeyError naming what is missing."""
    topic, *fields = path.split('.')
    current = topics[topic]
    for f in fields:
        name, index = re.fullmatch(r'(\w+)(\[\d+\])?', f).groups()
        current = schemas[current][name]
        if index:
            assert current.endswith('[]'), f'{path}: {name} is not an array'
            current = current[:-2]
    return current


def layout_names():
    layout = json.loads(LAYOUT.read_text())
    topics, paths = set(), []
    for panel, config in layout['configById'].items():
        topics |= {t for t, c in config.get('topics', {}).items() if c.get('visible')}
        paths += [s['value'] for s in config.get('paths', [])]
        if 'topicToRender' in config:
            topics.add(config['topicToRender'])
    return layout, topics, paths


def test_layout_panels_are_laid_out():
    layout, topics, paths = layout_names()

    def leaves(node):
        return [node] if isinstance(node, str) else leaves(node['first']) + leaves(node['second'])
    assert sorted(leaves(layout['layout'])) == sorted(layout['configById'])
    kinds = {p.split('!')[0] for p in layout['configById']}
    assert kinds == {'3D', 'Plot', 'DiagnosticSummary'}
    assert layout['configById']['3D!flight']['followTf'] == 'map'
    assert len(paths) >= 10 and '/odom' in topics


@pytest.mark.parametrize('bag', [BAGS[0]], ids=['paper_obstacles'])
def test_every_layout_topic_and_field_is_in_the_sample_bag(bag):
    topics, schemas = bag_types(bag)
    _, named, paths = layout_names()
    missing = sorted(t for t in named | {p.split('.')[0] for p in paths} if t not in topics)
    assert not missing, f'{missing} not in {bag.name}'
    kinds = {p: resolve(p, topics, schemas) for p in paths}
    assert all(k in ('float64', 'float32') for k in kinds.values()), kinds
    # the 3D panel's topics are types Foxglove draws in the map frame; the Diagnostics panel's
    assert topics['/diagnostics'] == 'diagnostic_msgs/DiagnosticArray'
    assert {topics[t] for t in named - {'/diagnostics'}} == {
        'sensor_msgs/PointCloud2', 'nav_msgs/Odometry', 'nav_msgs/Path',
        'visualization_msgs/MarkerArray'}


def test_the_resolver_refuses_what_the_bag_lacks():
    topics, schemas = bag_types(BAGS[1])                   # the spiral: no planner
    assert resolve('/rotor_thrusts.thrust[3]', topics, schemas) == 'float64'
    for bad in ('/planned_path.poses', '/mpc_status.no_such_field', '/sim_status.clearance[0]'):
        with pytest.raises((KeyError, AssertionError)):
            resolve(bad, topics, schemas)
