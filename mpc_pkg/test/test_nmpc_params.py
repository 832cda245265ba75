"""The node's parameter schema against its YAML, its README table and the message constants;
the generated C layout header against ocp.py; the fallback without gcc."""
import re
import shutil
from pathlib import Path

import numpy as np
import pytest

from mpc_pkg import codegen, hpipm_qp, ocp
from mpc_pkg.nmpc import NmpcController
from mpc_pkg.nmpc_config import NmpcConfig, NmpcStatus
from mpc_pkg.nmpc_params import NmpcParameters
from core_pkg.model.state import POSITION, VELOCITY
from core_pkg import schema

PKG = Path(__file__).resolve().parents[1]
REPO = PKG.parent


def test_yaml_is_exactly_the_schema_defaults():
    text = (PKG / 'config' / 'nmpc_controller.yaml').read_text()
    assert schema.yaml_differences(NmpcParameters, text, 'nmpc_controller',
                                   elsewhere=(schema.ModelParameters,)) == []


def test_readme_table_is_generated_from_the_schema():
    text = (PKG / 'README.md').read_text()
    assert schema.readme_differences(NmpcParameters, text, 'nmpc_controller') == []


def test_status_constants_match_the_message():
    msg = (REPO / 'msgs_pkg' / 'msg' / 'MpcStatus.msg').read_text()
    constants = {name: int(value) for name, value in
                 re.findall(r'^uint8 ([A-Z_]+) = (\d+)', msg, re.M)}
    assert constants == {s.name: int(s) for s in NmpcStatus}


@pytest.mark.parametrize('values, reason', [
    ({'d_safe': -1.0}, 'd_safe must be >= 0'), ({'v_max': 1e6}, 'v_max must be <= 20'),
    ({'horizon': 0}, 'horizon must be >= 1'), ({'dt': -0.05}, 'dt must be > 0'),
    ({'dt': 0.0}, 'dt must be > 0'), ({'v_cruise': 6.0}, 'v_cruise (6.0) must be <= v_max'),
    ({'mode': 'loop'}, 'mode must be one of'), ({'q_diag': [1.0] * 11}, '12 elements'),
    ({'n_obstacles': 65}, 'n_obstacles must be <= 64')])
def test_inconsistent_values_are_refused_with_a_reason(values, reason):
    problems = schema.errors(NmpcParameters, values)
    assert any(reason in p for p in problems), problems
    with pytest.raises(ValueError):
        schema.build(NmpcParameters, values)


def test_schema_defaults_are_the_core_defaults():
    assert NmpcParameters().nmpc_config() == NmpcConfig()
    assert {'v_max', 'v_cruise', 'd_safe', 'a_max', 'a_lat_max', 'goal_tolerance'} \
        <= schema.live_names(NmpcParameters)
    assert not {'horizon', 'dt', 'compiled', 'q_diag', 'mass', 'mode'} \
        & schema.live_names(NmpcParameters)


def test_generated_layout_header_matches_ocp():
    header = ocp.layout_header()
    defines = dict(re.findall(r'^#define (\w+) (\S+)', header, re.M))
    assert int(defines['NX']) == ocp.NX == 12 and int(defines['NU']) == ocp.NU == 4
    assert int(defines['NSBX']) == ocp.N_SOFT_BOX
    assert int(defines['NBX']) == len(ocp.BOXED_STATES) == 11
    assert float(defines['BIG']) == ocp.BIG and float(defines['DIST_EPS']) == ocp.DIST_EPS
    assert float(defines['COST_SCALE']) == ocp.COST_SCALE
    idx = re.search(r'IDXBX\[NBX\] = \{([^}]*)\}', header).group(1)
    assert [int(i) for i in idx.split(',')] == [0, 1, 2, 3, 4, 5, 6, 7, 9, 10, 11]
    soft = re.search(r'IDXBX_SOFT\[NBX\] = \{([^}]*)\}', header).group(1)
    assert [int(i) for i in soft.split(',')] == [1] * 6 + [0, 0] + [1] * 3
    source = hpipm_qp.SOURCE.read_text()
    assert f'#include "{hpipm_qp.LAYOUT_HEADER}"' in source
    for name in ('NX', 'NBX', 'NSBX', 'MAX_OBS', 'DIST_EPS', 'BIG'):   # not repeated by hand
        assert not re.search(rf'^#define {name}\b', source, re.M), name
    assert 'IDXBX[NBX] = {' not in source


@pytest.mark.skipif(shutil.which('gcc') is None, reason='needs gcc')
def test_the_header_is_built_into_the_library_and_its_key(tmp_path, monkeypatch):
    config = NmpcConfig(cache_dir=str(tmp_path))
    NmpcController(config)
    libs = sorted(tmp_path.glob('nmpc_hpipm_qp_*.so'))
    assert len(libs) == 1
    monkeypatch.setattr(ocp, 'DIST_EPS', 2.0e-6)        # a changed layout is a new build
    NmpcController(config)
    assert len(sorted(tmp_path.glob('nmpc_hpipm_qp_*.so'))) == 2


def test_without_gcc_compiled_mode_falls_back_with_one_warning(tmp_path, monkeypatch, caplog):
    monkeypatch.setattr(codegen.shutil, 'which', lambda name: None)
    with caplog.at_level('WARNING'):
        ctl = NmpcController(NmpcConfig(cache_dir=str(tmp_path / 'empty')))
    assert not ctl.compiled
    warnings = [r for r in caplog.records if r.levelname == 'WARNING']
    assert len(warnings) == 1 and 'uncompiled' in warnings[0].getMessage()
    x0 = np.zeros(12)
    x0[POSITION] = [0.0, 0.0, -2.0]          # 2 m up (NED)
    result = ctl.solve(x0, np.tile(x0, (25, 1)))
    assert result.status == NmpcStatus.OK
    np.testing.assert_allclose(result.thrust, 0.8 * 9.81 / 4, atol=1e-3)


@pytest.mark.parametrize('compiled', [False, True])
def test_live_bounds_change_the_solution(compiled, tmp_path):
    if compiled and shutil.which('gcc') is None:
        pytest.skip('needs gcc')
    ctl = NmpcController(NmpcConfig(compiled=compiled, cache_dir=str(tmp_path)))
    x0 = np.zeros(12)
    x0[POSITION] = [0.0, 0.0, -2.0]          # 2 m up (NED)
    ref = np.tile(x0, (25, 1))
    ref[:, POSITION] = [2.0, 0.0, -2.0]       # 2 m north: the plan speeds up towards it
    fast = ctl.solve(x0, ref).predicted_states[:, VELOCITY][:, 0].max()
    ctl.reset()
    ctl.set_bounds(v_max=0.2)
    slow = ctl.solve(x0, ref)
    assert fast > 0.45
    assert slow.predicted_states[:, VELOCITY][:, 0].max() < 0.2 + 0.02
    ctl.reset()
    ctl.set_bounds(v_max=5.0, d_safe=1.5)
    near = ctl.solve(x0, np.tile(x0, (25, 1)), np.array([[1.0, 0.0, -2.0]]))
    assert np.linalg.norm(near.predicted_states[-1, POSITION] - [1.0, 0.0, -2.0]) > 1.3
