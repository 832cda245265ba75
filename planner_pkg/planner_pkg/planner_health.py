"""The planner's health policy (no rclpy): the level of its last result and of its map.

- last result SUCCESS, SUCCESS_SNAPPED, NO_GOAL (idle): OK; GOAL_INVALID, INVALID_INPUT,
  WAITING_FOR_MAP, EMPTY_MAP, PATH_BLOCKED (a replan follows): WARN; NO_PATH, START_INVALID
  (the vehicle cannot be given a path to its goal): ERROR;
- points dropped from the map (beyond max_extent or max_cells) since the previous report: WARN;
- inputs (``INPUTS``): odom stale after 1 s, obstacles (once heard) after 2 s, sim_status
  (lockstep) after 1 s, on the node clock (simulated time in lockstep); map_cloud is latched.
"""
from __future__ import annotations

from typing import Optional

from planner_pkg.outcome import Code
from core_pkg.health import ERROR, OK, WARN, Input

RESULT_LEVELS = {Code.SUCCESS: OK, Code.SUCCESS_SNAPPED: OK, Code.NO_GOAL: OK,
                 Code.MAP_UPDATED: OK, Code.GOAL_INVALID: WARN, Code.INVALID_INPUT: WARN,
                 Code.WAITING_FOR_MAP: WARN, Code.EMPTY_MAP: WARN, Code.PATH_BLOCKED: WARN,
                 Code.NO_PATH: ERROR, Code.START_INVALID: ERROR}
INPUTS = {'odom': Input(stale_after=1.0), 'obstacles': Input(stale_after=2.0, required=False),
          'map_cloud': Input(required=False)}
LOCKSTEP_INPUTS = {**INPUTS, 'sim_status': Input(stale_after=1.0)}
OUTPUTS = ('planned_path', 'planner_status')


class PlannerHealth:
    def __init__(self) -> None:
        self._dropped = 0

    def checks(self, code: Optional[Code], message: str, dropped: int) -> list[tuple[int, str]]:
        code = Code.NO_GOAL if code is None else code
        found = []
        if RESULT_LEVELS[code] != OK:
            found.append((RESULT_LEVELS[code], f'{code.name}: {message}'))
        if dropped > self._dropped:
            found.append((WARN, f'{dropped - self._dropped} map points dropped since the last '
                                'report'))
        self._dropped = dropped
        return found

    @staticmethod
    def values(code: Optional[Code], message: str, occupied_voxels: int, dropped: int,
               path_count: int) -> list[tuple[str, object]]:
        code = Code.NO_GOAL if code is None else code
        return [('result', code.name), ('result_message', message),
                ('map_occupied_voxels', occupied_voxels), ('map_dropped_points', dropped),
                ('path_count', path_count)]
