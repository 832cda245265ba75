"""The parameters of `lifecycle_manager` (rclpy-free schema, as every node's); the order of its
transitions is core_pkg.lifecycle's."""
from __future__ import annotations

from dataclasses import dataclass

from core_pkg.schema import param


@dataclass(frozen=True)
class LifecycleManagerParameters:
    """Which managed nodes to bring up and take down, in which order (Nav2's names)."""

    node_names: tuple = param(('hlt_planner', 'nmpc_controller'), 'managed nodes (names '
                              "relative to the manager's namespace), configured in this order, "
                              'then activated in this order; taken down in reverse order',
                              size=None, element=str)
    autostart: bool = param(True, 'bring the nodes up at start (false: only take them down '
                            'on shutdown)')
    transition_timeout: float = param(600.0, 'wall time to wait for each node and transition '
                                      '(the NMPC compiles its solver at configure)', 's',
                                      low=0.0, low_open=True)
    take_down_timeout: float = param(10.0, 'on SIGINT / SIGTERM: wall time to wait for each '
                                     'deactivate, cleanup and shutdown (a node that is gone '
                                     'is skipped at once)', 's', low=0.0, low_open=True)
