"""The order in which managed (lifecycle) nodes are brought up and taken down, as Nav2's
lifecycle manager does: configure every node in order, then activate every node in order; on
shutdown deactivate, clean up and shut down every node in reverse order. One definition for the
`lifecycle_manager` node (planner_pkg) and the demo (tools/ros_processes.bring_up). rclpy-free:
transitions are named by their lifecycle_msgs labels, states by their labels."""
from __future__ import annotations

# transition -> (the state it starts from, the state it ends in)
TRANSITIONS = {'configure': ('unconfigured', 'inactive'),
               'activate': ('inactive', 'active'),
               'deactivate': ('active', 'inactive'),
               'cleanup': ('inactive', 'unconfigured'),
               'shutdown': ('unconfigured', 'finalized')}
UP = ('configure', 'activate')
DOWN = ('deactivate', 'cleanup', 'shutdown')


def bring_up_order(names) -> list[tuple[str, str]]:
    """(node, transition) in Nav2's order: configure every node, then activate every node."""
    return [(n, t) for t in UP for n in names]


def take_down_order(names, states: dict | None = None) -> list[tuple[str, str]]:
    """(node, transition) to finalize `names` in Nav2's order: deactivate, then clean up, then
    shut down, each over the nodes in reverse order. `states` (node -> state label, default
    'active') skips the transitions a node does not need from where it is (an unconfigured
    node is only shut down; a finalized one is left alone)."""
    states = dict(states or {})
    plan = []
    for transition in DOWN:
        start, end = TRANSITIONS[transition]
        for n in reversed(list(names)):
            if states.get(n, 'active') == start:
                plan.append((n, transition))
                states[n] = end
    return plan

