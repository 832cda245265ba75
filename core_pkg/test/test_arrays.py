"""The sort-based set helpers give exactly numpy's set results."""
import numpy as np
import pytest

from core_pkg.geometry.arrays import merge_unique, sorted_unique


@pytest.mark.parametrize('n', [0, 1, 2, 7, 5000])
def test_sorted_unique_and_merge_unique_equal_numpy(n):
    rng = np.random.default_rng(n)
    a = rng.integers(-50, 50, n).astype(np.int64)
    assert np.array_equal(sorted_unique(a), np.unique(a))
    b = rng.integers(-80, 20, n // 2 + 1)
    ua, ub = np.unique(a), np.unique(b)
    assert np.array_equal(merge_unique(ua, ub), np.union1d(ua, ub))
    f = rng.random(n).round(2)
    assert np.array_equal(sorted_unique(f), np.unique(f))
