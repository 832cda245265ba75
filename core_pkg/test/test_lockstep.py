"""The lockstep protocol (core_pkg.lockstep, docs/lockstep.md) for every order of arrival: the
inputs of a step in any order, map after odometry, ack before path, a lost sim_status, a
re-announced step, a restarted node, a silent vehicle, odometry older than the step."""
from itertools import permutations

import numpy as np
import pytest

from core_pkg.lockstep import (Ack, Action, Announcement, ControllerGate, PlannerSync,
                               StepRound, Verdict)

MS = 1_000_000          # ns
DT = 10 * MS            # one step


def step(k, odom=None, cloud=None, map_stamp=None, imu=None, origin=None):
    """sim_status k: odometry of step `odom` (default k), cloud / map / imu of those steps."""
    t = k * DT

    def pair(j):
        return (0, 0) if j is None else (j * DT, 1)
    return Announcement.of(t, pair(k if odom is None else odom), pair(cloud), pair(map_stamp),
                           pair(imu), origin)


# --- Announcement / Ack ----------------------------------------------------------------------
def test_an_announcement_names_only_what_was_published():
    a = Announcement.of(50, (40, 3), (0, 0), (0, 2), (0, 0), (1.0, 2.0, 3.0))
    assert (a.stamp, a.odom, a.obstacles, a.map, a.imu) == (50, 40, None, 0, None)
    assert a.sensor_origin == (1.0, 2.0, 3.0)
    # a sender without odom_count: the odometry of the step itself
    assert Announcement.of(70).odom == 70


def test_an_ack_without_paths_names_none():
    assert Ack.of(30, 0, 0).path_stamp is None
    assert Ack.of(30, 2, 20).path_stamp == 20


# --- the planner -----------------------------------------------------------------------------
def planner_events(k, position, cloud=None, map_stamp=None):
    out = [('odom', k * DT, position), ('status', step(k, cloud=cloud, map_stamp=map_stamp))]
    if cloud is not None:
        out.append(('cloud', cloud * DT, np.full((1, 3), float(cloud))))
    if map_stamp is not None:
        out.append(('map', map_stamp * DT))
    return out


def feed(sync, event):
    kind, *args = event
    getattr(sync, kind)(*args)


@pytest.mark.parametrize('order', list(permutations(range(4))))
def test_planner_step_is_the_same_in_every_order_of_its_inputs(order):
    """odom, sim_status, cloud and map of step 0 in all 24 orders: one step, released only when
    the last of them is in (map after odometry included), with the cloud and its origin."""
    events = planner_events(0, np.array([1.0, 2.0, 3.0]), cloud=0, map_stamp=0)
    sync = PlannerSync()
    released = []
    for n, i in enumerate(order):
        feed(sync, events[i])
        released += list(sync.ready())
        assert bool(released) == (n == 3)
    (s,) = released
    assert s.stamp == 0 and s.position.tolist() == [1.0, 2.0, 3.0]
    assert [(t, origin.tolist()) for t, _pts, origin in s.clouds] == [(0, [1.0, 2.0, 3.0])]


def test_planner_takes_the_cloud_origin_sim_status_names():
    sync = PlannerSync()
    sync.odom(0, np.zeros(3))
    sync.cloud(0, np.ones((2, 3)))
    sync.status(step(0, cloud=0, origin=(5.0, 6.0, 7.0)))
    (s,) = sync.ready()
    assert s.clouds[0][2].tolist() == [5.0, 6.0, 7.0]


def test_planner_waits_for_the_named_odometry_not_one_stamped_t_k():
    """Odometry latency: step 3 names the odometry of step 1, step 4 names it again (no new
    odometry): both are released with that position."""
    sync = PlannerSync()
    sync.odom(1 * DT, np.array([1.0, 0.0, 0.0]))
    sync.status(step(3, odom=1))
    sync.status(step(4, odom=1))
    assert [(s.stamp, s.position[0]) for s in sync.ready()] == [(3 * DT, 1.0), (4 * DT, 1.0)]


def test_planner_re_announced_step_is_not_released_again():
    sync = PlannerSync()
    sync.odom(0, np.zeros(3))
    assert sync.status(step(0))
    assert len(list(sync.ready())) == 1
    sync.odom(0, np.zeros(3))
    assert not sync.status(step(0))
    assert list(sync.ready()) == []


def test_planner_lost_sim_status_skips_nothing_it_can_still_do():
    """sim_status 1 lost: step 2 is released when complete; odometry 1 is dropped with it."""
    sync = PlannerSync()
    sync.odom(0, np.zeros(3))
    sync.status(step(0))
    assert [s.stamp for s in sync.ready()] == [0]
    sync.odom(1 * DT, np.ones(3))
    sync.odom(2 * DT, 2 * np.ones(3))
    sync.status(step(2))
    (s,) = sync.ready()
    assert s.stamp == 2 * DT and s.position[0] == 2.0 and s.skipped == []


def test_planner_step_without_its_odometry_is_skipped_once_a_later_one_is_complete():
    sync = PlannerSync()
    sync.status(step(0))
    sync.odom(1 * DT, np.ones(3))
    sync.status(step(1))
    (s,) = sync.ready()
    assert s.stamp == DT and s.skipped == [0]


def test_planner_applies_goals_at_their_step_in_arrival_order():
    sync = PlannerSync()
    sync.goal(2 * DT, np.array([2.0, 0.0, 0.0]))
    sync.goal(0, np.array([0.0, 0.0, 0.0]))       # zero: the next step
    sync.goal(0, np.array([9.0, 0.0, 0.0]))
    for k in range(3):
        sync.odom(k * DT, np.zeros(3))
        sync.status(step(k))
    goals = [[g[0] for _t, g in s.goals] for s in sync.ready()]
    assert goals == [[0.0, 9.0], [], [2.0]]


def test_planner_waits_for_a_map_that_arrives_after_the_odometry():
    sync = PlannerSync()
    sync.odom(0, np.zeros(3))
    sync.status(step(0, map_stamp=0))
    assert list(sync.ready()) == []
    sync.map(0)
    assert [s.stamp for s in sync.ready()] == [0]


# --- the NMPC --------------------------------------------------------------------------------
def gate_events(k, acks=True, path=None, cloud=None, map_stamp=None, imu=None):
    """The NMPC's inputs of step k; `path`: the planner publishes a path stamped k in it."""
    out = [('odom', k * DT, f'odom{k}'),
           ('announce', step(k, cloud=cloud, map_stamp=map_stamp, imu=imu))]
    if cloud is not None:
        out.append(('obstacles', cloud * DT))
    if map_stamp is not None:
        out.append(('map_handled', map_stamp * DT))
    if imu is not None:
        out.append(('imu_received', imu * DT))
    if acks:
        count = 1 if path is not None else 0
        out.append(('acknowledged', Ack(k * DT, count, None if path is None else path * DT)))
    if path is not None:
        out.append(('path_received', path * DT))
    return out


def run_gate(gate, events, now=0.0, timeout=3.0):
    verdicts = []
    for e in events:
        feed(gate, e)
        verdicts.append(gate.poll(now, timeout)[0])
    return verdicts


@pytest.mark.parametrize('order', list(permutations(range(6))))
def test_nmpc_solves_a_step_once_all_six_inputs_are_in_in_any_order(order):
    """odom, sim_status, cloud, map, the ack and the path it names (ack before path and after)
    in all 720 orders: SOLVE exactly when the last one is in, with the named odometry."""
    events = gate_events(0, path=0, cloud=0, map_stamp=0)
    gate = ControllerGate(expect_acks=True)
    verdicts = run_gate(gate, [events[i] for i in order])
    assert verdicts[-1] == Verdict.SOLVE
    assert Verdict.SOLVE not in verdicts[:-1]
    assert gate.step_odom() == 'odom0'
    assert gate.solved().stamp == 0


def _flown_step_0(path_data='P0'):
    """A gate that flew step 0 on the planner's path of step 0 (taken, smoothed, solved)."""
    gate = ControllerGate(expect_acks=True)
    for e in gate_events(0, path=0):
        feed(gate, e)
    gate.path_received(0, path_data)
    assert gate.take_path() == path_data
    assert gate.poll(0.0, 3.0)[0] == Verdict.SOLVE
    gate.solved()
    return gate


@pytest.mark.parametrize('order', list(permutations(range(4))))
def test_nmpc_step_k_flies_by_the_ack_of_step_k_minus_1_in_any_order(order):
    """Step 1's odometry, sim_status, the planner's ack of step 1 and the new path it names in
    all 24 orders: solved as soon as its odometry and sim_status are in (on the ack of step 0),
    always without the new path, which step 2 takes up (once)."""
    gate = _flown_step_0()
    events = [('odom', DT, 'odom1'), ('announce', step(1)),
              ('acknowledged', Ack(DT, 2, DT)), ('path_received', DT, 'P1')]
    verdicts, taken = [], []
    for i in order:
        feed(gate, events[i])
        verdicts.append(gate.poll(0.0, 3.0)[0])
        taken.append(gate.take_path())
    ready = max(order.index(0), order.index(1))          # odometry and sim_status both in
    assert verdicts[ready:] == [Verdict.SOLVE] * (4 - ready)
    assert Verdict.SOLVE not in verdicts[:ready]
    assert taken == [None] * 4 and gate.step_odom() == 'odom1'
    gate.solved()
    gate.odom(2 * DT, 'odom2')
    gate.announce(step(2))
    assert gate.governing_ack().stamp == DT
    assert gate.take_path() == 'P1' and gate.take_path() is None
    assert gate.poll(0.0, 3.0)[0] == Verdict.SOLVE


@pytest.mark.parametrize('order', list(permutations(range(5))))
def test_nmpc_a_step_acknowledged_twice_counts_by_the_ack_naming_the_newer_path(order):
    """A planner re-acknowledges the step it processed last when it plans as part of it (at
    activation: 'step processed' without a goal, then the path). Both acks of step 0 and its
    other inputs in all 120 orders (the reverse one a replay sorted by bytes produced: ack with
    the path first): step 0 flies the path of step 0, from the odometry of step 0, once."""
    gate = ControllerGate(expect_acks=True)
    events = [('odom', 0, 'odom0'), ('announce', step(0)), ('acknowledged', Ack(0, 0)),
              ('acknowledged', Ack(0, 1, 0)), ('path_received', 0, 'P0')]
    for i in order:
        feed(gate, events[i])
    assert gate.governing_ack() == Ack(0, 1, 0)
    assert gate.take_path() == 'P0' and gate.path_odom() == 'odom0'
    assert gate.poll(0.0, 3.0)[0] == Verdict.SOLVE
    gate.solved()
    for e in gate_events(1, acks=False):
        feed(gate, e)
    assert gate.governing_ack() == Ack(0, 1, 0) and gate.take_path() is None


def test_nmpc_step_waits_for_the_ack_of_the_step_before():
    gate = _flown_step_0()
    for e in gate_events(1, acks=False):
        feed(gate, e)
    assert gate.poll(0.0, 3.0)[0] == Verdict.SOLVE       # on the ack of step 0
    gate.solved()
    for e in gate_events(2, acks=False):
        feed(gate, e)
    assert gate.poll(0.0, 3.0) == (Verdict.WAIT, ['planner step_ack'])   # no ack of step 1
    gate.acknowledged(Ack(DT, 1, 0))
    assert gate.poll(0.0, 3.0)[0] == Verdict.SOLVE


def test_nmpc_waits_for_the_path_the_ack_of_the_step_before_names():
    gate = _flown_step_0()
    gate.acknowledged(Ack(DT, 2, DT))                   # step 1 planned a new path
    for e in gate_events(1, acks=False) + gate_events(2, acks=False):
        feed(gate, e)
        if e[0] == 'announce' and e[1].stamp == DT:
            assert gate.poll(0.0, 3.0)[0] == Verdict.SOLVE
            gate.solved()
    assert gate.poll(0.0, 3.0) == (Verdict.WAIT, ['planned_path'])
    assert gate.take_path() is None
    gate.path_received(DT, 'P1')
    assert gate.take_path() == 'P1'
    assert gate.poll(0.0, 3.0, smoothing=True) == (Verdict.WAIT, ['path smoothing'])
    assert gate.poll(0.0, 3.0)[0] == Verdict.SOLVE


def test_nmpc_waits_for_the_imu_only_when_it_is_published_and_read():
    gate = ControllerGate(expect_acks=False)
    run_gate(gate, gate_events(0, acks=False, imu=0)[:2])
    assert gate.missing() == []                     # an NMPC without an imu input
    gate = ControllerGate(expect_acks=False, uses_imu=True)
    run_gate(gate, gate_events(0, acks=False)[:2])
    assert gate.missing() == []                     # none published
    gate = ControllerGate(expect_acks=False, uses_imu=True)
    run_gate(gate, gate_events(0, acks=False, imu=0)[:2])
    assert gate.missing() == ['imu']
    gate.imu_received(0)
    assert gate.poll(0.0, 3.0)[0] == Verdict.SOLVE


def test_nmpc_path_being_smoothed_holds_the_step():
    gate = ControllerGate(expect_acks=True)
    run_gate(gate, gate_events(0, path=0))
    assert gate.poll(0.0, 3.0, smoothing=True) == (Verdict.WAIT, ['path smoothing'])
    assert gate.poll(0.0, 3.0, smoothing=False)[0] == Verdict.SOLVE


def test_nmpc_solves_steps_without_a_new_odometry():
    """Latency / rate / outage: step 2 names the odometry of step 1 again; it is solved with
    it, not waited for."""
    gate = ControllerGate(expect_acks=False)
    gate.odom(DT, 'odom1')
    gate.announce(step(1))
    assert gate.poll(0.0, 3.0)[0] == Verdict.SOLVE
    gate.solved()
    gate.announce(step(2, odom=1))
    assert gate.poll(0.0, 3.0)[0] == Verdict.SOLVE and gate.step_odom() == 'odom1'


def test_nmpc_re_announced_step_is_answered_again_not_solved_again():
    gate = ControllerGate(expect_acks=False)
    run_gate(gate, gate_events(0, acks=False))
    gate.solved()
    assert gate.announce(step(0)) is True           # answer again (same command)
    assert gate.poll(0.0, 3.0)[0] == Verdict.IDLE
    assert gate.announce(step(1)) is False


def test_nmpc_lost_sim_status_is_a_step_it_never_sees():
    """sim_status 1 lost: step 2 is solved next (the simulator re-announces step 1 if it was
    waiting for it; here it was not)."""
    gate = ControllerGate(expect_acks=False)
    run_gate(gate, gate_events(0, acks=False))
    gate.solved()
    gate.odom(DT, 'odom1')
    run_gate(gate, gate_events(2, acks=False))
    assert gate.step_odom() == 'odom2' and gate.solved().stamp == 2 * DT


def test_nmpc_ack_times_out_once_then_goes_on_without_the_planner():
    gate = ControllerGate(expect_acks=True)
    run_gate(gate, gate_events(0, acks=False))
    assert gate.poll(1.0, 3.0) == (Verdict.WAIT, ['planner step_ack'])
    assert gate.poll(2.9, 3.0) == (Verdict.WAIT, ['planner step_ack'])   # waiting since 0
    assert gate.poll(3.0, 3.0)[0] == Verdict.TIMEOUT and gate.timeouts == 1
    gate.solved()
    run_gate(gate, gate_events(1, acks=False), now=10.0)
    assert gate.poll(10.0, 3.0)[0] == Verdict.SOLVE            # no more waiting for it
    gate.solved()
    run_gate(gate, gate_events(2, acks=False), now=11.0)
    gate.acknowledged(Ack(2 * DT))
    assert gate.expect_acks                                    # it acknowledges again


def test_nmpc_restarted_after_a_replan_joins_with_the_latched_path():
    """The planner published two paths (steps 0 and 5); a new NMPC gets only the latched one
    (stamp 5) and an ack of step 9 that counts two: the step is complete at once."""
    gate = ControllerGate(expect_acks=True)
    gate.path_received(5 * DT)
    gate.odom(9 * DT, 'odom9')
    gate.announce(step(9))
    gate.acknowledged(Ack(9 * DT, 2, 5 * DT))
    assert gate.poll(0.0, 3.0)[0] == Verdict.SOLVE


def test_nmpc_waits_for_a_path_announced_by_the_ack_before_it_arrives():
    gate = ControllerGate(expect_acks=True)
    gate.path_received(5 * DT)                      # the old path
    gate.odom(9 * DT, 'odom9')
    gate.announce(step(9))
    gate.acknowledged(Ack(9 * DT, 3, 9 * DT))      # names the path of step 9
    assert gate.poll(0.0, 3.0) == (Verdict.WAIT, ['planned_path'])
    gate.path_received(9 * DT)
    assert gate.poll(0.0, 3.0)[0] == Verdict.SOLVE


def test_nmpc_an_ack_without_path_stamp_wants_any_path():
    gate = ControllerGate(expect_acks=True)
    run_gate(gate, gate_events(0))
    gate.acknowledged(Ack.of(0, 1, 0))
    assert gate.missing() == ['planned_path']
    gate.path_received(0)
    assert gate.missing() == []


def test_nmpc_without_any_odometry_waits_beyond_the_timeout():
    gate = ControllerGate(expect_acks=False)
    gate.announce(step(0))
    assert gate.poll(0.0, 1.0)[0] == Verdict.WAIT
    assert gate.poll(99.0, 1.0) == (Verdict.WAIT, ['odom'])


def test_nmpc_an_older_ack_does_not_replace_a_newer_one():
    gate = ControllerGate(expect_acks=True)
    gate.acknowledged(Ack(5 * DT, 1, 5 * DT))
    gate.acknowledged(Ack(3 * DT, 0))
    assert gate.ack.stamp == 5 * DT


# --- the simulator ---------------------------------------------------------------------------
def test_round_steps_when_every_vehicle_answered():
    r = StepRound(['a', 'b'])
    assert not r.answer(1)
    assert r.missing() == [0]
    assert r.answer(0) and r.complete
    r.next_step()
    assert r.missing() == [0, 1]


def test_round_a_silent_vehicle_is_only_re_announced():
    """Before a vehicle's first command the step is repeated, never counted late or held."""
    r = StepRound(['a', 'b'])
    r.answer(0)
    assert r.watch(100.0, 0.0, 0.0, 0.5, 10.0) == Action.REPEAT
    assert r.timeouts == [0, 0] and r.holds == [0, 0]
    assert r.silent() == [1]
    # without waiting for the first command it is late, then given up
    assert r.watch(1.0, 0.0, 0.0, 0.5, 10.0, wait_first=False) == Action.LATE
    assert r.watch(10.0, 9.0, 0.0, 0.5, 10.0, wait_first=False) == Action.GIVE_UP
    assert r.timeouts == [0, 1] and r.holds == [0, 1]


def test_round_late_is_counted_once_per_step_and_given_up_after_give_up():
    r = StepRound([''])
    r.answer(0)
    r.next_step()
    assert r.watch(0.4, 0.0, 0.0, 0.5, 2.0) == Action.NONE
    assert r.watch(0.5, 0.0, 0.0, 0.5, 2.0) == Action.LATE
    assert r.watch(1.0, 0.5, 0.0, 0.5, 2.0) == Action.LATE
    assert r.timeouts == [1] and r.late == [True]
    assert r.watch(2.0, 1.5, 0.0, 0.5, 2.0) == Action.GIVE_UP
    assert r.holds == [1]
    r.next_step()
    assert r.late == [False]
    assert r.watch(99.0, 0.0, 0.0, 0.5, 0.0) == Action.LATE       # give_up 0: never


def test_round_paused_repeats_the_step():
    r = StepRound([''])
    r.answer(0)
    assert r.watch(5.0, 0.0, 0.0, 0.5, 2.0, paused=True) == Action.REPEAT
    assert r.timeouts == [0]


def test_nmpc_smooths_only_from_the_named_odometry_and_solves_from_the_newest_on_timeout():
    gate = ControllerGate(expect_acks=False)
    gate.odom(DT, 'odom1')
    gate.announce(step(2))                          # names odom 2, not in yet
    assert gate.step_odom() is None                 # a path waits for it
    assert gate.poll(0.0, 1.0)[0] == Verdict.WAIT
    assert gate.poll(1.0, 1.0)[0] == Verdict.TIMEOUT
    assert gate.step_odom(newest=True) == 'odom1'


@pytest.mark.parametrize('order', list(permutations(range(4))))
def test_nmpc_smooths_a_path_only_once_the_steps_map_and_cloud_are_in(order):
    """The smoothing reads the obstacle memory: a path that arrives before the step's map or
    cloud (a latched map_cloud is slow to deserialize) waits for them, in every order."""
    gate = ControllerGate(expect_acks=True)
    events = [e for e in gate_events(0, path=0, cloud=0, map_stamp=0)
              if e[0] in ('odom', 'announce', 'obstacles', 'map_handled')]
    assert len(events) == 4
    for i in order[:-1]:
        feed(gate, events[i])
        assert gate.path_odom() is None
    feed(gate, events[order[-1]])
    assert gate.path_odom() == 'odom0'
