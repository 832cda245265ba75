"""The lockstep NMPC's obstacle memory is the same in every arrival order of the step's map,
cloud and sim_status: built map first, then the cloud (its thinning keeps the first point per
voxel, so the other order would keep other points)."""
from itertools import permutations

import numpy as np
import pytest

from core_pkg.geometry.log_odds import SensorModel
from mpc_pkg.cloud_origins import CloudOrigins
from mpc_pkg.tracking import ObstacleMemory

MAP = np.array([[1.01, 0.01, 0.01], [2.01, 0.01, 0.01]])
# the same voxels (0.125 m at resolution 0.25) as the map's, other points, and one new voxel
CLOUD = np.array([[1.09, 0.09, 0.09], [2.09, 0.09, 0.09], [3.0, 0.0, 0.0]])
ORIGIN = (0.0, 0.0, 0.0)


def by_hand(model=None):
    memory = ObstacleMemory(0.3, 0.25, model)
    memory.add_known(MAP)
    memory.add_sensed(CLOUD, None if model is None else np.array(ORIGIN))
    return memory


@pytest.mark.parametrize('rays', [False, True])
@pytest.mark.parametrize('order', list(permutations(range(3))))
def test_map_cloud_and_sim_status_in_any_order_give_the_map_first_memory(order, rays):
    model = SensorModel() if rays else None
    memory = ObstacleMemory(0.3, 0.25, model)
    origins = CloudOrigins(memory, lockstep=True)

    def map_cloud():
        memory.add_known(MAP)                      # as the node: into the memory, then handled
        origins.map_handled(0)
    events = [map_cloud, lambda: origins.cloud(5, CLOUD, None),
              lambda: origins.origin(5, ORIGIN, 0)]
    for i in order[:-1]:
        events[i]()
        assert not any(np.allclose(p, CLOUD[2]) for p in memory.known)   # not taken yet
    events[order[-1]]()
    expected = by_hand(model)
    np.testing.assert_array_equal(memory.known, expected.known)
    np.testing.assert_array_equal(memory.sensed, expected.sensed)
    assert [1.01, 0.01, 0.01] in memory.known.tolist()      # the map's point kept, not the cloud's


def test_real_time_takes_a_cloud_at_once():
    memory = ObstacleMemory(0.3, 0.25)
    CloudOrigins(memory, lockstep=False).cloud(5, CLOUD, None)
    assert len(memory.known) == 3


def test_a_step_without_a_map_takes_its_cloud_with_the_sim_status():
    memory = ObstacleMemory(0.3, 0.25)
    origins = CloudOrigins(memory, lockstep=True)
    origins.cloud(5, CLOUD, None)
    assert len(memory.known) == 0
    origins.origin(5, ORIGIN, None)
    assert len(memory.known) == 3
