"""The parameters of `lifecycle_manager` (rclpy-free schema, as every node's)."""
from __future__ import annotations

from dataclasses import dataclass

from core_pkg.schema import param


@dataclass(frozen=True)
class LifecycleManagerParameters:
    """Which managed nodes to bring up, in which order (Nav2's lifecycle manager's names)."""

    node_names: tuple = param(('hlt_planner', 'nmpc_controller'), 'managed nodes (names '
                              "relative to the manager's namespace), configured in this order, "
                              'then activated in this order', size=None, element=str)
    autostart: bool = param(True, 'bring the nodes up at start (false: nothing to do)')
    transition_timeout: float = param(600.0, 'wall time to wait for each node and transition '
                                      '(the NMPC compiles its solver at configure)', 's',
                                      low=0.0, low_open=True)


def bring_up_order(names) -> list[tuple[str, str]]:
    """(node, transition) in Nav2's order: configure every node, then activate every node."""
    return ([(n, 'configure') for n in names] + [(n, 'activate') for n in names])
