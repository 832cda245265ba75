"""Fixtures for tests that start ROS 2 processes: an isolated DDS domain and a test node."""
import os

import pytest


def pytest_configure(config):
    # Keep DDS traffic on this machine, in a domain of our own (0..101 are safe for Fast DDS ports).
    os.environ.setdefault('ROS_AUTOMATIC_DISCOVERY_RANGE', 'LOCALHOST')
    os.environ.setdefault('ROS_DOMAIN_ID', str(10 + os.getpid() % 90))


@pytest.fixture
def ros_node(request):
    import rclpy
    rclpy.init()
    node = rclpy.create_node('test_' + request.node.name.replace('[', '_').replace(']', '')[:40])
    yield node
    node.destroy_node()
    rclpy.try_shutdown()


@pytest.fixture
def procs(tmp_path, request):
    """Processes started through this fixture are stopped (SIGINT) at the end of the test."""
    from ros_processes import RosProcess
    started = []

    def start(*args, **kwargs):
        p = RosProcess(*args, log_dir=tmp_path, **kwargs)
        started.append(p)
        return p

    yield start
    for p in started:
        if p.proc.poll() is None:
            p.stop()
    failed = getattr(request.node, 'rep_call', None)
    if failed is not None and failed.failed:
        for p in started:
            print(f'----- {p.log_path.name} -----\n{p.output()}')


@pytest.hookimpl(wrapper=True, tryfirst=True)
def pytest_runtest_makereport(item, call):
    rep = yield
    setattr(item, 'rep_' + rep.when, rep)
    return rep

