"""The parameter schemas of bag_record and bag_play (no rclpy): ranges and choices refuse what
the nodes cannot use, and the README tables are exactly the schemas' markdown_table."""
from pathlib import Path

import pytest

from sim_pkg.bag.params import PlayParameters, RecordParameters
from core_pkg.schema import build, readme_differences

README = Path(__file__).resolve().parents[1] / 'README.md'


@pytest.mark.parametrize('node, schema', [('bag_record', RecordParameters),
                                          ('bag_play', PlayParameters)])
def test_readme_table_is_the_schema(node, schema):
    assert readme_differences(schema, README.read_text(), node) == []


@pytest.mark.parametrize('values, reason', [
    ({'chunk_size': 0}, 'chunk_size must be > 0'),
    ({'compression': 'gzip'}, 'compression must be one of none, zstd, lz4'),
    ({'flush_period': -1.0}, 'flush_period must be >= 0'),
    ({'topic_polling_interval': 0.0}, 'topic_polling_interval must be > 0'),
    ({'queue_depth': 0}, 'queue_depth must be >= 1'),
    ({'step_period': float('nan')}, 'step_period must be finite'),
    ({'topics': ['/a', 3]}, r'topics\[1\] must be a string'),
])
def test_record_parameters_refused(values, reason):
    with pytest.raises(ValueError, match=reason):
        build(RecordParameters, values)


def test_record_parameters_accepted():
    p = build(RecordParameters, {'chunk_size': 1, 'flush_period': 0.0, 'compression': 'lz4',
                                 'topics': ['odom', '/clock'], 'step_period': 0.0})
    assert (p.chunk_size, p.compression, p.topics) == (1, 'lz4', ('odom', '/clock'))


@pytest.mark.parametrize('values, reason', [
    ({'rate': 0.0}, 'rate must be > 0'),
    ({'start_offset': -0.1}, 'start_offset must be >= 0'),
    ({'delay': -1.0}, 'delay must be >= 0'),
    ({'clock': -40.0}, 'clock must be >= 0'),
    ({'rate': float('inf')}, 'rate must be finite'),
])
def test_play_parameters_refused(values, reason):
    with pytest.raises(ValueError, match=reason):
        build(PlayParameters, values)
