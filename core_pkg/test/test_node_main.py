"""node_main.run_node's shutdown rule: an error raised in spin counts as the shutdown only when
the context goes down within the grace period (SIGINT / SIGTERM); a real one is raised."""
import time

import pytest

rclpy = pytest.importorskip('rclpy')


def test_an_error_as_the_context_goes_down_belongs_to_the_shutdown(monkeypatch):
    from core_pkg.ros_io import node_main
    t0 = time.monotonic()
    monkeypatch.setattr(node_main.rclpy, 'ok', lambda: time.monotonic() - t0 < 0.2)
    assert node_main.shutting_down(grace=2.0)
    assert time.monotonic() - t0 < 1.0          # decided as soon as the context is down


def test_an_error_while_the_context_stays_up_is_a_real_one(monkeypatch):
    from core_pkg.ros_io import node_main
    monkeypatch.setattr(node_main.rclpy, 'ok', lambda: True)
    t0 = time.monotonic()
    assert not node_main.shutting_down(grace=0.2)
    assert time.monotonic() - t0 >= 0.2
