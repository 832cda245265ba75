"""plot_run on bags written here (no DDS): figures whose topics are missing are skipped with a
note naming the topic, the rest is drawn; repeated stamps are deduplicated."""
import numpy as np
import pytest

from sim_pkg.bag.writer import BagWriter

STEP = 50_000_000


def write_bag(path, with_thrusts: bool, steps: int = 40, chunk_size: int = 16384):
    from builtin_interfaces.msg import Time
    from msgs_pkg.msg import RotorThrust, SimStatus
    from rclpy.serialization import serialize_message

    from core_pkg.model.quadrotor_model import QuadrotorParams
    from core_pkg.ros_io.odometry import odometry_msg
    hover = QuadrotorParams().hover_thrust
    w = BagWriter(path, chunk_size=chunk_size)
    w.open()
    w.create_topic('/odom', 'nav_msgs/msg/Odometry')
    w.create_topic('/sim_status', 'msgs_pkg/msg/SimStatus')
    if with_thrusts:
        w.create_topic('/rotor_thrusts', 'msgs_pkg/msg/RotorThrust')
    for k in [0, 0] + list(range(1, steps)):            # step 0 announced twice (paused)
        t = k * STEP
        stamp = Time(sec=t // 1_000_000_000, nanosec=t % 1_000_000_000)
        x = np.zeros(12)
        x[0], x[2], x[3] = 0.1 * k, -1.0, 0.5            # NED north, 1 m up; body forward
        w.write('/odom', serialize_message(odometry_msg(x, stamp)), t)
        status = SimStatus(step=k, clearance=3.0)
        status.header.stamp = stamp
        w.write('/sim_status', serialize_message(status), t)
        if with_thrusts:
            cmd = RotorThrust(thrust=[hover + 0.1] * 4)
            cmd.header.stamp = stamp
            w.write('/rotor_thrusts', serialize_message(cmd), t)
    w.close()


@pytest.mark.parametrize('with_thrusts', [False, True])
def test_missing_topics_skip_their_figures_with_a_note(tmp_path, capsys, with_thrusts):
    from sim_pkg.analysis import plot_run
    write_bag(tmp_path / 'run', with_thrusts)
    out = tmp_path / 'figs'
    assert plot_run.main(['plot_run', str(tmp_path / 'run'), '--out', str(out)]) == 0
    printed = capsys.readouterr().out
    written = sorted(p.stem for p in out.glob('*.png'))
    expected = ['obstacle_distance', 'trajectory_3d', 'velocities']
    if with_thrusts:
        expected = sorted(expected + ['control_inputs'])
        assert 'rotor_thrusts' not in printed
    else:
        assert 'control_inputs skipped: no /rotor_thrusts in the bag' in printed
    assert written == expected
    assert 'position_tracking skipped: no /mpc_status in the bag' in printed
    assert 'solve_time skipped: no /mpc_status in the bag' in printed
    assert '/reference_path' in printed and '/planned_path' in printed


def test_run_is_read_through_the_odometry_conversion_and_deduplicated(tmp_path):
    from sim_pkg.analysis import plot_run
    from core_pkg.model.quadrotor_model import QuadrotorParams
    write_bag(tmp_path / 'run', with_thrusts=True)
    run = plot_run.read_run(tmp_path / 'run')
    assert len(run['odom']) == 40 and len(run['sim_status']) == 40      # step 0 once
    msgs, states = plot_run._states(run['odom'], [])
    # x north 0.1 k (NED) is map y (ENU); z up 1 m; body forward velocity 0.5 m/s
    assert np.allclose(states[5].position, [0.0, 0.5, 1.0])
    assert plot_run.MODEL.hover_thrust == pytest.approx(QuadrotorParams().mass * 9.81 / 4)
    assert plot_run.MODEL.du_max == QuadrotorParams().du_max


def test_damaged_chunk_is_a_note_and_the_rest_is_drawn(tmp_path, capsys):
    from mcap.reader import make_reader

    from sim_pkg.analysis import plot_run
    write_bag(tmp_path / 'run', with_thrusts=True, steps=400)
    mcap = tmp_path / 'run' / 'run_0.mcap'
    with open(mcap, 'rb') as f:
        chunks = sorted(make_reader(f).get_summary().chunk_indexes,
                        key=lambda c: c.chunk_start_offset)
    assert len(chunks) >= 3
    data = bytearray(mcap.read_bytes())
    middle = chunks[1].chunk_start_offset + chunks[1].chunk_length // 2
    data[middle - 32:middle + 32] = bytes(b ^ 0xFF for b in data[middle - 32:middle + 32])
    mcap.write_bytes(bytes(data))
    out = tmp_path / 'figs'
    assert plot_run.main(['plot_run', str(tmp_path / 'run'), '--out', str(out)]) == 0
    printed = capsys.readouterr().out
    assert f'damaged chunk at offset {chunks[1].chunk_start_offset}' in printed
    assert (out / 'control_inputs.png').is_file() and (out / 'velocities.png').is_file()
