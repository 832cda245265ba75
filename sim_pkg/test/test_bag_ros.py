"""The recorder's ~/recording status as the tools read it (sim_pkg.bag.ros)."""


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
