"""ObstacleMemory with map_update rays: the OCP's points and the smoothing check are the voxels
occupied now (a return seen through since is gone); points mode keeps every point."""
import numpy as np

from core_pkg.geometry.log_odds import SensorModel
from mpc_pkg.tracking import ObstacleMemory


def wall_scan(origin, x, n=41):
    """Returns of rays from `origin` to a wall at x (y, z within +-2 m of the origin)."""
    y, z = np.meshgrid(np.linspace(-2, 2, n), np.linspace(-2, 2, n))
    return np.stack([np.full(y.size, x), origin[1] + y.ravel(), origin[2] + z.ravel()], 1)


def test_a_return_seen_through_leaves_the_ocp_points_and_the_smoothing_map():
    origin = np.array([0.0, 0.0, 3.0])
    rays = ObstacleMemory(0.3, 0.25, SensorModel())
    points = ObstacleMemory(0.3, 0.25)
    stray = np.array([[3.0, 0.0, 3.0]])
    for memory in (rays, points):
        memory.add_sensed(stray, origin)
    assert np.linalg.norm(rays.sensed - stray, axis=1).min() < 0.25
    path = np.array([[0.0, 0.0, 3.0], [6.0, 0.0, 3.0]])
    assert not rays.segment_test(path, 1.0, 0.5)(path[0], path[1])
    for _ in range(3):                         # the next scans see through it to a wall at 8 m
        for memory in (rays, points):
            memory.add_sensed(wall_scan(origin, 8.0), origin)
    assert np.linalg.norm(rays.sensed - stray, axis=1).min() > 1.0      # gone from the OCP
    assert rays.nearest_distance(origin) > 7.0
    assert rays.segment_test(path, 1.0, 0.5)(path[0], path[1])          # and from the check
    # points mode (the paper's): the stray point stays known for good
    assert not points.segment_test(path, 1.0, 0.5)(path[0], path[1])


def test_voxels_out_of_view_stay_occupied_until_seen_through():
    """A depth camera turns away: what it saw beside the vehicle stays in the OCP's points."""
    origin = np.array([0.0, 0.0, 3.0])
    memory = ObstacleMemory(0.3, 0.25, SensorModel())
    memory.add_sensed(wall_scan(origin, 3.0), origin)
    behind = np.array([[-4.0, 0.0, 3.0]])
    memory.add_sensed(behind, origin)          # a scan the other way: the wall is not in it
    d = memory.nearest_distance(np.array([3.0, 0.0, 3.0]))
    assert d < 0.25
    assert np.isclose(memory.nearest_distance(origin), 3.0 + 0.125, atol=0.2)
