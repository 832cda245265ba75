"""The packages' layering, read from their imports (every import statement, lazy ones too):

- planner_pkg and mpc_pkg use only sim_pkg.model (Eq. (5), Table 1, frames, state layout) and
  sim_pkg.ros_io (message conversions, parameters, node entry), never the simulator, the bag
  tooling or the plots: deploying the controller does not drag those in;
- sim_pkg.model imports nothing of ROS;
- the algorithm cores are rclpy-free: only the node modules (and sim_pkg.ros_io's glue, the bag
  nodes) import rclpy or message packages;
- each package.xml lists what its modules import (pip-only packages are in
  tools/requirements-jazzy.txt instead, since rosdep has no key for them).
"""
import ast
import sys
import xml.etree.ElementTree as ET
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parent.parent
PACKAGES = ('sim_pkg', 'planner_pkg', 'mpc_pkg')
ROS_MODULES = {'rclpy', 'builtin_interfaces', 'rcl_interfaces', 'rosgraph_msgs', 'msgs_pkg',
               'lifecycle_msgs', 'action_msgs'}
# rosdep keys of the third-party Python modules we import
ROSDEP = {'numpy': 'python3-numpy', 'yaml': 'python3-yaml', 'matplotlib': 'python3-matplotlib'}
PIP_ONLY = {'casadi', 'mcap'}
# modules that may talk to ROS: the nodes and the ROS glue
ROS_SIDE = ('_node.py', 'ros_io/parameters.py', 'ros_io/point_cloud.py', 'ros_io/path_msg.py',
            'ros_io/odometry.py', 'ros_io/node_main.py', 'ros_io/diagnostics_msg.py',
            'ros_io/markers.py', 'ros_io/managed.py', 'bag/ros.py', 'analysis/plot_run.py')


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


@pytest.mark.parametrize('package', ['planner_pkg', 'mpc_pkg'])
def test_planner_and_controller_use_only_the_model_and_ros_io_of_sim_pkg(package):
    for path in modules(package):
        for name in imports(path):
            if name == 'sim_pkg' or name.startswith('sim_pkg.'):
                assert name.split('.')[1] in ('model', 'ros_io'), f'{path}: imports {name}'


def test_the_model_imports_nothing_of_ros():
    for path in (REPO / 'sim_pkg' / 'sim_pkg' / 'model').rglob('*.py'):
        for name in imports(path):
            assert not is_ros(name) and not name.startswith('ament_index_python'), \
                f'{path}: imports {name}'
            assert not name.startswith('sim_pkg.') or name.startswith('sim_pkg.model'), \
                f'{path}: imports {name}'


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
