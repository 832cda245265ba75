"""Small pieces shared by the grid searches (result record, path reconstruction)."""
from __future__ import annotations

from dataclasses import dataclass, field


@dataclass
class SearchResult:
    """Outcome of one search on a SearchGrid.

    ``path``: flat nodes from start to goal (None if no path was found), ``cost``: its
    length in cells of that grid, ``status``: 'found' | 'no_path' | 'timeout'.
    """
    path: list = None
    cost: float = float('inf')
    status: str = 'no_path'
    expansions: int = 0
    los_checks: int = 0
    extra: dict = field(default_factory=dict)

    @property
    def found(self) -> bool:
        return self.path is not None


def reconstruct(parent: dict, start: int, goal: int) -> list:
    """Follow parent pointers from goal back to start; returns the node list start..goal."""
    path = [goal]
    n = goal
    while n != start:
        n = parent[n]
        path.append(n)
    path.reverse()
    return path
