"""One style for the whole repository: ruff with the root ruff.toml (pycodestyle, pyflakes,
single quotes, lines <= 100, absolute imports only)."""
import shutil
import subprocess
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parent.parent


def test_ruff_finds_nothing():
    ruff = shutil.which('ruff')
    if ruff is None:
        pytest.fail('ruff is not installed (tools/requirements-*.txt pin it)')
    run = subprocess.run([ruff, 'check', '--no-cache', str(REPO)], capture_output=True,
                         text=True, cwd=REPO)
    assert run.returncode == 0, run.stdout + run.stderr
