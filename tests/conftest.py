"""Fixtures for tests that start ROS 2 processes: an isolated DDS domain and a test node."""
import os

import pytest


def pytest_configure(config):
    # Keep DDS traffic on this machine, in a domain of our own (0..101 are safe for Fast DDS ports).
    os.environ.setdefault('ROS_AUTOMATIC_DISCOVERY_RANGE', 'LOCALHOST')
    os.environ.setdefault('ROS_DOMAIN_ID', str(10 + os.getpid() % 90))


def _test_node(name: str):
    """A node in rclpy's default context, and whether this call initialised the context (a
    module's stack fixture may hold it already)."""
    import rclpy
    owner = not rclpy.ok()
    if owner:
        rclpy.init()
    return rclpy.create_node('test_' + name.replace('[', '_').replace(']', '')[:40]), owner


def _drop_node(node, owner: bool) -> None:
    import rclpy
    node.destroy_node()
    if owner:
        rclpy.try_shutdown()


@pytest.fixture
def ros_node(request):
    node, owner = _test_node(request.node.name)
    yield node
    _drop_node(node, owner)


@pytest.fixture(scope='module')
def module_ros_node(request):
    """A test node for the whole module: for a stack fixture several tests share."""
    node, owner = _test_node(request.module.__name__)
    yield node
    _drop_node(node, owner)


class _Processes:
    """Starts RosProcesses logging into `log_dir`; stop() ends them all (SIGINT)."""

    def __init__(self, log_dir):
        self.log_dir, self.started = log_dir, []

    def __call__(self, *args, **kwargs):
        from ros_processes import RosProcess
        p = RosProcess(*args, log_dir=self.log_dir, **kwargs)
        self.started.append(p)
        return p

    def stop(self) -> None:
        for p in self.started:
            if p.proc.poll() is None:
                p.stop()

    def logs(self) -> str:
        return ''.join(f'----- {p.log_path.name} -----\n{p.output()}' for p in self.started)


@pytest.fixture(scope='module')
def module_procs(tmp_path_factory):
    """`procs` for a module: the processes of a stack several tests share, stopped (SIGINT)
    after the module's last test."""
    started = _Processes(tmp_path_factory.mktemp('module_procs'))
    yield started
    started.stop()


@pytest.fixture
def procs(tmp_path, request):
    """Processes started through this fixture are stopped (SIGINT) at the end of the test."""
    started = _Processes(tmp_path)
    yield started
    started.stop()
    failed = getattr(request.node, 'rep_call', None)
    if failed is not None and failed.failed:
        print(started.logs())


@pytest.hookimpl(wrapper=True, tryfirst=True)
def pytest_runtest_makereport(item, call):
    rep = yield
    setattr(item, 'rep_' + rep.when, rep)
    return rep



# --- demo flights several modules check (each costs a demo run: fly it once per session) ------
@pytest.fixture(scope='session')
def paper_demo(tmp_path_factory):
    """tools/demo.py --world paper_obstacles (lockstep, recorded): (run, bag). Checked by
    test_scenarios (bounds, replay, loaded machine) and test_runner_equivalence (the runner)."""
    from test_scenarios import fly
    run, bag = fly(tmp_path_factory.mktemp('paper'), '--world', 'paper_obstacles')
    assert run.returncode == 0, run.stdout + run.stderr
    return run, bag


@pytest.fixture(scope='session')
def fleet_demo(tmp_path_factory):
    """tools/demo.py --drones 3 (the crossing): (run, bag). Checked by test_fleet and
    test_runner_equivalence."""
    from test_fleet import fly_fleet
    run, bag = fly_fleet(tmp_path_factory.mktemp('fleet'))
    assert run.returncode == 0, run.stdout + run.stderr
    return run, bag


@pytest.fixture(scope='session')
def field_demo(tmp_path_factory):
    """tools/demo.py in the field disturbance profile for 15 s (the goal is not reached by
    then): (run, bag). Checked by test_disturbance_scenarios (the same flight beside a hog) and
    test_runner_equivalence (the runner)."""
    from test_disturbance_scenarios import FIELD_ARGS
    from test_scenarios import fly
    return fly(tmp_path_factory.mktemp('field'), *FIELD_ARGS)
