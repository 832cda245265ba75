"""The parameter schema of hlt_planner is the one source: config YAML, README table, refusals,
and the result codes mirror msgs_pkg/msg/PlannerStatus.msg."""
import re
from pathlib import Path

import pytest

from planner_pkg.planner_params import PlannerParameters
from planner_pkg.outcome import Code
from core_pkg import schema

PKG = Path(__file__).resolve().parents[1]
MSG = PKG.parent / 'msgs_pkg' / 'msg' / 'PlannerStatus.msg'


def test_config_yaml_is_exactly_the_schema_defaults():
    text = (PKG / 'config' / 'hlt_planner.yaml').read_text()
    assert schema.yaml_differences(PlannerParameters, text, 'hlt_planner') == []


def test_readme_table_is_generated_from_the_schema():
    text = (PKG / 'README.md').read_text()
    assert schema.readme_differences(PlannerParameters, text, 'hlt_planner') == []


@pytest.mark.parametrize('values, reason', [
    ({'resolution': 0.0}, 'resolution must be > 0'),
    ({'algorithm': 'bogus'}, 'algorithm must be one of'),
    ({'d_safe': -1.0}, 'd_safe must be >= 0'),
    ({'time_limit': 0.0}, 'time_limit must be > 0'),
    ({'bounds_min': (0.0, 0.0, 5.0), 'bounds_max': (10.0, 10.0, 5.0)}, 'bounds_min'),
    ({'bounds_min': (0.0, 0.0), 'bounds_max': (1.0, 1.0, 1.0)}, 'must have 3 elements'),
    ({'cluster_size': 1}, 'cluster_size must be >= 2'),
])
def test_bad_values_are_refused_with_a_reason(values, reason):
    with pytest.raises(ValueError, match=re.escape(reason)):
        schema.build(PlannerParameters, values)


def test_live_parameters():
    assert {'d_safe', 'algorithm', 'snap_radius', 'time_limit', 'replan_on_obstacles',
            'plan_without_map', 'shortcut_gain', 'known_radius'} == schema.live_names(
        PlannerParameters)


def test_result_codes_match_the_message_constants():
    constants = dict(re.findall(r'^uint8 (\w+) = (\d+)', MSG.read_text(), re.M))
    assert {name: int(v) for name, v in constants.items()} == {c.name: int(c) for c in Code}


def test_message_ends_with_the_contract_fields():
    fields = [line.split('#')[0].split() for line in MSG.read_text().splitlines()]
    fields = [f for f in fields if len(f) == 2]
    assert fields[-3:] == [['uint32', 'path_count'], ['bool', 'step_ack'],
                           ['builtin_interfaces/Time', 'path_stamp']]
