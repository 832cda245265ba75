"""The planner's lockstep side (planner_steps.PlannerSteps) in milliseconds: steps wait for a
map_cloud being ingested, a re-announced step is acknowledged again, a goal far ahead is warned
of and applied at its step, a step given up is said, no ack before the first activation."""
import numpy as np

from core_pkg.lockstep import Announcement
from planner_pkg.planner_steps import PlannerSteps

MS = 1_000_000


class Node:
    """What the steps call back: records processed steps, acks and warnings (an active planner,
    unless `active` is False: configured, not yet activated)."""

    def __init__(self, active: bool = True) -> None:
        self.busy, self.processed, self.acks, self.warnings = False, [], [], []
        self.steps = PlannerSteps(self.process, self.acks.append, lambda: self.busy,
                                  self.warnings.append, self.warnings.append)
        if active:
            self.steps.activate()

    def process(self, step) -> None:
        self.processed.append(step)
        self.steps.ack(step.stamp)


def test_steps_wait_while_a_map_cloud_is_ingested_then_go_in_order():
    n = Node()
    n.busy = True
    for k in (1, 2):
        n.steps.sync.odom(k * 10 * MS, np.array([k, 0.0, 1.0]))
        n.steps.announced(Announcement.of(k * 10 * MS))
    assert n.processed == [] and n.acks == []
    n.busy = False
    n.steps.advance()
    assert [s.stamp for s in n.processed] == [10 * MS, 20 * MS]
    np.testing.assert_array_equal(n.processed[1].position, [2.0, 0.0, 1.0])
    assert n.steps.done == 20 * MS


def test_a_re_announced_step_is_acknowledged_again_not_processed_again():
    n = Node()
    n.steps.sync.odom(10 * MS, np.zeros(3))
    n.steps.announced(Announcement.of(10 * MS))
    n.steps.announced(Announcement.of(10 * MS))
    assert len(n.processed) == 1 and n.acks == [10 * MS, 10 * MS]


def test_a_goal_far_ahead_is_warned_of_and_applied_at_its_step():
    n = Node()
    n.steps.sync.odom(10 * MS, np.zeros(3))
    n.steps.announced(Announcement.of(10 * MS))
    n.steps.goal(30_000 * MS, np.array([5.0, 0.0, 1.0]))        # 30 s ahead of the simulation
    assert len(n.warnings) == 1 and '30 s ahead' in n.warnings[0]
    n.steps.sync.odom(30_000 * MS, np.zeros(3))
    n.steps.announced(Announcement.of(30_000 * MS))
    assert [len(s.goals) for s in n.processed] == [0, 1]


def test_a_step_that_waits_for_the_map_is_said_and_an_incomplete_one_given_up():
    n = Node()
    n.steps.announced(Announcement.of(10 * MS, map_cloud=(5 * MS, 1)))
    assert n.warnings and 'map_cloud stamped 5000000 ns' in n.warnings[-1]
    n.steps.sync.map(5 * MS)
    n.steps.sync.odom(20 * MS, np.zeros(3))                    # step 10 ms never gets its odom
    n.steps.announced(Announcement.of(20 * MS))
    assert [s.stamp for s in n.processed] == [20 * MS]
    assert 'step at 10000000 ns' in n.warnings[-1]


def test_no_step_is_acknowledged_before_the_first_activation():
    """A configured planner processes the paused simulator's step 0 (and its re-announcements)
    but acknowledges nothing before its first activation, which acknowledges the step once (the
    node plans as part of it first): every ack of step 0 is the same, whatever the timing."""
    n = Node(active=False)
    n.steps.sync.odom(0, np.zeros(3))
    for _ in range(3):
        n.steps.announced(Announcement.of(0))
    assert len(n.processed) == 1 and n.acks == []
    assert n.steps.activate() is True and n.acks == []       # the node acks it (planned or not)
    n.steps.ack(0)
    n.steps.announced(Announcement.of(0))
    assert n.acks == [0, 0]
    assert n.steps.activate() is False                       # re-activation: nothing held


def test_a_first_activation_before_any_step_acknowledges_each_step_once_processed():
    n = Node(active=False)
    assert n.steps.activate() is False
    n.steps.sync.odom(0, np.zeros(3))
    n.steps.announced(Announcement.of(0))
    assert n.acks == [0]
