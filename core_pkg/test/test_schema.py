"""core_pkg.schema: a parameter written once, checked by its spec."""
from dataclasses import FrozenInstanceError, dataclass

import pytest

from core_pkg.model.quadrotor_model import QuadrotorParams, table1
from core_pkg import schema as sch
from core_pkg.schema import ModelParameters, param


@dataclass(frozen=True)
class Example:
    mode: str = param('a', 'the mode', choices=('a', 'b'), live=True)
    dt: float = param(0.05, 'step', 's', low=0.0, low_open=True)
    count: int = param(3, 'how many', low=1, high=10)
    flag: bool = param(False, 'a switch', live=True)
    lo: tuple = param((0.0, 0.0), 'corner', 'm', size=2)
    hi: tuple = param((1.0, 1.0), 'corner', 'm', size=2)

    @staticmethod
    def consistency(values):
        return [] if all(a < b for a, b in zip(values['lo'], values['hi'])) else ['lo must be < hi']


def test_defaults_build_and_are_frozen():
    values = sch.build(Example, {})
    assert values == Example()
    with pytest.raises(FrozenInstanceError):
        values.dt = 1.0


@pytest.mark.parametrize('update, reason', [
    ({'mode': 'c'}, 'mode must be one of a, b'),
    ({'dt': 0.0}, 'dt must be > 0'),
    ({'dt': float('nan')}, 'dt must be finite'),
    ({'count': 0}, 'count must be >= 1'),
    ({'count': 11}, 'count must be <= 10'),
    ({'count': 2.5}, 'count must be an integer'),
    ({'flag': 1}, 'flag must be true or false'),
    ({'lo': [0.0]}, 'lo must have 2 elements'),
    ({'lo': [0.0, float('inf')]}, 'lo[1] must be finite'),
    ({'lo': [2.0, 0.0]}, 'lo must be < hi'),
])
def test_bad_values_are_refused_with_the_reason(update, reason):
    with pytest.raises(ValueError, match=reason.replace('[', r'\[').replace(']', r'\]')):
        sch.build(Example, update)


def test_build_on_a_base_keeps_its_other_values_and_converts_types():
    base = sch.build(Example, {'count': 5})
    new = sch.build(Example, {'dt': 1, 'lo': [0, 0]}, base=base)
    assert new.count == 5 and new.dt == 1.0 and isinstance(new.dt, float)
    assert new.lo == (0.0, 0.0) and isinstance(new.lo, tuple)
    assert sch.live_names(Example) == {'mode', 'flag'}


def test_markdown_table_lists_every_field():
    table = sch.markdown_table(Example).splitlines()
    assert len(table) == 2 + 6
    assert table[3] == '| `dt` | `0.05` | s | > 0 |  | step |'
    assert table[2].endswith('| a, b | yes | the mode |')


def test_model_parameters_are_table_1():
    values = sch.build(ModelParameters, {})
    assert values.quadrotor() == QuadrotorParams()
    assert sch.as_dict(values) == table1()
    assert table1() == {'mass': 0.8, 'gravity': 9.81, 'jx': 0.0244, 'jy': 0.0244, 'jz': 0.0436,
                        'arm_length': 0.162, 'gamma': 2.17e-3, 'du_max': 1.96}   # the paper
    assert QuadrotorParams().thrust_max == pytest.approx(0.8 * 9.81 / 4 + 1.96)
