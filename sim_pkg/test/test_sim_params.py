"""quadrotor_sim's parameter schema: the YAML and the README table are the schema, bad values
are refused with a reason."""
from pathlib import Path

import pytest

from core_pkg import schema as sch
from core_pkg.schema import ModelParameters
from sim_pkg.sim.disturbance_params import DisturbanceParameters
from sim_pkg.sim.sim_params import SimParameters

PKG = Path(__file__).resolve().parents[1]


def test_config_yaml_is_exactly_the_schema_defaults():
    text = (PKG / 'config' / 'quadrotor_sim.yaml').read_text()
    assert sch.yaml_differences(SimParameters, text, 'quadrotor_sim',
                                elsewhere=(ModelParameters, DisturbanceParameters)) == []


def test_readme_parameter_table_is_generated_from_the_schema():
    text = (PKG / 'README.md').read_text()
    assert sch.readme_differences(SimParameters, text, 'quadrotor_sim') == []


def test_model_defaults_are_table_1_with_du_max():
    values = sch.build(SimParameters, {})
    assert values.quadrotor().du_max == 1.96 and values.quadrotor().thrust_max == \
        pytest.approx(0.8 * 9.81 / 4 + 1.96)
    assert 'delta_thrust_max' not in sch.defaults(SimParameters)


@pytest.mark.parametrize('update, reason', [
    ({'mass': -1.0}, 'mass must be > 0'),
    ({'dt': 0.0}, 'dt must be > 0'),
    ({'dt': -0.05}, 'dt must be > 0'),
    ({'substeps': 0}, 'substeps must be >= 1'),
    ({'lockstep_timeout': 0.0}, 'lockstep_timeout must be > 0'),
    ({'lockstep_timeout': -1.0}, 'lockstep_timeout must be > 0'),
    ({'obstacles_rate': -1.0}, 'obstacles_rate must be >= 0'),
    ({'clock_mode': 'warp'}, 'clock_mode must be one of real_time, lockstep'),
    ({'command_timeout': 0.0}, 'command_timeout must be > 0'),
    ({'initial_position': [0.0, 1.0]}, 'initial_position must have 3 elements'),
    ({'r_det': float('nan')}, 'r_det must be finite'),
])
def test_bad_values_are_refused_with_the_reason(update, reason):
    with pytest.raises(ValueError, match=reason):
        sch.build(SimParameters, update)


def test_live_parameters():
    assert sch.live_names(SimParameters) == {
        'paused', 'duration', 'command_timeout', 'command_source', 'vehicle_radius', 'r_det',
        'obstacles_rate', 'obstacles_spacing', 'lockstep_give_up'}
