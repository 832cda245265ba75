"""BagReader: reads rosbag2 MCAP bags (a bag folder or a bare ``.mcap``) over the `mcap` library,
without rclpy, and tells clearly what is wrong with a file that is not one.

- A complete file is read through its summary (schemas, channels, statistics, chunk indexes)
  and its messages come in log time (receive time) order.
- A file without a valid footer/summary (a recorder killed with SIGKILL, a copy cut short) is
  read linearly up to its last complete record: every complete chunk is recovered,
  ``truncated`` is set and ``warnings`` says what was lost.
- A damaged chunk (bytes changed on disk: a CRC mismatch, a compression or record error) is
  skipped, not fatal: ``damaged_chunks`` names it (file offset, log time range, reason) and the
  messages of every other chunk are still returned, in log time order.
- Errors (BagError): missing path, not an MCAP file, not a ROS 2 file (profile other than
  ``ros2``, or a channel whose message encoding is not ``cdr``), no MCAP file in a folder.
"""
from __future__ import annotations

import heapq
import struct
from dataclasses import dataclass, field
from pathlib import Path
from typing import Callable, Iterator, Optional

from mcap.data_stream import ReadDataStream
from mcap.exceptions import McapError
from mcap.opcode import Opcode
from mcap.reader import SeekingReader
from mcap.records import Channel, Chunk, ChunkIndex, Footer, Header, Message, Metadata, Schema
from mcap.stream_reader import StreamReader, breakup_chunk

from sim_pkg.bag.metadata import (
    CHANNEL_QOS_KEY, CHANNEL_TYPE_HASH_KEY, MESSAGE_ENCODING, METADATA_FILENAME, METADATA_KEY,
    METADATA_RECORD_NAME, PROFILE, STORAGE_IDENTIFIER, BagMetadata)
from sim_pkg.bag.qos import QosProfile, parse_qos_profiles

MCAP_MAGIC = b'\x89MCAP0\r\n'
_FOOTER_AND_MAGIC = 1 + 8 + 20 + 8


class BagError(RuntimeError):
    """A bag that cannot be read; the message says why (no traceback needed)."""


@dataclass
class TopicInfo:
    name: str
    type: str
    serialization_format: str
    offered_qos_profiles: list[QosProfile]
    type_description_hash: str
    message_count: int
    schema_encoding: str
    schema_data: str
    channel_id: int = 0


@dataclass
class BagMessage:
    topic: str
    data: bytes
    log_time: int        # receive time [ns]
    publish_time: int    # send time [ns]


@dataclass(frozen=True)
class DamagedChunk:
    """A chunk whose content cannot be read; its messages are skipped."""

    offset: int          # file offset of the chunk record [bytes]
    start_time: int      # log time range of its messages [ns] (0 when unknown)
    end_time: int
    reason: str

    def __str__(self) -> str:
        times = (f', log time {self.start_time * 1e-9:.3f} .. {self.end_time * 1e-9:.3f} s'
                 if self.end_time else '')
        return f'damaged chunk at offset {self.offset}{times} skipped: {self.reason}'


def _chunk_messages(chunk: Chunk) -> list[Message]:
    """The messages of a chunk, its CRC checked; raises on any damage."""
    return [r for r in breakup_chunk(chunk, validate_crc=True) if isinstance(r, Message)]


def _reason(exc: BaseException) -> str:
    return f'{type(exc).__name__}: {exc}'[:200]


@dataclass
class _Scan:
    schemas: dict[int, Schema] = field(default_factory=dict)
    channels: dict[int, Channel] = field(default_factory=dict)
    metadata: list[Metadata] = field(default_factory=list)
    messages: list[tuple[int, int, Message]] = field(default_factory=list)


def resolve_bag_path(path) -> tuple[Path, Optional[Path]]:
    """(mcap file, metadata.yaml or None) of a bag folder or a bare .mcap file."""
    path = Path(path)
    if not path.exists():
        raise BagError(f"bag '{path}' does not exist")
    if path.is_file():
        return path, None
    meta = path / METADATA_FILENAME
    if meta.is_file():
        try:
            metadata = BagMetadata.from_yaml(meta.read_text(encoding='utf-8'), wrapped=True)
        except Exception as exc:  # noqa: BLE001 - a broken metadata.yaml is reported, not raised
            raise BagError(f'{meta} is not a rosbag2 metadata file: {exc}') from None
        if metadata.storage_identifier != STORAGE_IDENTIFIER:
            raise BagError(f"bag '{path}' uses storage '{metadata.storage_identifier}', "
                           'only mcap is supported')
        files = [path / p for p in metadata.relative_file_paths]
        if len(files) != 1:
            raise BagError(f"bag '{path}' has {len(files)} files; only single-file bags are "
                           'supported')
        if not files[0].is_file():
            raise BagError(f"bag file '{files[0]}' listed in {meta} does not exist")
        return files[0], meta
    files = sorted(path.glob('*.mcap'))
    if len(files) != 1:
        raise BagError(f"no metadata.yaml in '{path}' and {len(files)} .mcap files "
                       '(expected exactly one)')
    return files[0], None


class BagReader:
    def __init__(self, path) -> None:
        self.path = Path(path)
        self.mcap_path, self.metadata_path = resolve_bag_path(self.path)
        self.truncated = False
        self.warnings: list[str] = []
        self.damaged_chunks: list[DamagedChunk] = []
        self._stream = open(self.mcap_path, 'rb')
        try:
            self._open()
        except BagError:
            self._stream.close()
            raise
        except (McapError, struct.error, EOFError, ValueError, OSError) as exc:
            self._stream.close()
            raise BagError(f"'{self.mcap_path}' is not a readable MCAP file: "
                           f'{type(exc).__name__}: {exc}') from None

    # --------------------------------------------------------------------------------- opening
    def _open(self) -> None:
        size = self.mcap_path.stat().st_size
        if size < len(MCAP_MAGIC) or self._stream.read(len(MCAP_MAGIC)) != MCAP_MAGIC:
            raise BagError(f"'{self.mcap_path}' is not an MCAP file (no MCAP magic)")
        self._stream.seek(0)
        try:
            header = next(StreamReader(self._stream).records, None)
        except (McapError, struct.error, EOFError, ValueError) as exc:
            raise BagError(f"'{self.mcap_path}' is an MCAP file cut short in its header record "
                           f'({type(exc).__name__})') from None
        if not isinstance(header, Header):
            raise BagError(f"'{self.mcap_path}' is an MCAP file without a header record")
        self.profile = header.profile
        self.library = header.library
        if header.profile != PROFILE:
            raise BagError(f"'{self.mcap_path}' is not a ROS 2 bag: MCAP profile "
                           f"'{header.profile}' (expected '{PROFILE}')")
        self._summary = self._read_summary(size)
        if self._summary is not None:
            self._schemas = dict(self._summary.schemas)
            self._channels = dict(self._summary.channels)
            self._stream.seek(0)
            self._seeking = SeekingReader(self._stream)
            self._records_metadata = list(self._seeking.iter_metadata())
            stats = self._summary.statistics
            counts = dict(stats.channel_message_counts) if stats else {}
            self._counts = {cid: counts.get(cid, 0) for cid in self._channels}
            self._messages = None
            if stats is not None and stats.message_count:
                self.start_time, self.end_time = stats.message_start_time, stats.message_end_time
            elif self._summary.chunk_indexes:      # written without a statistics record
                self.start_time = min(c.message_start_time for c in self._summary.chunk_indexes)
                self.end_time = max(c.message_end_time for c in self._summary.chunk_indexes)
            else:
                times = [m.log_time for m in self.messages()]
                self.start_time, self.end_time = (min(times), max(times)) if times else (0, 0)
        else:
            scan = self._scan_linearly()
            self._schemas, self._channels = scan.schemas, scan.channels
            self._records_metadata = scan.metadata
            scan.messages.sort(key=lambda m: (m[0], m[1]))
            self._messages = [m[2] for m in scan.messages]
            self._counts = {cid: 0 for cid in self._channels}
            for m in self._messages:
                self._counts[m.channel_id] = self._counts.get(m.channel_id, 0) + 1
            times = [m.log_time for m in self._messages]
            self.start_time, self.end_time = (min(times), max(times)) if times else (0, 0)
        for channel in self._channels.values():
            if channel.message_encoding != MESSAGE_ENCODING:
                raise BagError(f"'{self.mcap_path}' is not a ROS 2 bag: topic "
                               f"'{channel.topic}' has message encoding "
                               f"'{channel.message_encoding}' (expected '{MESSAGE_ENCODING}')")
        self.bag_metadata = self._read_bag_metadata()

    def _read_summary(self, size: int):
        """The summary, or None (and `truncated`) when the file does not end in a valid footer."""
        if size < len(MCAP_MAGIC) + _FOOTER_AND_MAGIC:
            self._mark_truncated('the file ends before its footer')
            return None
        self._stream.seek(size - _FOOTER_AND_MAGIC)
        tail = self._stream.read(_FOOTER_AND_MAGIC)
        if tail[-8:] != MCAP_MAGIC or tail[0] != 0x02:
            self._mark_truncated('the file has no footer (the writer did not close it)')
            return None
        try:
            self._stream.seek(0)
            reader = SeekingReader(self._stream)
            summary = reader.get_summary()
        except (McapError, struct.error, EOFError, ValueError) as exc:
            self._mark_truncated(f'its summary is unreadable ({exc})')
            return None
        if summary is None:
            return None   # valid, but without a summary: rare; read linearly
        return summary

    def _mark_truncated(self, why: str) -> None:
        self.truncated = True
        self.warnings.append(f"'{self.mcap_path}' is truncated: {why}; reading it up to its last "
                             'complete chunk')

    def _scan_linearly(self) -> _Scan:
        scan = _Scan()
        self._stream.seek(0)
        reader = StreamReader(self._stream, emit_chunks=True)
        order = 0
        complete_footer = False
        offset = len(MCAP_MAGIC)

        def add(record) -> None:
            nonlocal order
            if isinstance(record, Schema):
                scan.schemas[record.id] = record
            elif isinstance(record, Channel):
                scan.channels[record.id] = record
            elif isinstance(record, Message):
                scan.messages.append((record.log_time, order, record))
                order += 1

        try:
            for record in reader.records:
                if isinstance(record, Chunk):
                    try:
                        for inner in breakup_chunk(record, validate_crc=True):
                            add(inner)
                    except Exception as exc:  # noqa: BLE001 - any damage: skip the chunk
                        self._damaged(DamagedChunk(offset, record.message_start_time,
                                                   record.message_end_time, _reason(exc)))
                elif isinstance(record, Metadata):
                    scan.metadata.append(record)
                elif isinstance(record, Footer):
                    complete_footer = True
                else:
                    add(record)
                # where the next record starts (the stream's byte count, magic included)
                offset = reader._stream.count
        except (McapError, struct.error, EOFError, ValueError, MemoryError,
                OverflowError) as exc:
            if not self.truncated:
                self._mark_truncated(f'a record is cut short ({type(exc).__name__})')
            self.warnings.append(f'recovered {order} messages from the complete chunks')
        if not complete_footer and not self.truncated:
            self._mark_truncated('no footer')
        # Messages of channels whose channel record was lost cannot be attributed.
        scan.messages = [m for m in scan.messages if m[2].channel_id in scan.channels]
        return scan

    def _read_bag_metadata(self) -> Optional[BagMetadata]:
        if self.metadata_path is not None:
            try:
                return BagMetadata.from_yaml(self.metadata_path.read_text(encoding='utf-8'),
                                             wrapped=True)
            except Exception as exc:  # noqa: BLE001
                self.warnings.append(f'{self.metadata_path} unreadable: {exc}')
        last = None
        for record in self._records_metadata:
            if record.name == METADATA_RECORD_NAME and METADATA_KEY in record.metadata:
                last = record   # the reader takes the last one
        if last is None:
            return None
        try:
            return BagMetadata.from_yaml(last.metadata[METADATA_KEY], wrapped=False)
        except Exception as exc:  # noqa: BLE001
            self.warnings.append(f'rosbag2 metadata record unreadable: {exc}')
            return None

    # --------------------------------------------------------------------------------- queries
    def topics(self) -> list[TopicInfo]:
        out = []
        for cid, channel in sorted(self._channels.items()):
            schema = self._schemas.get(channel.schema_id)
            qos_text = channel.metadata.get(CHANNEL_QOS_KEY, '')
            try:
                profiles = parse_qos_profiles(qos_text)
            except Exception:  # noqa: BLE001 - bad QoS metadata: play with the default profile
                self.warnings.append(f"topic '{channel.topic}': unreadable offered_qos_profiles")
                profiles = []
            out.append(TopicInfo(
                name=channel.topic, type=schema.name if schema else '',
                serialization_format=channel.message_encoding, offered_qos_profiles=profiles,
                type_description_hash=channel.metadata.get(CHANNEL_TYPE_HASH_KEY, ''),
                message_count=self._counts.get(cid, 0),
                schema_encoding=schema.encoding if schema else '',
                schema_data=schema.data.decode('utf-8', 'replace') if schema else '',
                channel_id=cid))
        return out

    @property
    def message_count(self) -> int:
        return sum(self._counts.values())

    def messages(self, topics=None, start_time: Optional[int] = None,
                 on_damaged: Optional[Callable[[DamagedChunk], None]] = None
                 ) -> Iterator[BagMessage]:
        """Messages in log time order; `topics` filters by name, `start_time` [ns] skips the
        messages logged before it; `on_damaged` is called once for each damaged chunk met
        (its messages are skipped; `damaged_chunks` lists them all)."""
        wanted = set(topics) if topics is not None else None
        if self._messages is not None:
            for m in self._messages:
                channel = self._channels[m.channel_id]
                if wanted is not None and channel.topic not in wanted:
                    continue
                if start_time is not None and m.log_time < start_time:
                    continue
                yield BagMessage(channel.topic, m.data, m.log_time, m.publish_time)
            return
        if not self._summary.chunk_indexes:      # an unchunked file: messages at top level
            for _schema, channel, m in self._seeking.iter_messages(
                    topics=sorted(wanted) if wanted is not None else None,
                    starting_at=start_time, log_time_order=True):
                yield BagMessage(channel.topic, m.data, m.log_time, m.publish_time)
            return
        ids = ({cid for cid, c in self._channels.items() if c.topic in wanted}
               if wanted is not None else set(self._channels))
        chunks = sorted((c for c in self._summary.chunk_indexes
                         if ids & set(c.message_index_offsets) or not c.message_index_offsets
                         if start_time is None or c.message_end_time >= start_time),
                        key=lambda c: (c.message_start_time, c.chunk_start_offset))
        # Merge the chunks in log time order: a chunk is read once every message before its
        # start time has been returned.
        heap: list[tuple[int, int, int, Message]] = []
        next_chunk = 0
        while heap or next_chunk < len(chunks):
            while next_chunk < len(chunks) and (
                    not heap or chunks[next_chunk].message_start_time <= heap[0][0]):
                index = chunks[next_chunk]
                next_chunk += 1
                for i, m in enumerate(self._read_chunk(index, on_damaged)):
                    if m.channel_id in ids and (start_time is None or m.log_time >= start_time):
                        heapq.heappush(heap, (m.log_time, index.chunk_start_offset, i, m))
            if heap:
                m = heapq.heappop(heap)[3]
                yield BagMessage(self._channels[m.channel_id].topic, m.data, m.log_time,
                                 m.publish_time)

    def _read_chunk(self, index: ChunkIndex, on_damaged) -> list[Message]:
        """The messages of the chunk `index` points to ([] when it is damaged)."""
        try:
            self._stream.seek(index.chunk_start_offset)
            head = self._stream.read(9)
            if len(head) < 9 or head[0] != Opcode.CHUNK:
                raise ValueError('no chunk record at this offset')
            length = struct.unpack_from('<Q', head, 1)[0]
            if 9 + length != index.chunk_length:
                raise ValueError(f'chunk record length {length} does not match its index')
            chunk = Chunk.read(ReadDataStream(self._stream))
            return _chunk_messages(chunk)
        except Exception as exc:  # noqa: BLE001 - any damage: skip the chunk, say which
            damaged = DamagedChunk(index.chunk_start_offset, index.message_start_time,
                                   index.message_end_time, _reason(exc))
            if self._damaged(damaged) and on_damaged is not None:
                on_damaged(damaged)
            return []

    def _damaged(self, chunk: DamagedChunk) -> bool:
        """Records a damaged chunk; True the first time it is seen."""
        if any(c.offset == chunk.offset for c in self.damaged_chunks):
            return False
        self.damaged_chunks.append(chunk)
        return True

    def close(self) -> None:
        self._stream.close()

    def __enter__(self) -> 'BagReader':
        return self

    def __exit__(self, *exc) -> None:
        self.close()
