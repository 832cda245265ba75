"""The map-update parameters the planner and the NMPC share (part of their schemas): how sensed
clouds enter the map, and the log-odds sensor model of ``log_odds.py``. Written once here."""
from __future__ import annotations

from dataclasses import dataclass

from core_pkg.geometry.errors import InvalidInputError
from core_pkg.geometry.log_odds import SensorModel
from core_pkg.schema import param

MAP_UPDATES = ('points', 'rays')
_DEFAULT = SensorModel()


@dataclass(frozen=True)
class MapUpdateParameters:
    """map_update and the log-odds sensor model (OctoMap's probabilities)."""

    map_update: str = param('points', "points: every sensed point occupies its voxel for good "
                            "(the paper's; right for the surface sensor, which sees through "
                            'walls); rays: log-odds occupancy updated along the ray from the '
                            "cloud's sensor origin to each point (lidar, depth_camera: first "
                            'surfaces), so what the sensor sees through is cleared',
                            choices=MAP_UPDATES)
    prob_hit: float = param(_DEFAULT.prob_hit, 'rays: occupancy probability of a return in its '
                            'voxel', low=0.5, low_open=True, high=1.0)
    prob_miss: float = param(_DEFAULT.prob_miss, 'rays: occupancy probability of a voxel a ray '
                             'crosses before its return', low=0.0, low_open=True, high=0.5)
    prob_occupied: float = param(_DEFAULT.prob_occupied, 'rays: a voxel is an obstacle from '
                                 'this probability on', low=0.0, low_open=True, high=1.0)
    prob_free: float = param(_DEFAULT.prob_free, 'rays: a voxel is known free up to this '
                             'probability (unknown_space: occupied plans only through these)',
                             low=0.0, low_open=True, high=1.0)
    clamp_min: float = param(_DEFAULT.clamp_min, 'rays: lower clamp of the probability (how '
                             'fast a free voxel can become occupied again)', low=0.0,
                             low_open=True, high=1.0)
    clamp_max: float = param(_DEFAULT.clamp_max, 'rays: upper clamp of the probability (how '
                             'fast an obstacle that moved is cleared)', low=0.0, low_open=True,
                             high=1.0)

    min_neighbours: int = param(1, 'rays: a return is used only with at least this many other '
                                'returns of its cloud in its voxel or the 26 around it (radius '
                                'outlier removal); 0 = every return', low=0)

    def sensor_model(self) -> SensorModel:
        return SensorModel(self.prob_hit, self.prob_miss, self.prob_occupied, self.prob_free,
                           self.clamp_min, self.clamp_max)

    @staticmethod
    def map_errors(values: dict) -> list[str]:
        """The probabilities must be ordered as the sensor model needs."""
        names = ('prob_hit', 'prob_miss', 'prob_occupied', 'prob_free', 'clamp_min', 'clamp_max')
        try:
            SensorModel(*(float(values[n]) for n in names))
        except InvalidInputError as exc:
            return [str(exc)]
        return []
