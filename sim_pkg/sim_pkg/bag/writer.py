"""BagWriter: writes serialized (CDR) messages to an MCAP file the way rosbag2's MCAP storage
plugin does in ROS 2 Jazzy, over the `mcap` library. No rclpy here.

Layout:
- bag folder (default): ``<folder>/<folder name>_0.mcap`` + ``<folder>/metadata.yaml``, as
  ``ros2 bag record -s mcap -o <folder>`` makes it (the folder must not exist yet);
- single file (a path ending in ``.mcap``): only that file (its own ``rosbag2`` metadata record
  makes it self-contained; rosbag2 readers accept a bare ``.mcap``).

File content (sources in sim_pkg.bag.definitions, .qos and .metadata): header profile ``ros2``;
one schema per type (``ros2msg`` full definition), one channel per topic (encoding ``cdr``, metadata
``offered_qos_profiles`` and ``topic_type_hash``); messages with log time = receive time and
publish time = send time, sequence 0 (Jazzy); a ``rosbag2`` metadata record with
``serialized_metadata`` when opened and again when closed; uncompressed chunks (rosbag2's
default) with message indexes and the full summary section.

Crash safety: every record is handed to the kernel as soon as the mcap library emits it (the
file is unbuffered in user space), and a chunk is emitted when it exceeds `chunk_size` or on
`flush()`. A writer killed with SIGKILL therefore leaves a file that is readable, by a streaming
reader, up to its last complete chunk.
"""
from __future__ import annotations

import os
from pathlib import Path
from typing import Iterable, Optional

from mcap.writer import CompressionType, Writer

from sim_pkg.bag.definitions import MessageDefinition, MessageDefinitionSource
from sim_pkg.bag.metadata import (
    CHANNEL_QOS_KEY, CHANNEL_TYPE_HASH_KEY, MESSAGE_ENCODING, METADATA_FILENAME, METADATA_KEY,
    METADATA_RECORD_NAME, NS_MAX, PROFILE, BagMetadata, FileInformation, TopicInformation,
    TopicMetadata)
from sim_pkg.bag.qos import QosProfile, dump_qos_profiles

DEFAULT_CHUNK_SIZE = 256 * 1024
COMPRESSIONS = {'none': CompressionType.NONE, '': CompressionType.NONE,
                'zstd': CompressionType.ZSTD, 'lz4': CompressionType.LZ4}


class BagWriterError(RuntimeError):
    pass


class _UnbufferedFile:
    """Every write goes straight to the kernel, so nothing sits in user space at a SIGKILL.
    (Deliberately not an io.RawIOBase: the mcap Writer would wrap that in a BufferedWriter.)"""

    def __init__(self, path: Path) -> None:
        self._f = open(path, 'xb', buffering=0)
        self._pos = 0

    def write(self, data) -> int:
        view = memoryview(data)
        while view:
            n = self._f.write(view)
            view = view[n:]
        self._pos += len(data)
        return len(data)

    def tell(self) -> int:
        return self._pos

    def flush(self) -> None:
        pass

    def fsync(self) -> None:
        os.fsync(self._f.fileno())

    def close(self) -> None:
        self._f.close()


def default_ros_distro() -> str:
    return os.environ.get('ROS_DISTRO') or 'jazzy'


class BagWriter:
    """Usage::

        w = BagWriter('run1')                    # bag folder run1/ (run1/run1_0.mcap)
        w.open()
        w.create_topic('/odom', 'nav_msgs/msg/Odometry', offered_qos_profiles=[...],
                       type_description_hash='RIHS01_...')
        w.write('/odom', cdr_bytes, log_time=recv_ns, publish_time=send_ns)
        w.close()                                # summary, metadata record, metadata.yaml
    """

    def __init__(self, path, chunk_size: int = DEFAULT_CHUNK_SIZE, compression: str = 'none',
                 ros_distro: Optional[str] = None, custom_data: Optional[dict] = None,
                 definitions: Optional[MessageDefinitionSource] = None) -> None:
        path = Path(path)
        if compression not in COMPRESSIONS:
            raise BagWriterError(f"compression must be none, zstd or lz4; got '{compression}'")
        if chunk_size <= 0:
            raise BagWriterError(f'chunk_size must be positive, got {chunk_size}')
        self.single_file = path.suffix == '.mcap'
        if self.single_file:
            self.folder = None
            self.mcap_path = path
        else:
            self.folder = path
            self.mcap_path = path / f'{path.name}_0.mcap'
        self._chunk_size = int(chunk_size)
        self._compression = COMPRESSIONS[compression]
        self._definitions = definitions or MessageDefinitionSource()
        self.metadata = BagMetadata(ros_distro=ros_distro if ros_distro is not None
                                    else default_ros_distro(),
                                    custom_data=dict(custom_data or {}))
        self._file: Optional[_UnbufferedFile] = None
        self._writer: Optional[Writer] = None
        self._schema_ids: dict[str, int] = {}
        self._channels: dict[str, int] = {}
        self._topics: dict[str, TopicInformation] = {}
        self._closed = False

    # --------------------------------------------------------------------------------- lifecycle
    def open(self) -> None:
        if self._writer is not None or self._closed:
            raise BagWriterError('writer already opened')
        if self.folder is not None:
            if self.folder.exists():
                raise BagWriterError(f'bag directory already exists ({self.folder}), '
                                     "can't overwrite an existing bag")
            try:
                self.folder.mkdir(parents=True)
            except OSError as exc:
                raise BagWriterError(f'failed to create bag directory {self.folder}: {exc}') \
                    from exc
        else:
            if self.mcap_path.exists():
                raise BagWriterError(f"bag file already exists ({self.mcap_path}), can't "
                                     'overwrite it')
            self.mcap_path.parent.mkdir(parents=True, exist_ok=True)
        try:
            self._file = _UnbufferedFile(self.mcap_path)
        except OSError as exc:
            raise BagWriterError(f'cannot create {self.mcap_path}: {exc}') from exc
        self._writer = Writer(self._file, chunk_size=self._chunk_size,
                              compression=self._compression)
        self._writer.start(profile=PROFILE)
        name = self.mcap_path.name
        self.metadata.relative_file_paths = [name]
        self.metadata.files = [FileInformation(path=name)]
        self._write_metadata_record()          # SequentialWriter::open -> update_metadata

    def close(self) -> BagMetadata:
        """Writes the last chunk, the final metadata record, the summary and metadata.yaml."""
        if self._writer is None:
            return self.metadata
        self._finalize_metadata()
        self._writer.flush()                   # the last chunk first: the data is safe first
        self._write_metadata_record()          # SequentialWriter::close -> update_metadata
        self._writer.finish()
        self._file.fsync()
        self._file.close()
        self._writer = None
        self._closed = True
        if self.folder is not None:
            tmp = self.folder / (METADATA_FILENAME + '.tmp')
            tmp.write_text(self.metadata.metadata_yaml(), encoding='utf-8')
            tmp.replace(self.folder / METADATA_FILENAME)
        return self.metadata

    def flush(self) -> None:
        """Ends the chunk in progress (if it holds a message) and hands it to the kernel."""
        if self._writer is not None:
            self._writer.flush()

    def __enter__(self) -> 'BagWriter':
        self.open()
        return self

    def __exit__(self, *exc) -> None:
        self.close()

    # --------------------------------------------------------------------------------- topics
    def create_topic(self, name: str, type_name: str,
                     offered_qos_profiles: Iterable[QosProfile] = (),
                     type_description_hash: str = '',
                     serialization_format: str = MESSAGE_ENCODING,
                     definition: Optional[MessageDefinition] = None) -> None:
        """rosbag2's create_topic: one schema per type, one channel per topic (again = no-op)."""
        self._check_open()
        if name in self._channels:
            return
        profiles = list(offered_qos_profiles)
        if type_name not in self._schema_ids:
            d = definition or self._definitions.get(type_name)
            self._schema_ids[type_name] = self._writer.register_schema(
                name=type_name, encoding=d.encoding, data=d.data.encode('utf-8'))
        self._channels[name] = self._writer.register_channel(
            topic=name, message_encoding=serialization_format,
            schema_id=self._schema_ids[type_name],
            metadata={CHANNEL_QOS_KEY: dump_qos_profiles(profiles),
                      CHANNEL_TYPE_HASH_KEY: type_description_hash})
        self._topics[name] = TopicInformation(TopicMetadata(
            name=name, type=type_name, serialization_format=serialization_format,
            offered_qos_profiles=profiles, type_description_hash=type_description_hash))

    # --------------------------------------------------------------------------------- messages
    def write(self, topic: str, data: bytes, log_time: int, publish_time: int = 0,
              sequence: int = 0) -> None:
        """log_time = receive time [ns], publish_time = send (source) time [ns]."""
        self._check_open()
        try:
            channel_id = self._channels[topic]
        except KeyError:
            raise BagWriterError(f"failed to write on topic '{topic}': call create_topic() "
                                 'before the first write') from None
        log_time = max(0, int(log_time))        # MCAP times are unsigned
        self._writer.add_message(channel_id=channel_id, log_time=log_time, data=data,
                                 publish_time=max(0, int(publish_time)), sequence=int(sequence))
        self._topics[topic].message_count += 1
        meta, current = self.metadata, self.metadata.files[-1]
        meta.starting_time = min(meta.starting_time, log_time)
        current.starting_time = min(current.starting_time, log_time)
        meta.duration = max(meta.duration, log_time - meta.starting_time)
        current.duration = max(current.duration, log_time - current.starting_time)
        current.message_count += 1

    @property
    def message_count(self) -> int:
        return sum(t.message_count for t in self._topics.values())

    # --------------------------------------------------------------------------------- internals
    def _check_open(self) -> None:
        if self._writer is None:
            raise BagWriterError('bag is not open; call open() before writing')

    def _finalize_metadata(self) -> None:
        meta = self.metadata
        meta.topics_with_message_count = list(self._topics.values())
        meta.message_count = self.message_count
        if meta.message_count == 0:
            meta.starting_time = NS_MAX
            meta.duration = 0

    def _write_metadata_record(self) -> None:
        self._writer.add_metadata(METADATA_RECORD_NAME, {METADATA_KEY: self.metadata.serialized()})
