"""Both solver paths of the NMPC core: compiled (generated C + our HPIPM driver; needs gcc,
builds in a few seconds into a per-session cache) and uncompiled (CasADi's virtual machine and
its hpipm interface). The closed-loop scenarios live beside the benchmark that flies them
(mpc_pkg/benchmarks/nmpc_scenarios.py): they need the simulator, which the package does not."""
import shutil
import sys
from pathlib import Path

import pytest

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / 'benchmarks'))

from mpc_pkg.nmpc_config import NmpcConfig


@pytest.fixture(scope='session', params=['compiled', 'uncompiled'])
def nmpc_config(request, tmp_path_factory):
    if request.param == 'uncompiled':
        return NmpcConfig(compiled=False)
    if shutil.which('gcc') is None:
        pytest.skip('compiled mode needs gcc')
    return NmpcConfig(cache_dir=str(tmp_path_factory.mktemp('nmpc_cache')))
