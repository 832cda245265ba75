"""The health cores against exact expectations: rates, percentiles, thresholds, reports, the
simulator's policy, marker thinning; and the conversions to diagnostic_msgs / MarkerArray."""
import math

import numpy as np
import pytest

from core_pkg import marker_geometry
from core_pkg.health import (ERROR, OK, WARN, Health, Input, PercentileWindow, RateMeter,
                                   Threshold)
from sim_pkg.sim.sim_health import CLEARANCE, SimCounters, SimHealth

MS = 1_000_000


def test_rate_meter_counts_distinct_stamps_over_the_window():
    meter = RateMeter(window=2.0)
    assert meter.rate() == 0.0 and meter.age(0) is None
    for k in range(11):                         # 20 Hz of stamps, received at wall 1 kHz
        meter.add(k * 50 * MS, k * MS)
        meter.add(k * 50 * MS, k * MS)          # a re-announced step: not a new message
    assert meter.rate() == pytest.approx(20.0, abs=1e-12)
    assert meter.count == 22
    assert meter.age(10 * MS + 1_500 * MS) == pytest.approx(1.5)
    for k in range(11, 200):                    # the window keeps the last 2 s of stamps
        meter.add(k * 50 * MS, k * MS)
    assert meter.rate() == pytest.approx(20.0, abs=1e-12)
    assert len(meter._stamps) == 41
    meter.add(0, 300 * MS)                      # the source restarted its clock
    meter.add(100 * MS, 301 * MS)
    assert meter.rate() == pytest.approx(10.0)


def test_percentiles_are_nearest_rank():
    w = PercentileWindow(size=100)
    assert math.isnan(w.percentile(50))
    for v in range(200, 0, -1):                 # 200..1: the window keeps 100..1
        w.add(v)
    assert len(w) == 100
    assert (w.percentile(50), w.percentile(95), w.percentile(99), w.percentile(100)) == \
        (50.0, 95.0, 99.0, 100.0)
    assert w.percentile(0) == 1.0
    small = PercentileWindow()
    for v in (3.0, 1.0, 2.0):
        small.add(v)
    assert (small.percentile(50), small.percentile(95)) == (2.0, 3.0)


def test_threshold_levels_at_and_beyond_the_limits():
    t = Threshold('solve time p99', warn=25.0, error=50.0, unit='ms')
    assert [t.level(v) for v in (0.0, 25.0, 25.01, 50.0, 50.01)] == [OK, OK, WARN, WARN, ERROR]
    assert t.check(60.0) == (ERROR, 'solve time p99 60 ms > 50 ms')
    below = Threshold('clearance', warn=0.5, error=0.25, unit='m', below=True)
    assert [below.level(v) for v in (1.0, 0.5, 0.49, 0.25, 0.2)] == [OK, OK, WARN, WARN, ERROR]
    assert below.check(0.3) == (WARN, 'clearance 0.3 m < 0.5 m')


def test_report_stale_and_missing_inputs_warn():
    h = Health('/drone1/node', '/drone1', {'odom': Input(stale_after=1.0),
                                           'obstacles': Input(stale_after=2.0, required=False),
                                           'map_cloud': Input(required=False)}, ['cmd'])
    r = h.report(0)
    assert (r.level, r.message) == (WARN, 'no odom yet')
    assert dict(r.values)['odom.age_s'] == 'never' and dict(r.values)['cmd.count'] == '0'
    for k in range(21):
        h.heard('odom', k * 50 * MS, k * 50 * MS)
        h.heard('cmd', k * 50 * MS, k * 50 * MS)
    h.heard('map_cloud', 0, 0)
    r = h.report(1000 * MS + 900 * MS, values=[('steps', 21), ('lost', False), ('x', 0.125)])
    assert (r.level, r.message) == (OK, 'OK')
    v = dict(r.values)
    assert v['odom.rate_hz'] == '20' and v['odom.age_s'] == '0.9' and v['cmd.rate_hz'] == '20'
    assert (v['steps'], v['lost'], v['x']) == ('21', 'false', '0.125')
    r = h.report(1000 * MS + 1001 * MS, checks=[(ERROR, 'in collision'), (OK, '')])
    assert r.level == ERROR
    assert r.message == 'in collision; odom stale: 1.0 s > 1 s'
    h.heard('obstacles', 0, 0)                  # heard once: now it can be stale
    assert 'obstacles stale: 2.0 s > 2 s' in h.report(2001 * MS).message


def counters(**kw):
    base = dict(clearance=3.0, in_collision=False, collisions=0, rejected=0, foreign=0,
                ignored=0, command_lost=False, lockstep_holds=0, steps=10)
    return SimCounters(**{**base, **kw})


def test_sim_policy():
    h = SimHealth()
    assert h.checks(counters()) == []
    assert h.checks(counters(clearance=0.4)) == [(WARN, 'clearance 0.4 m < 0.5 m')]
    assert h.checks(counters(clearance=0.1, in_collision=True, collisions=1)) == [
        (WARN, 'clearance 0.1 m < 0.5 m'), (ERROR, 'in collision: clearance 0.100 m')]
    assert h.checks(counters(collisions=1)) == [(WARN, '1 steps in collision so far')]
    assert h.checks(counters(rejected=3)) == [(WARN, '3 rejected commands since the last report')]
    assert h.checks(counters(rejected=3)) == []            # nothing new since
    assert h.checks(counters(rejected=3, command_lost=True)) == [
        (ERROR, 'rotor_thrusts lost: failsafe flying')]
    assert CLEARANCE.warn == 0.5
    assert dict(SimHealth.values(counters(in_collision=True)))['in_collision'] is True


def test_levels_match_diagnostic_msgs():
    from diagnostic_msgs.msg import DiagnosticStatus
    assert (DiagnosticStatus.OK, DiagnosticStatus.WARN, DiagnosticStatus.ERROR) == \
        tuple(bytes([lvl]) for lvl in (OK, WARN, ERROR))


def test_diagnostic_array_conversion():
    from core_pkg.ros_io.diagnostics_msg import diagnostic_array
    from core_pkg.health import Report
    msg = diagnostic_array([Report('/quadrotor_sim', 'sim', ERROR, 'in collision',
                                   [('clearance_m', '0.1')])])
    (s,) = msg.status
    assert (s.level, s.name, s.hardware_id, s.message) == (b'\x02', '/quadrotor_sim', 'sim',
                                                           'in collision')
    assert [(kv.key, kv.value) for kv in s.values] == [('clearance_m', '0.1')]
    assert msg.header.stamp.sec > 1_600_000_000          # wall time, not sim time


def test_thin_keeps_one_centre_per_voxel_and_grows_the_voxel():
    pts = np.array([[0.1, 0.1, 0.1], [0.4, 0.2, 0.3], [0.6, 0.1, 0.1], [-0.1, 0.0, 0.0],
                    [np.nan, 0.0, 0.0]])
    centres, voxel = marker_geometry.thin(pts, 0.5)
    assert voxel == 0.5
    assert centres.tolist() == [[-0.25, 0.25, 0.25], [0.25, 0.25, 0.25], [0.75, 0.25, 0.25]]
    grid = np.stack(np.meshgrid(*[np.arange(10) + 0.5] * 3, indexing='ij'), -1).reshape(-1, 3)
    centres, voxel = marker_geometry.thin(grid, 1.0, max_points=200)
    assert voxel == 2.0 and len(centres) == 125
    with pytest.raises(ValueError):
        marker_geometry.thin(pts, 0.0)


def test_surface_cells_are_the_skin():
    occ = np.zeros((5, 5, 5), dtype=bool)
    occ[1:4, 1:4, 1:4] = True                   # a 3x3x3 block: 26 skin cells, 1 inside
    cells = marker_geometry.surface_cells(occ)
    assert len(cells) == 26 and [2, 2, 2] not in cells.tolist()
    assert len(marker_geometry.surface_cells(np.ones((3, 3, 3), dtype=bool))) == 26


def test_marker_builders():
    from std_msgs.msg import Header
    from visualization_msgs.msg import Marker

    from core_pkg.ros_io import markers
    header = Header(frame_id='map')
    pts = np.array([[0.0, 1.0, 2.0], [3.0, 4.0, 5.0]])
    m = markers.line_strip(header, 'planned_path', pts, 0.08, marker_geometry.PLANNED)
    assert (m.type, m.ns, m.header.frame_id, m.scale.x, m.pose.orientation.w) == \
        (Marker.LINE_STRIP, 'planned_path', 'map', 0.08, 1.0)
    assert [(p.x, p.y, p.z) for p in m.points] == [(0.0, 1.0, 2.0), (3.0, 4.0, 5.0)]
    assert markers.cube_list(header, 'map', pts, 0.5, marker_geometry.MAP).type == \
        Marker.CUBE_LIST
    assert len(markers.marker_array([m, m]).markers) == 2


def test_count_rates_from_running_counts():
    from core_pkg.health import CountRates
    rates = CountRates()
    assert rates.update(0, {'/odom': 5}) == {'/odom': 0.0}
    assert rates.update(2_000 * MS, {'/odom': 45, '/new': 4}) == {'/odom': 20.0, '/new': 2.0}
    assert rates.update(2_000 * MS, {'/odom': 46}) == {'/odom': 0.0}     # no time elapsed


def test_grid_skin_of_blocks():
    occ = np.zeros((8, 8, 9), dtype=bool)
    occ[2:6, 2:6, 0:6] = True                   # 4 x 4 x 6 cells of 0.25 m = 2 x 2 x 3 blocks
    centres, edge = marker_geometry.grid_skin(occ, np.array([10.0, 0.0, 0.0]), 0.25, 0.5)
    assert edge == 0.5 and len(centres) == 12   # every block of a 2 x 2 x 3 box is on its skin
    assert centres.min(axis=0).tolist() == [10.75, 0.75, 0.25]
    assert centres.max(axis=0).tolist() == [11.25, 1.25, 1.25]
    occ[1, 1, 8] = True                         # a lone cell: its block (padded grid) counts
    centres, _ = marker_geometry.grid_skin(occ, np.zeros(3), 0.25, 0.5)
    assert [0.25, 0.25, 2.25] in centres.tolist() and len(centres) == 13
