import os
import signal
import threading
import time

from core_pkg.ros_io.stop import StopFlag


def test_stop_flag_waits_times_out_and_wakes():
    flag = StopFlag()
    t0 = time.monotonic()
    assert flag.wait(0.05) is False and not flag.is_set()
    assert time.monotonic() - t0 >= 0.04
    threading.Timer(0.05, flag.set).start()
    t0 = time.monotonic()
    assert flag.wait(5.0) is True and time.monotonic() - t0 < 2.0
    assert flag.wait(0.0) and flag.wait()       # stays set


def test_stop_flag_set_from_a_signal_handler_during_many_short_waits():
    """The handler may run at any point of the main thread's wait loop (where a threading.Event
    can deadlock): every signal must end the loop."""
    previous = signal.getsignal(signal.SIGUSR1)
    try:
        for _ in range(50):
            flag = StopFlag()
            signal.signal(signal.SIGUSR1, lambda signum, frame: flag.set())
            threading.Timer(0.002, os.kill, (os.getpid(), signal.SIGUSR1)).start()
            deadline = time.monotonic() + 5.0
            while not flag.wait(0.0001) and time.monotonic() < deadline:
                pass
            assert flag.is_set()
    finally:
        signal.signal(signal.SIGUSR1, previous)
