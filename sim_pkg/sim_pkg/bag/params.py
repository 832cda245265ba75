"""Parameter schemas of the bag_record and bag_play nodes (rclpy-free; see core_pkg.schema).

None is live: a recording or a playback keeps the settings it started with (the SetParameters
service refuses changes as read-only). Positional arguments and options of the command line win
over the parameters of the same meaning and are checked against the same schema.
"""
from __future__ import annotations

from dataclasses import dataclass

from core_pkg.schema import param

COMPRESSION_CHOICES = ('none', 'zstd', 'lz4')


@dataclass(frozen=True)
class RecordParameters:
    output: str = param('', 'bag folder (OUTPUT/NAME_0.mcap + metadata.yaml) or a .mcap file; '
                        "'' = rosbag2_DATE-TIME")
    topics: tuple = param((), 'topics to record; empty = every topic with a publisher',
                          element=str)
    exclude_topics: tuple = param((), 'topics not to record when recording all', element=str)
    include_hidden_topics: bool = param(False, 'also record hidden topics (a name token starting '
                                        'with _)')
    topic_polling_interval: float = param(0.1, 'period of the graph rescan for new topics '
                                          '(wall)', 's', low=0.0, low_open=True)
    chunk_size: int = param(262144, 'MCAP chunk size before a chunk is written out', 'bytes',
                            low=0, low_open=True)
    flush_period: float = param(1.0, 'the chunk in progress is also written out this often '
                                '(wall; bounds what a SIGKILL loses); 0 = only by size', 's',
                                low=0.0)
    compression: str = param('none', "chunk compression (rosbag2's default: none)",
                             choices=COMPRESSION_CHOICES)
    queue_depth: int = param(1000, 'history depth of every subscription (keep last); messages '
                             'wait there while the recorder is busy', low=1)
    step_period: float = param(0.05, 'period of topics published every step (the simulator dt), '
                               'for the gap report at stop; 0 = no gap report', 's', low=0.0)


@dataclass(frozen=True)
class PlayParameters:
    bag: str = param('', 'bag folder or .mcap file (or the positional BAG)')
    rate: float = param(1.0, 'playback speed factor (--rate)', low=0.0, low_open=True)
    topics: tuple = param((), 'topics to play; empty = all (--topics)', element=str)
    loop: bool = param(False, 'play again from the start when done (--loop)')
    start_offset: float = param(0.0, 'skip the first seconds of the bag (--start-offset)', 's',
                                low=0.0)
    delay: float = param(0.0, 'wall time to wait, publishers up, before playing (--delay)', 's',
                         low=0.0)
    clock: float = param(0.0, 'publish /clock (bag time) at this rate; 0 = off (--clock, alone '
                         '40 Hz as rosbag2)', 'Hz', low=0.0)
    keep_alive: bool = param(False, 'keep the publishers (latched topics) up after the end, '
                             'until SIGINT (--keep-alive)')
