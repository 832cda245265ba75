"""The planner's lockstep ordering (core_pkg.lockstep.PlannerSync): the same publications in
any arrival order give the same steps, each with the cloud its sim_status names and the goals
due at it."""
import itertools

import numpy as np

from core_pkg.lockstep import Announcement, PlannerSync

DT = 50_000_000


def publications(steps=9, cloud_every=4):
    """What a lockstep simulator publishes per step: [(topic, stamp, payload)] in its order."""
    out, newest = [], 0
    for k in range(1, steps + 1):
        t = k * DT
        step = []
        if k % cloud_every == 1:
            newest = t
            step.append(('cloud', t, np.full((2, 3), float(k))))
        step.append(('odom', t, np.array([k, 0.0, 2.0])))
        step.append(('status', t, newest or None))    # None: no cloud published yet
        out.append(step)
    return out


def feed(sync, item, log):
    topic, stamp, payload = item
    if topic == 'status':       # sim_status: the odometry of its own step, the cloud `payload`
        sync.status(Announcement(stamp, stamp, payload))
    else:
        getattr(sync, topic)(stamp, payload)
    for step in sync.ready():
        log.append((step.stamp, step.position.tolist(),
                    [(t, p.tolist(), o.tolist()) for t, p, o in step.clouds],
                    [(t, g.tolist()) for t, g in step.goals], step.skipped))


def run(order):
    sync, log = PlannerSync(), []
    feed(sync, ('goal', 3 * DT, np.array([20.0, 15.0, 6.0])), log)
    for step in publications():
        for item in order(step):
            feed(sync, item, log)
    return log


def test_arrival_order_does_not_change_the_steps():
    reference = run(lambda step: step)
    assert [s[0] for s in reference] == [k * DT for k in range(1, 10)]
    assert reference[2][3] == [(3 * DT, [20.0, 15.0, 6.0])]          # the goal at its step
    assert [len(s[2]) for s in reference] == [1, 0, 0, 0, 1, 0, 0, 0, 1]
    assert reference[4][2][0][2] == [5.0, 0.0, 2.0]                  # sensed from odom 5
    for perm in itertools.permutations(range(3)):
        def order(step, perm=perm):
            return [step[i] for i in perm if i < len(step)]
        assert run(order) == reference, perm


def test_late_cloud_holds_the_step_and_all_later_ones():
    sync, log = PlannerSync(), []
    pubs = publications()
    cloud = pubs[0][0]
    for item in pubs[0][1:] + pubs[1]:
        feed(sync, item, log)
    assert log == []                      # step 1 names a cloud not here yet: nothing released
    feed(sync, cloud, log)
    assert [s[0] for s in log] == [DT, 2 * DT]


def test_a_step_whose_odometry_never_comes_is_skipped_and_reannounced_steps_ignored():
    sync, log = PlannerSync(), []
    pubs = publications()
    feed(sync, pubs[0][0], log)           # cloud 1
    feed(sync, pubs[0][2], log)           # status 1 without odom 1
    for item in pubs[1]:
        feed(sync, item, log)
    assert [s[0] for s in log] == [2 * DT] and log[0][4] == [DT]
    assert len(log[0][2]) == 1            # the cloud of step 1 is not lost
    feed(sync, pubs[1][-1], log)          # sim_status 2 again (a paused simulator)
    assert len(log) == 1


def test_zero_stamped_goal_is_applied_at_the_next_step():
    sync, log = PlannerSync(), []
    for item in publications()[0]:
        feed(sync, item, log)
    feed(sync, ('goal', 0, np.array([1.0, 2.0, 3.0])), log)
    for item in publications()[1]:
        feed(sync, item, log)
    assert log[0][3] == [] and log[1][3] == [(0, [1.0, 2.0, 3.0])]


def test_a_cloud_of_step_0_is_waited_for():
    """A lockstep simulator stamps its first step 0: sim_status 0 names the cloud stamped 0
    (obstacles_count 1), which is not the same as "no cloud yet" (None)."""
    sync, log = PlannerSync(), []
    feed(sync, ('odom', 0, np.array([0.0, 0.0, 2.0])), log)
    feed(sync, ('status', 0, 0), log)
    assert log == []                                   # the cloud of step 0 is still missing
    feed(sync, ('cloud', 0, np.ones((1, 3))), log)
    assert [s[0] for s in log] == [0] and len(log[0][2]) == 1
    sync2, log2 = PlannerSync(), []
    feed(sync2, ('odom', 0, np.array([0.0, 0.0, 2.0])), log2)
    feed(sync2, ('status', 0, None), log2)             # no cloud published: nothing to wait for
    assert [s[0] for s in log2] == [0] and log2[0][2] == []


def test_a_step_waits_for_the_map_its_status_names():
    """sim_status names the latched map_cloud (map_stamp, map_count > 0): the step is released
    only once that map is handled, so a map arriving after the step's odometry and sim_status
    (a loaded machine) is still part of the step; an older map does not count, and a status
    that names no map waits for none."""
    sync, log = PlannerSync(), []
    feed(sync, ('odom', 0, np.array([0.0, 0.0, 2.0])), log)
    sync.status(Announcement(0, 0, None, 0))
    assert list(sync.ready()) == []                    # the map of step 0 is not in yet
    sync.map(0)
    assert [s.stamp for s in sync.ready()] == [0]
    sync.odom(DT, np.array([0.1, 0.0, 2.0]))
    sync.status(Announcement(DT, DT, None, DT))         # a newer map was published at step 1
    sync.map(0)
    assert list(sync.ready()) == []
    sync.map(DT)
    assert [s.stamp for s in sync.ready()] == [DT]
    sync.odom(2 * DT, np.array([0.2, 0.0, 2.0]))
    sync.status(Announcement(2 * DT, 2 * DT))
    assert [s.stamp for s in sync.ready()] == [2 * DT]
