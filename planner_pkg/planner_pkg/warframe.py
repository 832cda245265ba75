"""Reader of Moving AI ``.3dscen`` scenario files (Warframe 3D voxel benchmark)."""
from __future__ import annotations

from pathlib import Path
from dataclasses import dataclass

import numpy as np


@dataclass(frozen=True)
class Scenario:
    """One problem: start/goal cells and the optimal 26-neighbour length (no corner cutting)."""
    index: int
    start: tuple
    goal: tuple
    length: float
    ratio: float


def load_scenarios(path: str | Path) -> list[Scenario]:
    """All scenarios of a ``.3dscen`` file, in file order (index = 0-based problem number)."""
    with open(path) as f:
        lines = f.read().split('\n')
    out = []
    for line in lines[2:]:
        parts = line.split()
        if len(parts) < 8:
            continue
        v = [int(p) for p in parts[:6]]
        out.append(Scenario(len(out), tuple(v[:3]), tuple(v[3:6]), float(parts[6]),
                            float(parts[7])))
    return out


def sample_scenarios(scenarios: list[Scenario], n: int, seed: int) -> list[Scenario]:
    """``n`` distinct scenarios drawn uniformly with ``numpy.random.default_rng(seed)``, sorted
    by index."""
    rng = np.random.default_rng(seed)
    idx = rng.choice(len(scenarios), size=min(n, len(scenarios)), replace=False)
    return [scenarios[i] for i in sorted(idx)]
