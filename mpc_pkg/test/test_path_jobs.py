"""PathJobs' poll timer runs exactly while a job is in the worker (no rclpy: a stand-in timer
with rclpy Timer's cancel / reset / is_canceled)."""
import threading

import numpy as np

from mpc_pkg.path_jobs import PathJobs


class Timer:
    def __init__(self) -> None:
        self.canceled = False
        self.resets = 0

    def cancel(self) -> None:
        self.canceled = True

    def reset(self) -> None:
        self.canceled = False
        self.resets += 1

    def is_canceled(self) -> bool:
        return self.canceled


def test_the_poll_runs_only_while_a_job_is_in_the_worker():
    jobs, timer = PathJobs('map'), Timer()
    jobs.poll = timer
    assert jobs.finished() is None and timer.canceled          # nothing to poll for
    release = threading.Event()

    def prepare(waypoints):
        release.wait(5.0)
        return waypoints

    jobs.rejoin(np.array([[0.0, 0.0, 1.0], [1.0, 0.0, 1.0]]))
    jobs.start(lambda: prepare)
    assert not timer.canceled and timer.resets == 1
    assert jobs.finished() is None and not timer.canceled      # still smoothing
    assert timer.resets == 1                                   # not restarted while running
    release.set()
    jobs.job.result(5.0)
    prepared, error = jobs.finished()
    assert error == '' and prepared.shape == (2, 3)
    assert timer.canceled and jobs.job is None
    jobs.shutdown()
