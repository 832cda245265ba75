"""The packages' layering, read from their imports (every import statement, lazy ones too),
the packages' own tests included:

- core_pkg is the bottom layer: the model (Eq. (5), Table 1, frames), voxel geometry, parameter
  schemas, health policies and marker geometry import nothing of ROS and no other package of
  ours; only core_pkg.ros_io (the shared ROS glue) talks to ROS;
- planner_pkg and mpc_pkg build on core_pkg alone: neither imports the other nor sim_pkg, so
  deploying the controller brings neither the planner (and its C build) nor the simulator, the
  bag tooling or the plots;
- matplotlib is imported only where plots are drawn (sim_pkg.analysis, benchmarks, tools);
- the algorithm cores are rclpy-free: only the node modules (and core_pkg.ros_io, the bag
  nodes) import rclpy or message packages;
- each package.xml lists what its modules import (pip-only packages are in
  tools/requirements-jazzy.txt instead, since rosdep has no key for them);
- campaign_pkg (the headless runner and the campaigns) sits on top: it may import every other
  package, imports no rclpy or message package itself (it flies without DDS), and nothing
  imports it.
"""
import ast
import sys
import xml.etree.ElementTree as ET
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parent.parent
PACKAGES = ('core_pkg', 'sim_pkg', 'planner_pkg', 'mpc_pkg', 'campaign_pkg')
# which of our packages each may import: its modules, and its tests
TOP = {'core_pkg', 'sim_pkg', 'planner_pkg', 'mpc_pkg'}          # what campaign_pkg flies
ALLOWED = {'core_pkg': set(), 'sim_pkg': {'core_pkg'}, 'planner_pkg': {'core_pkg'},
           'mpc_pkg': {'core_pkg'}, 'campaign_pkg': TOP}
TEST_ALLOWED = {'core_pkg': set(), 'sim_pkg': {'core_pkg'}, 'planner_pkg': {'core_pkg', 'sim_pkg'},
                'mpc_pkg': {'core_pkg', 'sim_pkg'}, 'campaign_pkg': TOP}
ROS_MODULES = {'rclpy', 'builtin_interfaces', 'rcl_interfaces', 'rosgraph_msgs', 'msgs_pkg',
               'lifecycle_msgs', 'action_msgs'}
# rosdep keys of the third-party Python modules we import
ROSDEP = {'numpy': 'python3-numpy', 'yaml': 'python3-yaml', 'matplotlib': 'python3-matplotlib'}
PIP_ONLY = {'casadi', 'mcap', 'ray'}
# modules that may talk to ROS: the nodes and the ROS glue
ROS_SIDE = ('_node.py', 'ros_io/parameters.py', 'ros_io/point_cloud.py', 'ros_io/path_msg.py',
            'ros_io/odometry.py', 'ros_io/node_main.py', 'ros_io/diagnostics_msg.py',
            'ros_io/markers.py', 'ros_io/managed.py', 'ros_io/trajectory_msg.py', 'bag/ros.py',
            'analysis/plot_run.py', 'fly_to_server.py', 'nmpc_messages.py',
            'sim/sim_outputs.py',      # the simulator node's publishers, split off the node
            'planner_outputs.py',      # the planner node's publishers and messages
            'nmpc_outputs.py',         # the NMPC node's publishers
            'sim/vehicle.py',          # a simulated vehicle's topics and sim_status
            'sim/sim_monitor.py',      # the simulator's /diagnostics and markers
            'bag/raw_takes.py')        # the recorder's subscriptions, outside the executor
NODE_MAX_LINES = 350                   # a node converts messages, holds parameters and timers


def modules(package: str) -> list[Path]:
    return sorted(p for p in (REPO / package / package).rglob('*.py'))


def imports(path: Path) -> set[str]:
    """Every module name imported by a file (absolute; relative imports are refused below)."""
    out = set()
    for node in ast.walk(ast.parse(path.read_text())):
        if isinstance(node, ast.Import):
            out |= {a.name for a in node.names}
        elif isinstance(node, ast.ImportFrom):
            assert node.level == 0, f'{path}: relative import (use the package name)'
            out.add(node.module)
            out |= {f'{node.module}.{a.name}' for a in node.names}
    return out


def is_ros(name: str) -> bool:
    top = name.split('.')[0]
    return top in ROS_MODULES or top.endswith('_msgs') or top.endswith('_srvs')


def package_tests(package: str) -> list[Path]:
    return sorted((REPO / package / 'test').rglob('*.py'))


def ours(name: str) -> str:
    """The package of ours a module name belongs to ('' for any other)."""
    top = name.split('.')[0]
    return top if top in PACKAGES or top == 'msgs_pkg' else ''


@pytest.mark.parametrize('package', PACKAGES)
def test_each_package_imports_only_the_layers_below_it(package):
    for path in modules(package):
        for name in imports(path):
            other = ours(name)
            assert other in ('', 'msgs_pkg', package) or other in ALLOWED[package], \
                f'{path}: imports {name}'
    for path in package_tests(package):
        for name in imports(path):
            other = ours(name)
            assert other in ('', 'msgs_pkg', package) or other in TEST_ALLOWED[package], \
                f'{path}: imports {name}'


def test_the_core_imports_nothing_of_ros_outside_ros_io():
    for path in modules('core_pkg'):
        if 'ros_io' in path.relative_to(REPO / 'core_pkg' / 'core_pkg').parts:
            continue
        for name in imports(path):
            assert not is_ros(name) and not name.startswith('ament_index_python'), \
                f'{path}: imports {name}'
            assert not name.startswith('core_pkg.ros_io'), f'{path}: imports {name}'


def test_matplotlib_only_where_plots_are_drawn():
    for package in PACKAGES:
        for path in modules(package) + package_tests(package):
            rel = path.relative_to(REPO).as_posix()
            if rel.startswith(('sim_pkg/sim_pkg/analysis/', 'sim_pkg/test/',
                               'campaign_pkg/campaign_pkg/report.py')):
                continue
            assert not any(n.split('.')[0] == 'matplotlib' for n in imports(path)), \
                f'{rel}: imports matplotlib'


@pytest.mark.parametrize('package', PACKAGES)
def test_cores_are_rclpy_free(package):
    for path in modules(package):
        rel = path.relative_to(REPO / package / package).as_posix()
        if rel.endswith(ROS_SIDE) or rel.endswith('_node.py'):
            continue
        for name in imports(path):
            assert not is_ros(name), f'{package}/{rel}: a core module imports {name}'


@pytest.mark.parametrize('package', PACKAGES)
def test_package_xml_lists_what_the_package_imports(package):
    xml = ET.parse(REPO / package / 'package.xml').getroot()
    declared = {e.text for e in xml if e.tag in ('depend', 'exec_depend')}
    pip = {line.split('==')[0].strip() for line in
           (REPO / 'tools' / 'requirements-jazzy.txt').read_text().splitlines()
           if line.strip() and not line.startswith('#')}
    for path in modules(package):
        for name in imports(path):
            top = name.split('.')[0]
            if top in sys.stdlib_module_names or top == package or top == '__future__':
                continue
            if top in PIP_ONLY:
                assert top in pip, f'{path}: {top} missing from tools/requirements-jazzy.txt'
                continue
            key = ROSDEP.get(top, top)
            assert key in declared, \
                f'{package}/package.xml lacks {key} ({path.name} imports {name})'


def test_campaign_pkg_flies_without_ros():
    """The runner and the campaigns import no rclpy or message package (the ROS glue they use,
    core_pkg.ros_io's conversions, is imported through core_pkg)."""
    for path in modules('campaign_pkg'):
        for name in imports(path):
            assert not is_ros(name), f'{path}: imports {name}'


def test_no_node_file_is_over_350_lines():
    """Thin nodes: the logic of a ``*_node.py`` belongs in rclpy-free modules by responsibility,
    its messages in the ROS-side ones above."""
    long = {p.relative_to(REPO).as_posix(): n for package in PACKAGES for p in modules(package)
            if p.name.endswith('_node.py')
            and (n := len(p.read_text().splitlines())) > NODE_MAX_LINES}
    assert long == {}, f'node files over {NODE_MAX_LINES} lines: {long}'
