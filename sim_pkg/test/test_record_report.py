"""The recorder's reports without ROS: the /diagnostics values and level, the bag's
custom_data and the closing warnings, for hand-made topic counts."""
from core_pkg.health import OK, WARN
from sim_pkg.bag import record_report
from sim_pkg.bag.steps import StepReport

ODOM = StepReport('/odom', received=100, unique_stamps=98, spacing=10_000_000, missing=2)
CLOCK = StepReport('/clock', received=50, unique_stamps=50, spacing=10_000_000, missing=0)
DIAG = StepReport('/diagnostics', received=7, unique_stamps=7, spacing=0, missing=0)


def test_diagnostics_count_every_topic_and_warn_on_write_errors():
    counts, rates = {'/a': 3, '/b': 5}, {'/a': 1.5, '/b': 100.0}
    ok = record_report.diagnostics('/bag_record', '/', counts, rates, 0, 'run/run_0.mcap')
    assert (ok.level, ok.message) == (OK, 'OK')
    values = dict(ok.values)
    assert values['topics'] == '2' and values['messages'] == '8'
    assert values['/b.count'] == '5' and values['/a.rate_hz'] == '1.5'
    bad = record_report.diagnostics('/bag_record', '/', counts, rates, 4, 'run/run_0.mcap')
    assert (bad.level, bad.message) == (WARN, '4 messages could not be written')


def test_custom_data_names_missing_steps_only_of_topics_on_the_grid():
    assert record_report.custom_data([ODOM, DIAG]) == {
        'bag_record.received./odom': '100', 'bag_record.missing_steps./odom': '2',
        'bag_record.received./diagnostics': '7'}


def test_warnings_name_the_topics_with_gaps_and_the_write_errors():
    assert record_report.warnings([CLOCK, DIAG], 0) == []
    assert record_report.warnings([ODOM, CLOCK], 3) == [
        'gaps in the recording: /odom (2 missing steps)', '3 messages could not be written']
