"""Who may command the rotors (sim.command_sources, no ROS): labels of the publishers, the
foreign ones for a command_source given by node name (any namespace) or full name."""
from sim_pkg.sim.command_sources import UNKNOWN_NODE, publishers


def test_without_a_command_source_no_publisher_is_foreign():
    nodes = [('nmpc_controller', '/drone1'), ('teleop', '/')]
    assert publishers(nodes, '') == (['/drone1/nmpc_controller', '/teleop'], [])


def test_a_bare_name_matches_in_any_namespace_a_full_name_only_there():
    nodes = [('nmpc_controller', '/drone1'), ('nmpc_controller', '/drone2'), ('teleop', '/')]
    assert publishers(nodes, 'nmpc_controller')[1] == ['/teleop']
    assert publishers(nodes, '/drone1/nmpc_controller')[1] == ['/drone2/nmpc_controller',
                                                                '/teleop']


def test_a_publisher_not_yet_discovered_is_foreign_until_named():
    names, foreign = publishers([(UNKNOWN_NODE, '/')], 'nmpc_controller')
    assert names == foreign == ['a node not yet discovered']
