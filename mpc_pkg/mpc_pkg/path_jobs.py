"""The NMPC node's path smoothing, off the control step (no rclpy).

planned_path arrives serialized (a raw subscription: rclpy's deserialization of a long path
holds the GIL); one worker thread reads it (``path_cdr``), checks it and smooths it, one path at
a time: the newest waiting path supersedes an older one, and a planner path replaces a waiting
re-join (the control loop's re-join of the path after an odometry jump, smoothed the same way
but no planner path). The smoothing function is made on the caller's thread when the job starts
(``ControlLoop.path_preparer`` at the vehicle: in lockstep the odometry of the step the path is
flown from), so the worker reads nothing the control step changes. Frame: map (ENU), metres.
"""
from __future__ import annotations

from concurrent.futures import Future, ThreadPoolExecutor
from typing import Callable, Optional, Union

import numpy as np

from mpc_pkg.path_cdr import PathFormatError, path_points, path_stamp
from mpc_pkg.tracking import PreparedPath

Prepare = Callable[[np.ndarray], PreparedPath]


def read_path(data: Union[bytes, np.ndarray], frame_id: str
              ) -> tuple[Optional[np.ndarray], str]:
    """(waypoints (n, 3) m, '') of a serialized planned_path (or of waypoints as given: a
    re-join), or (None, why it is ignored): unreadable, in another frame, empty, non-finite."""
    if isinstance(data, np.ndarray):
        frame, waypoints = frame_id, data
    else:
        try:
            frame, waypoints = path_points(data)
        except PathFormatError as exc:
            return None, f'planned_path unreadable ({exc}); ignored'
    if frame != frame_id:
        return None, f"planned_path in frame '{frame}', expected '{frame_id}'; ignored"
    if len(waypoints) == 0 or not np.all(np.isfinite(waypoints)):
        return None, (f'planned_path with {len(waypoints)} poses, or non-finite ones; '
                      'ignored (the current reference is kept)')
    return waypoints, ''


class PathJobs:
    """The waiting path, the waiting re-join and the worker's job."""

    def __init__(self, frame_id: str) -> None:
        self.frame_id = frame_id
        self._worker = ThreadPoolExecutor(max_workers=1, thread_name_prefix='smoothing')
        self.waiting_path: Optional[bytes] = None          # serialized planned_path
        self.waiting_rejoin: Optional[np.ndarray] = None   # waypoints to re-join after a jump
        self.job: Optional[Future] = None
        # the node's timer that polls ``finished`` (rclpy Timer: cancel(), reset(),
        # is_canceled()): it runs only while a job is in the worker, so an NMPC with nothing to
        # smooth does not wake at the poll rate (100 Hz of wall time, 17 processes on 2 cores)
        self.poll = None

    @property
    def busy(self) -> bool:
        """A path received is waiting or being smoothed (flown from the next step solved)."""
        return self.job is not None or self.waiting_path is not None \
            or self.waiting_rejoin is not None

    def path(self, data: bytes, wait: bool = True) -> int:
        """A serialized planned_path waits (superseding an older one; `wait` False: not yet, the
        lockstep gate hands it to ``offer``); its stamp (``stamp``)."""
        if wait:
            self.waiting_path = data
        return self.stamp(data)

    def offer(self, data: Optional[bytes]) -> None:
        """The path the lockstep gate hands out for the pending step (None: none new) waits."""
        if data is not None:
            self.waiting_path = data

    @staticmethod
    def stamp(data: bytes) -> int:
        """The stamp [ns] of a serialized planned_path (0 when unreadable: the worker reports
        it, a step naming it times out)."""
        try:
            return path_stamp(data)
        except PathFormatError:
            return 0

    def rejoin(self, waypoints: np.ndarray) -> None:
        """Waypoints (n, 3) m to re-join after an odometry jump."""
        self.waiting_rejoin = waypoints

    def start(self, make_prepare: Callable[[], Prepare]) -> None:
        """Submit the waiting path (a planner's before a re-join) to the worker, to be smoothed
        by `make_prepare()`; nothing while a job runs or when nothing waits."""
        if self.job is not None or (self.waiting_path is None and self.waiting_rejoin is None):
            return
        data, self.waiting_path = self.waiting_path, None
        if data is None:
            data, self.waiting_rejoin = self.waiting_rejoin, None
        else:
            self.waiting_rejoin = None     # a new planner path replaces the re-join
        prepare, frame_id = make_prepare(), self.frame_id

        def job() -> tuple[Optional[PreparedPath], str]:
            waypoints, error = read_path(data, frame_id)
            return (None, error) if waypoints is None else (prepare(waypoints), '')
        self.job = self._worker.submit(job)
        self._pace()

    def finished(self) -> Optional[tuple[Optional[PreparedPath], str]]:
        """None while no job has finished; else (the smoothed path, None when it failed or a
        newer one waits: that one is handled next; the error text, '' if none)."""
        if self.job is None or not self.job.done():
            self._pace()
            return None
        job, self.job = self.job, None
        self._pace()
        try:
            prepared, error = job.result()
        except Exception as exc:  # noqa: BLE001 - a bad path must not stop the controller
            prepared, error = None, f'smoothing the planned path failed: {exc}; ignored'
        return (prepared if self.waiting_path is None else None), error

    def _pace(self) -> None:
        """The poll timer on while a job runs, off when none does."""
        if self.poll is None:
            return
        if self.job is None:
            self.poll.cancel()
        elif self.poll.is_canceled():
            self.poll.reset()

    def shutdown(self) -> None:
        self._worker.shutdown(wait=False, cancel_futures=True)
