"""Unit tests for sim_pkg.bag.steps (no rclpy): stamps read from raw CDR and the step report."""
import struct

from sim_pkg.bag.steps import TopicSteps, report, stamp_from_cdr

STEP = 50_000_000      # 0.05 s [ns]


def cdr_stamped(t_ns: int, little: bool = True) -> bytes:
    """A CDR payload starting with a Time/Header stamp, then some bytes."""
    head = b'\x00\x01\x00\x00' if little else b'\x00\x00\x00\x00'
    fmt = '<iI' if little else '>iI'
    return head + struct.pack(fmt, t_ns // 1_000_000_000, t_ns % 1_000_000_000) + b'\x04\x00'


def steps_of(stamps, stamped=True) -> TopicSteps:
    steps = TopicSteps(stamped=stamped)
    for t in stamps:
        steps.add(cdr_stamped(t))
    return steps


def test_stamp_from_cdr_both_byte_orders_and_short_payloads():
    assert stamp_from_cdr(cdr_stamped(1_750_000_000)) == 1_750_000_000
    assert stamp_from_cdr(cdr_stamped(123 * STEP, little=False)) == 123 * STEP
    assert stamp_from_cdr(cdr_stamped(0)) == 0                   # sim time 0 is a stamp
    assert stamp_from_cdr(b'\x00\x01\x00\x00\x01') is None
    bad = b'\x00\x01\x00\x00' + struct.pack('<iI', 1, 1_000_000_000)
    assert stamp_from_cdr(bad) is None                          # not a valid nanosec


def test_every_step_no_gap_and_repeated_first_step():
    stamps = [0, 0, 0] + [k * STEP for k in range(1, 201)]      # step 0 re-announced twice
    r = report('/odom', steps_of(stamps), 0.05)
    assert (r.received, r.unique_stamps, r.repeated) == (203, 201, 2)
    assert (r.spacing, r.missing, r.first, r.last) == (STEP, 0, 0, 200 * STEP)
    assert '0 missing steps' in r.text() and '2 repeated' in r.text()


def test_gaps_are_counted_in_steps():
    kept = [k for k in range(100) if k not in (10, 11, 12, 50, 97)]
    r = report('/sim_status', steps_of(k * STEP for k in kept), 0.05)
    assert (r.spacing, r.missing) == (STEP, 5)


def test_topic_every_fourth_step_checked_on_its_own_grid():
    kept = [k for k in range(0, 200, 4) if k != 100]            # obstacles at 5 Hz, one lost
    r = report('/obstacles', steps_of(k * STEP for k in kept), 0.05)
    assert (r.spacing, r.missing) == (4 * STEP, 1)


def test_unstamped_irregular_and_disabled_topics_are_not_checked():
    r = report('/rosout', steps_of([1, 2, 3], stamped=False), 0.05)
    assert (r.received, r.unique_stamps, r.spacing, r.missing) == (3, 0, 0, 0)
    r = report('/irregular', steps_of([0, 17_000_000, 61_000_000, 99_000_000]), 0.05)
    assert r.spacing == 0 and r.missing == 0
    r = report('/odom', steps_of([0, STEP, 3 * STEP, 4 * STEP]), 0.0)
    assert r.spacing == 0 and r.missing == 0


def test_wall_clock_stamps_are_not_checked():
    """A real-time run: a late timer tick (stamps off the 50 ms grid) is not a lost step."""
    import random
    rng = random.Random(1)
    t, stamps = 1_700_000_000_123_456_789, []
    for _ in range(100):
        t += STEP + rng.randint(-3_000_000, 3_000_000)
        stamps.append(t)
    stamps[50] += 70_000_000                                    # one tick 70 ms late
    r = report('/odom', steps_of(stamps), 0.05)
    assert (r.unique_stamps, r.spacing, r.missing) == (100, 0, 0)
