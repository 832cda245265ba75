"""map_cloud voxelisation off the executor thread, for the planner node.

One worker thread reads each map_cloud (numpy releases the GIL), so goals, odometry and steps
are handled meanwhile; the finished ones are handed back on the executor thread (a guard
condition calls ``on_ready``), in arrival order. Lockstep: the node processes no step while a
map_cloud that arrived before it is in the worker (``busy``), so a step's plan uses exactly the
map_clouds received before the step was processed, as when they were ingested inline.
"""
from __future__ import annotations

from collections import deque
from concurrent.futures import Future, ThreadPoolExecutor
from typing import Callable, Iterator, Optional

from core_pkg.ros_io.odometry import stamp_ns
from core_pkg.ros_io.point_cloud import read_cloud
from planner_pkg.cloud_voxels import VoxelBatch, points_batch, voxelize, xyz_layout


class MapIngestion:
    """map_clouds in, (stamp [ns], VoxelBatch or None, error text) out, in arrival order."""

    def __init__(self, node, frame_id: str, on_ready: Callable[[], None]) -> None:
        self.node, self.frame_id = node, frame_id
        self._worker = ThreadPoolExecutor(max_workers=1, thread_name_prefix='map_cloud')
        self._jobs: deque[tuple[int, Future]] = deque()
        self._ready = node.create_guard_condition(on_ready)

    @property
    def busy(self) -> bool:
        """A map_cloud is in the worker or not yet taken back."""
        return bool(self._jobs)

    def submit(self, msg, params) -> None:
        job = self._worker.submit(self._voxels, msg, params)
        self._jobs.append((stamp_ns(msg.header.stamp), job))
        job.add_done_callback(lambda _job: self._ready.trigger())

    def finished(self) -> Iterator[tuple[int, Optional[VoxelBatch], str]]:
        """The leading finished map_clouds: (stamp, voxels or None: another frame, malformed or
        unreadable, the reason when unreadable)."""
        while self._jobs and self._jobs[0][1].done():
            stamp, job = self._jobs.popleft()
            try:
                yield stamp, job.result(), ''
            except (ValueError, TypeError, MemoryError) as exc:   # a cloud that cannot be read
                yield stamp, None, f'map_cloud could not be read: {exc}'

    def clear(self) -> None:
        self._jobs.clear()

    def _voxels(self, msg, params) -> Optional[VoxelBatch]:
        """Worker thread: the voxels of a map_cloud (None: another frame or malformed). The
        float xyz layout is read in place (cloud_voxels), any other through read_cloud."""
        layout = None
        if msg.header.frame_id == self.frame_id:
            layout = xyz_layout([(f.name, f.offset, f.datatype, f.count) for f in msg.fields],
                                msg.point_step, msg.row_step, msg.width, msg.height,
                                msg.is_bigendian, len(msg.data))
        if layout is not None:
            return voxelize(msg.data, layout, params.resolution, params.max_extent)
        pts = read_cloud(msg, self.frame_id, 'map_cloud', self.node.get_logger())
        return None if pts is None else points_batch(pts, params.resolution, params.max_extent)
