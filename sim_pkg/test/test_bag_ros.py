import os
import signal
import threading
import time

from sim_pkg.bag.ros import StopFlag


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


def test_recorder_ready_reads_the_recording_status():
    from diagnostic_msgs.msg import DiagnosticStatus, KeyValue

    from sim_pkg.bag.ros import recorder_ready, recording_counts
    status = DiagnosticStatus(message='recording', values=[
        KeyValue(key='/clock', value='3'), KeyValue(key='/odom', value='3'),
        KeyValue(key='/sim_status', value='0'), KeyValue(key='/rotor_thrusts', value='0')])
    assert recording_counts(status) == {'/clock': 3, '/odom': 3, '/sim_status': 0,
                                        '/rotor_thrusts': 0}
    assert recorder_ready(status, ['/clock', '/odom'], ['/rotor_thrusts', '/sim_status'])
    assert not recorder_ready(status, ['/clock', '/sim_status'])         # nothing received yet
    assert not recorder_ready(status, ['/odom'], ['/mpc_status'])         # not subscribed
    assert not recorder_ready(None, [])
