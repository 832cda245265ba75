"""Who publishes a vehicle's rotor_thrusts (no rclpy): the publishers' node names, and those a
``command_source`` does not name (foreign: every command is refused while they publish)."""
from __future__ import annotations

UNKNOWN_NODE = '_NODE_NAME_UNKNOWN_'     # rmw's node name of an endpoint not yet attributed


def node_matches(source: str, name: str, namespace: str) -> bool:
    """command_source 'name' matches the node name in any namespace, '/ns/name' only there."""
    if '/' not in source:
        return source == name
    return source.rstrip('/') == (namespace.rstrip('/') + '/' + name)


def node_label(name: str, namespace: str) -> str:
    """'/ns/name'; an endpoint whose node discovery has not named yet (rmw reports
    _NODE_NAME_UNKNOWN_) is refused as foreign until it is known."""
    if name == UNKNOWN_NODE:
        return 'a node not yet discovered'
    return f"{namespace.rstrip('/')}/{name}"


def publishers(nodes: list[tuple[str, str]], source: str) -> tuple[list[str], list[str]]:
    """(every publisher, the foreign ones), sorted labels, of the publishers' (node name,
    namespace) pairs; none is foreign without a command_source ('')."""
    names = sorted(node_label(n, ns) for n, ns in nodes)
    foreign = sorted(node_label(n, ns) for n, ns in nodes
                     if source and not node_matches(source, n, ns))
    return names, foreign
