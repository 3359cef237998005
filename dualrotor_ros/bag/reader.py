"""The project's one log reader: rosbag2 bag directories (metadata.yaml + split MCAP files) or
bare `.mcap` files. Used by the analysis, replay and `dualrotor bag info`; needs no rclpy.

Every bad input raises BagError naming the file and the problem.
"""
from __future__ import annotations   # BagReader is defined below open_bag

import contextlib
import heapq
import io
import os
import re
import struct
import zlib
from collections.abc import Iterable, Iterator
from dataclasses import dataclass, field
from typing import BinaryIO, NamedTuple

import yaml
from mcap.opcode import Opcode
from mcap.reader import SeekingReader
from mcap.records import Footer, Statistics

from .. import compat
from . import msgdefs
from .errors import BagError
from .qos import load_profiles

MAGIC = b'\x89MCAP0\r\n'
FOOTER_RECORD_SIZE = 1 + 8 + 8 + 8 + 4   # opcode, length, summary_start, summary_offset, crc
METADATA_YAML = 'metadata.yaml'
METADATA_KEY = 'rosbag2_bagfile_information'
SPLIT_INDEX = re.compile(r'_(\d+)\.mcap$')
# rosbag2 metadata versions read: 4 (Foxy) to 9 (Jazzy); older ones lack only fields not needed.
OLDEST_TESTED_METADATA_VERSION = 4
NEWEST_METADATA_VERSION = 9


@dataclass
class TopicInfo:
    name: str
    type: str
    message_count: int = 0
    offered_qos_profiles: list = field(default_factory=list)
    type_hash: str = ''
    serialization_format: str = 'cdr'


class RawMessage(NamedTuple):
    topic: str
    log_time_ns: int
    publish_time_ns: int
    data: bytes
    type: str


@dataclass
class McapFileInfo:
    """What the summary section of one MCAP file says."""

    path: str
    size_bytes: int
    header: object
    summary: object
    footer: object
    rosbag2_metadata: dict = None
    ros_distro: str = ''     # the ROS_DISTRO entry of older rosbag2 metadata records

    @property
    def statistics(self) -> Statistics:
        return self.summary.statistics


def open_bag(path: str | os.PathLike) -> BagReader:
    """Open a bag directory or a bare .mcap file; raises BagError on any bad input."""
    return BagReader(path)


def _file_error(path, problem):
    return BagError(f'{path}: {problem}')


def read_footer(path: str, stream: BinaryIO, size: int) -> Footer:
    """Check the magic at both ends and return the Footer record; BagError if it is not a
    finished MCAP file."""
    if size == 0:
        raise _file_error(path, 'empty file (0 bytes)')
    head = stream.read(len(MAGIC))
    if head != MAGIC:
        raise _file_error(path, 'not an MCAP file (bad magic at start)')
    if size < 2 * len(MAGIC) + FOOTER_RECORD_SIZE:
        raise _file_error(path, f'truncated MCAP file ({size} bytes, no footer); '
                                'try `dualrotor bag recover`')
    stream.seek(size - len(MAGIC) - FOOTER_RECORD_SIZE)
    tail = stream.read(FOOTER_RECORD_SIZE + len(MAGIC))
    if tail[-len(MAGIC):] != MAGIC or tail[0] != Opcode.FOOTER:
        raise _file_error(path, 'truncated or unfinished MCAP file (no footer/end magic); '
                                'the recorder was probably killed: try `dualrotor bag recover`')
    summary_start, summary_offset_start, summary_crc = struct.unpack('<QQI', tail[9:29])
    return Footer(summary_start=summary_start, summary_offset_start=summary_offset_start,
                  summary_crc=summary_crc)


def check_summary_crc(path: str, stream: BinaryIO, size: int, footer: Footer) -> None:
    """The footer's CRC over the summary section (the mcap reader does not check it)."""
    if footer.summary_crc == 0 or footer.summary_start == 0:
        return
    footer_start = size - len(MAGIC) - FOOTER_RECORD_SIZE
    stream.seek(footer.summary_start)
    data = stream.read(footer_start - footer.summary_start)
    crc = zlib.crc32(data)
    crc = zlib.crc32(struct.pack('<BQQQ', Opcode.FOOTER, 8 + 8 + 4, footer.summary_start,
                                 footer.summary_offset_start), crc)
    if crc != footer.summary_crc:
        raise _file_error(path, f'corrupted summary section (CRC {crc:#010x}, footer says '
                                f'{footer.summary_crc:#010x})')


@contextlib.contextmanager
def _bag_errors(path, missing, corrupted):
    """Turn whatever reading a file raises into one BagError that names the file."""
    try:
        yield
    except BagError:
        raise
    except FileNotFoundError:
        raise _file_error(path, missing) from None
    except OSError as exc:
        raise _file_error(path, f'cannot read: {exc.strerror or exc}') from None
    except Exception as exc:   # corrupted bytes fail in many ways: say where, not a traceback
        raise _file_error(path, f'{corrupted} ({type(exc).__name__}: {exc})') from None


def read_file_info(path: str) -> McapFileInfo:
    """Open one MCAP file and read its header and summary; BagError if it is not usable."""
    with _bag_errors(path, 'no such file', 'corrupted MCAP file'):
        size = os.path.getsize(path)
        with open(path, 'rb') as stream:
            footer = read_footer(path, stream, size)
            if footer.summary_start == 0:
                raise _file_error(path, 'MCAP file has no summary section (no statistics, no '
                                        'index); try `dualrotor bag recover`')
            check_summary_crc(path, stream, size, footer)
            stream.seek(0)
            reader = SeekingReader(stream, record_size_limit=size)
            header = reader.get_header()
            summary = reader.get_summary()
            if summary is None or summary.statistics is None:
                raise _file_error(path, 'MCAP summary has no Statistics record')
            rosbag2 = None
            for record in reader.iter_metadata():
                if record.name == 'rosbag2':   # written at open and at close: the last one wins
                    rosbag2 = record.metadata
        return McapFileInfo(path, size, header, summary, footer,
                            _parse_rosbag2_record(path, rosbag2),
                            (rosbag2 or {}).get('ROS_DISTRO', ''))


def _parse_rosbag2_record(path, record):
    if not record or 'serialized_metadata' not in record:
        return None
    try:
        data = yaml.safe_load(record['serialized_metadata'])
    except yaml.YAMLError as exc:
        raise _file_error(path, f'bad rosbag2 metadata record: {exc}') from None
    if not isinstance(data, dict):
        return None
    check_metadata_version(f'{path} (rosbag2 metadata record)', data.get('version'))
    return data


def check_metadata_version(path: str, version: object) -> None:
    """BagError unless `version` is a rosbag2 metadata version this reader knows."""
    if isinstance(version, bool) or not isinstance(version, int) or version < 1:
        raise _file_error(path, f'bad or missing metadata version: {version!r}')
    if version > NEWEST_METADATA_VERSION:
        raise _file_error(path, f'metadata version {version} is newer than this reader knows '
                                f'(rosbag2 metadata versions {OLDEST_TESTED_METADATA_VERSION}-'
                                f'{NEWEST_METADATA_VERSION}); update dualrotor_ros to read it')


def load_metadata_yaml(path: str) -> dict:
    """Parse and check a metadata.yaml; returns the dict under rosbag2_bagfile_information."""
    try:
        with open(path, encoding='utf-8') as f:
            data = yaml.safe_load(f)
    except (OSError, UnicodeDecodeError) as exc:
        raise _file_error(path, f'cannot read: {exc}') from None
    except yaml.YAMLError as exc:
        raise _file_error(path, f'not valid YAML: {exc}') from None
    info = data.get(METADATA_KEY) if isinstance(data, dict) else None
    if not isinstance(info, dict):
        raise _file_error(path, f'no {METADATA_KEY} mapping (not a rosbag2 metadata.yaml)')
    check_metadata_version(path, info.get('version'))
    storage = info.get('storage_identifier')
    if storage != 'mcap':
        raise _file_error(path, f'storage_identifier is {storage!r}; only mcap is supported')
    files = info.get('relative_file_paths')
    if not isinstance(files, list) or not files or not all(isinstance(p, str) for p in files):
        raise _file_error(path, 'relative_file_paths is missing or empty')
    return info


class BagReader:
    """A bag opened for reading. Attributes: path, files, metadata, compression,
    start_time_ns, end_time_ns, duration_ns, message_count, size_bytes."""

    def __init__(self, path):
        self.path = os.path.abspath(path)
        if not os.path.exists(path):
            raise _file_error(path, 'no such file or directory')
        if os.path.isdir(path):
            self.files, self.metadata = self._resolve_directory(self.path)
        else:
            self.files, self.metadata = [self.path], None
        self.file_infos = [read_file_info(f) for f in self.files]
        if self.metadata is None:
            self.metadata = self.file_infos[-1].rosbag2_metadata or self._synthesised_metadata()
        self._decoders = {}

    @staticmethod
    def _resolve_directory(directory):
        meta_path = os.path.join(directory, METADATA_YAML)
        if os.path.exists(meta_path):
            metadata = load_metadata_yaml(meta_path)
            files = [os.path.join(directory, p) for p in metadata['relative_file_paths']]
            for f in files:
                if not os.path.isfile(f):
                    raise _file_error(meta_path, f'lists {os.path.basename(f)}, which is missing')
            return files, metadata
        # No metadata.yaml (e.g. copied files): take the split files in index order.
        names = [n for n in os.listdir(directory) if n.endswith('.mcap')]
        if not names:
            raise _file_error(directory, 'not a bag: no metadata.yaml and no .mcap file')

        def split_index(name):
            match = SPLIT_INDEX.search(name)
            return (int(match.group(1)) if match else -1, name)
        return [os.path.join(directory, n) for n in sorted(names, key=split_index)], None

    def _synthesised_metadata(self):
        return {'version': 0, 'storage_identifier': 'mcap',
                'relative_file_paths': [os.path.basename(f) for f in self.files],
                'custom_data': None}

    def close(self) -> None:
        """Nothing stays open between calls; kept for the context-manager protocol."""

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.close()

    # -- summary-level facts ----------------------------------------------------------------
    @property
    def message_count(self) -> int:
        return sum(i.statistics.message_count for i in self.file_infos)

    @property
    def start_time_ns(self) -> int:
        starts = [i.statistics.message_start_time for i in self.file_infos
                  if i.statistics.message_count]
        return min(starts) if starts else 0

    @property
    def end_time_ns(self) -> int:
        ends = [i.statistics.message_end_time for i in self.file_infos
                if i.statistics.message_count]
        return max(ends) if ends else 0

    @property
    def duration_ns(self) -> int:
        return self.end_time_ns - self.start_time_ns

    @property
    def size_bytes(self) -> int:
        return sum(i.size_bytes for i in self.file_infos)

    @property
    def compression(self) -> str:
        """Chunk compression used in the files: 'zstd', 'lz4', 'none' (comma-joined if mixed)."""
        kinds = sorted({c.compression or 'none' for i in self.file_infos
                        for c in i.summary.chunk_indexes})
        return ','.join(kinds) if kinds else 'none'

    @property
    def ros_distro(self) -> str:
        """From metadata.yaml (v8+), else from the files' rosbag2 records; '' if unknown."""
        distro = self.metadata.get('ros_distro')
        for info in self.file_infos:
            distro = distro or (info.rosbag2_metadata or {}).get('ros_distro') or info.ros_distro
        return distro or ''

    @property
    def metadata_version(self) -> int:
        return self.metadata.get('version', 0)

    @property
    def custom_data(self) -> dict | None:
        return self.metadata.get('custom_data')

    def topics(self) -> dict[str, TopicInfo]:
        """{name: TopicInfo}, counts from the files' Statistics, QoS/hash from the channels
        (metadata.yaml fills in what the channel metadata lacks)."""
        from_yaml = {}
        for entry in self.metadata.get('topics_with_message_count') or []:
            meta = entry.get('topic_metadata', {}) if isinstance(entry, dict) else {}
            if 'name' in meta:
                from_yaml[meta['name']] = meta
        topics = {}
        for info in self.file_infos:
            counts = info.statistics.channel_message_counts
            for channel_id, channel in info.summary.channels.items():
                schema = info.summary.schemas.get(channel.schema_id)
                topic = topics.get(channel.topic)
                if topic is None:
                    yaml_meta = from_yaml.get(channel.topic, {})
                    qos = channel.metadata.get('offered_qos_profiles')
                    profiles = load_profiles(qos) if qos else \
                        _profiles_from_yaml(yaml_meta.get('offered_qos_profiles'))
                    topic = TopicInfo(
                        name=channel.topic,
                        type=schema.name if schema else yaml_meta.get('type', ''),
                        offered_qos_profiles=profiles,
                        type_hash=channel.metadata.get('topic_type_hash')
                        or yaml_meta.get('type_description_hash', ''),
                        serialization_format=channel.message_encoding)
                    topics[channel.topic] = topic
                topic.message_count += counts.get(channel_id, 0)
        return topics

    # -- messages -----------------------------------------------------------------------------
    def messages(self, topics: Iterable[str] | None = None) -> Iterator[RawMessage]:
        """RawMessage for every message (of `topics`, if given), in log-time order across files."""
        for schema, channel, message in self._records(topics):
            yield RawMessage(channel.topic, message.log_time, message.publish_time, message.data,
                             schema.name if schema else '')

    def decoded(self, topics: Iterable[str] | None = None) -> Iterator[tuple[str, int, object]]:
        """(topic, log_time_ns, msg) with msg decoded from the schema text stored in the file."""
        for schema, channel, message in self._records(topics):
            decode = self._decoder(schema, channel)
            try:
                msg = decode(message.data)
            except Exception as exc:
                raise BagError(f'{self.path}: cannot decode a {schema.name} message on '
                               f'{channel.topic} at {message.log_time} ns: {exc}') from None
            yield channel.topic, message.log_time, msg

    def _decoder(self, schema, channel):
        if schema is None or schema.encoding != 'ros2msg' or channel.message_encoding != 'cdr':
            raise BagError(f'{self.path}: topic {channel.topic} has no ros2msg schema / cdr '
                           'encoding; cannot decode')
        key = (schema.name, schema.data)
        decoder = self._decoders.get(key)
        if decoder is None:
            try:
                name, text = schema.name, schema.data.decode()
                if msgdefs.is_service_event_type(name) and msgdefs.is_service_text(text):
                    name, text = msgdefs.service_event_definition(name, text)
                decoder = compat.cdr_decoders(name, text)[name]
            except compat.CompatError as exc:
                raise BagError(f'{self.path}: cannot decode {schema.name}: {exc}') from None
            except Exception as exc:
                raise BagError(f'{self.path}: cannot parse the schema of {schema.name}: '
                               f'{exc}') from None
            self._decoders[key] = decoder
        return decoder

    def _records(self, topics):
        if isinstance(topics, str):
            topics = [topics]
        wanted = None if topics is None else set(topics)
        streams = [self._file_records(i, wanted) for i in self.file_infos]
        if len(streams) == 1:
            return streams[0]
        # Split files follow each other in time; merging keeps order even if they overlap.
        return heapq.merge(*streams, key=lambda record: record[2].log_time)

    @staticmethod
    def _file_records(info, topics):
        path = info.path
        # CRC mismatch, bad compression, a bad record: all named with the file.
        with _bag_errors(path, 'file disappeared while reading', 'corrupted MCAP data'):
            with open(path, 'rb') as raw:
                stream = io.BufferedReader(raw, buffer_size=1 << 20)
                reader = SeekingReader(stream, validate_crcs=True,
                                       record_size_limit=info.size_bytes)
                yield from reader.iter_messages(topics=topics, log_time_order=True)


def _profiles_from_yaml(value):
    if isinstance(value, list):
        return value
    return load_profiles(value) if isinstance(value, str) else []
