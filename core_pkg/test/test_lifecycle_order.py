"""core_pkg.lifecycle: Nav2's lifecycle manager's order (nav2_lifecycle_manager: configure and
activate over node_names in order; deactivate, cleanup and shutdown over them in reverse)."""
from core_pkg.lifecycle import TRANSITIONS, bring_up_order, take_down_order


def test_bring_up_configures_every_node_then_activates_every_node():
    assert bring_up_order(['a', 'b', 'c']) == [
        ('a', 'configure'), ('b', 'configure'), ('c', 'configure'),
        ('a', 'activate'), ('b', 'activate'), ('c', 'activate')]


def test_take_down_of_active_nodes_is_the_reverse_order_per_transition():
    assert take_down_order(['a', 'b']) == [
        ('b', 'deactivate'), ('a', 'deactivate'), ('b', 'cleanup'), ('a', 'cleanup'),
        ('b', 'shutdown'), ('a', 'shutdown')]


def test_take_down_starts_each_node_from_its_state():
    # a bring-up stopped after configuring a: a is inactive, b unconfigured, c finalized
    states = {'a': 'inactive', 'b': 'unconfigured', 'c': 'finalized'}
    assert take_down_order(['a', 'b', 'c'], states) == [
        ('a', 'cleanup'), ('b', 'shutdown'), ('a', 'shutdown')]
    assert states == {'a': 'inactive', 'b': 'unconfigured', 'c': 'finalized'}   # not changed


def test_each_planned_transition_starts_where_the_previous_left_the_node():
    for states in ({}, {'a': 'active', 'b': 'inactive'}, {'a': 'unconfigured'}):
        now = {n: states.get(n, 'active') for n in 'ab'}
        for name, transition in take_down_order('ab', states):
            start, end = TRANSITIONS[transition]
            assert now[name] == start, (states, name, transition)
            now[name] = end
        assert now == {'a': 'finalized', 'b': 'finalized'}
    now = {'a': 'unconfigured', 'b': 'unconfigured'}
    for name, transition in bring_up_order('ab'):
        assert now[name] == TRANSITIONS[transition][0]
        now[name] = TRANSITIONS[transition][1]
    assert now == {'a': 'active', 'b': 'active'}
