"""Fixtures of the planner tests: a seeded generator (the Warframe maps: the repository's
conftest.py, `warframe_dir` and `load_map`)."""
import numpy as np
import pytest


@pytest.fixture
def rng():
    return np.random.default_rng(12345)
