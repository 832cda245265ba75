"""The simulator's command policy: frame, source, one command per lockstep step, loss."""
from sim_pkg.sim.command_gate import (ACCEPTED, FOREIGN, NOT_THIS_STEP, WRONG_FRAME,
                                      CommandGate)

STEP = 50_000_000


def test_lockstep_takes_only_the_command_answering_the_current_step():
    gate = CommandGate(timeout=0.5)
    assert gate.check('base_link', False, 0, 0) == ACCEPTED            # unstamped answers step 0
    assert gate.check('base_link', False, 0, 3 * STEP) == NOT_THIS_STEP  # ... and no other
    assert gate.check('base_link', False, 2 * STEP, 3 * STEP) == NOT_THIS_STEP   # stale
    assert gate.check('base_link', False, 4 * STEP, 3 * STEP) == NOT_THIS_STEP   # future
    assert gate.check('base_link', False, 3 * STEP, 3 * STEP) == ACCEPTED
    assert gate.counters.ignored == 3


def test_frame_and_source_are_checked_first():
    gate = CommandGate(timeout=0.5)
    assert gate.check('', False, 0, None) == ACCEPTED                  # empty = base_link
    assert gate.check('map', False, 0, None) == WRONG_FRAME
    assert gate.check('base_link', True, 0, 0) == FOREIGN
    assert (gate.counters.wrong_frame, gate.counters.foreign, gate.counters.ignored) == (1, 1, 0)


def test_real_time_loss_after_the_timeout_and_recovery():
    gate = CommandGate(timeout=0.5)
    assert not gate.update(100.0)              # nothing heard yet: hover held, not "lost"
    gate.heard(10.0)
    assert not gate.update(10.4)
    assert gate.update(10.6) and gate.update(11.0)
    assert gate.counters.losses == 1           # one loss, counted once
    assert gate.heard(11.1) and not gate.lost  # True: this command ended a loss
    gate.restart(20.0)                         # e.g. after a pause
    assert not gate.update(20.3)
