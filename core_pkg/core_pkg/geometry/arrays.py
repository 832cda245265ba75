"""Array helpers for the hot paths of map upkeep and line of sight.

Why: numpy 2.x's ``np.unique`` of a 1-D integer array hashes the values before sorting the
distinct ones; on the int64 voxel keys and flat cell indices used here that is 10-80x slower
than one sort and a mask (0.48 s vs 0.006 s for 5e5 random int64 keys, numpy 2.5), and
``np.union1d`` calls it too. Results are identical: the sorted distinct values.
"""
from __future__ import annotations

import numpy as np


def sorted_unique(a: np.ndarray) -> np.ndarray:
    """The sorted distinct values of a 1-D array (``np.unique(a)``)."""
    s = np.sort(np.asarray(a).ravel())
    if len(s) < 2:
        return s
    keep = np.empty(len(s), dtype=bool)
    keep[0] = True
    np.not_equal(s[1:], s[:-1], out=keep[1:])
    return s[keep]


def merge_unique(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """The sorted distinct values of two sorted 1-D arrays (``np.union1d``); the stable sort of
    their concatenation is a merge of two runs."""
    s = np.sort(np.concatenate([a, b]), kind='stable')
    if len(s) < 2:
        return s
    keep = np.empty(len(s), dtype=bool)
    keep[0] = True
    np.not_equal(s[1:], s[:-1], out=keep[1:])
    return s[keep]
