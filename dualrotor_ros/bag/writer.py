"""BagWriter: a rosbag2 (Jazzy, metadata v9) bag directory of MCAP files, from raw CDR bytes.

Layout as `ros2 bag record -s mcap` makes it: `<dir>/<name>_0.mcap` (`_1`, ... on split) and
`<dir>/metadata.yaml`. Each file: profile `ros2`, one `ros2msg` schema per type, `cdr` channels
with `offered_qos_profiles` + `topic_type_hash` metadata, a `rosbag2` metadata record at open and
at close, chunk indexes, statistics and CRCs. Schemas and channels are written again at the start
of every split file, so each file stands alone.
"""
from __future__ import annotations

import os
import time
from collections.abc import Sequence

import yaml
from mcap.writer import CompressionType, Writer

from dualrotor_ros.contract.units import NS_PER_S

from . import msgdefs
from .errors import BagError
from .qos import dump_profiles

METADATA_VERSION = 9
ROS_DISTRO = 'jazzy'
PROFILE = 'ros2'
LIBRARY = 'dualrotor_ros bag writer (mcap-python)'
DEFAULT_CHUNK_SIZE = 768 * 1024   # libmcap's default, which rosbag2 uses
METADATA_YAML = 'metadata.yaml'
COMPRESSIONS = {'zstd': CompressionType.ZSTD, 'lz4': CompressionType.LZ4,
                'none': CompressionType.NONE}


class _MetadataDumper(yaml.SafeDumper):
    """PyYAML dumper writing None as `~`, like yaml-cpp does in rosbag2's metadata.yaml."""


_MetadataDumper.add_representer(
    type(None), lambda dumper, _: dumper.represent_scalar('tag:yaml.org,2002:null', '~'))


def dump_yaml(data: object) -> str:
    return yaml.dump(data, Dumper=_MetadataDumper, sort_keys=False, default_flow_style=False,
                     allow_unicode=True)


class _Topic:
    __slots__ = ('name', 'type', 'offered_qos_profiles', 'type_hash', 'schema_text',
                 'serialization_format', 'message_count', 'bytes')

    def __init__(self, name, type_name, offered_qos_profiles, type_hash, schema_text,
                 serialization_format):
        self.name = name
        self.type = type_name
        self.offered_qos_profiles = [dict(p) for p in offered_qos_profiles]
        self.type_hash = type_hash
        self.schema_text = schema_text
        self.serialization_format = serialization_format
        self.message_count = 0
        self.bytes = 0


class _UnbufferedFile:
    """Every write goes straight to the OS. The mcap writer already batches a whole chunk into
    one write, and a killed recorder must not lose finished chunks held in a user-space buffer.
    (Not an io.RawIOBase, which the mcap writer would wrap in a buffer.)"""

    def __init__(self, path):
        self._raw = open(path, 'xb', buffering=0)

    def write(self, data):
        view = memoryview(data)
        while view:
            view = view[self._raw.write(view):]
        return len(data)

    def tell(self):
        return self._raw.tell()

    def flush(self):
        """Nothing is buffered here."""

    def fileno(self):
        return self._raw.fileno()

    @property
    def closed(self):
        return self._raw.closed

    def close(self):
        self._raw.close()


class _File:
    """One MCAP file of the bag and the statistics metadata.yaml keeps for it."""

    def __init__(self, path, stream, mcap):
        self.path = path
        self.stream = stream
        self.mcap = mcap
        self.schema_ids = {}
        self.channel_ids = {}
        self.message_count = 0
        self.start_ns = None
        self.end_ns = None


class BagWriter:
    """Write a rosbag2 bag directory. Use as a context manager or call close().

    directory: the bag directory to create (must not exist, or be empty); its base name is the
    file stem. compression: 'zstd' | 'lz4' | 'none' (MCAP chunk compression). split_size_bytes /
    split_duration_s: start a new file when the current one reaches that size / log-time span.
    metadata_interval_s: metadata.yaml is rewritten at most this often while recording (and the
    file flushed to the OS), so a killed recorder leaves a metadata.yaml describing the data.
    """

    def __init__(self, directory, compression='zstd', split_size_bytes=None, split_duration_s=None,
                 chunk_size=DEFAULT_CHUNK_SIZE, custom_data=None, metadata_interval_s=5.0):
        if compression not in COMPRESSIONS:
            raise BagError(f'{directory}: unknown compression {compression!r} '
                           f'(choose from {", ".join(COMPRESSIONS)})')
        self.directory = os.path.abspath(directory)
        self.name = os.path.basename(self.directory.rstrip(os.sep))
        self.compression = compression
        self.split_size_bytes = split_size_bytes or None
        self.split_duration_ns = int(split_duration_s * NS_PER_S) if split_duration_s else None
        self.chunk_size = chunk_size
        self.custom_data = dict(custom_data) if custom_data else None
        self.metadata_interval_s = metadata_interval_s
        self._topics = {}
        self._files = []
        self._closed = False
        self._next_metadata_write = time.monotonic() + metadata_interval_s
        self._create_directory()
        self._open_file()
        self.write_metadata_yaml()

    # -- public API -------------------------------------------------------------------------
    def add_topic(self, name: str, type_name: str, offered_qos_profiles: Sequence[dict] = (),
                  type_hash: str | None = None, schema_text: str | None = None,
                  serialization_format: str = 'cdr') -> None:
        """Declare a topic before writing to it. type_hash/schema_text default to the
        installed interface files (ament index)."""
        if name in self._topics:
            return
        type_name = msgdefs.full_type_name(type_name)
        try:
            if schema_text is None:
                schema_text = msgdefs.schema_text(type_name)
            if type_hash is None:
                type_hash = msgdefs.type_hash(type_name)
        except (msgdefs.MessageDefinitionError, OSError, ValueError) as exc:
            raise BagError(f'{self.directory}: topic {name}: {exc}') from exc
        topic = _Topic(name, type_name, offered_qos_profiles, type_hash or '', schema_text,
                       serialization_format)
        self._topics[name] = topic
        self._guard(self._register, self._files[-1], topic)

    def has_topic(self, name: str) -> bool:
        return name in self._topics

    def write(self, topic: str, data: bytes, log_time_ns: int,
              publish_time_ns: int | None = None) -> None:
        """Append one serialised message; log_time is the receive time (rosbag2 semantics)."""
        file = self._files[-1]
        if file.start_ns is not None and self._must_split(file, log_time_ns):
            self._guard(self._split)
            file = self._files[-1]
        try:
            channel_id = file.channel_ids[topic]
        except KeyError:
            raise BagError(f'{self.directory}: topic {topic!r} was not added') from None
        self._guard(file.mcap.add_message, channel_id, log_time_ns, data,
                    log_time_ns if publish_time_ns is None else publish_time_ns)
        info = self._topics[topic]
        info.message_count += 1
        info.bytes += len(data)
        file.message_count += 1
        if file.start_ns is None or log_time_ns < file.start_ns:
            file.start_ns = log_time_ns
        if file.end_ns is None or log_time_ns > file.end_ns:
            file.end_ns = log_time_ns
        if time.monotonic() >= self._next_metadata_write:
            self.sync()

    def sync(self) -> None:
        """Hand buffered bytes to the OS and rewrite metadata.yaml (crash insurance)."""
        self._next_metadata_write = time.monotonic() + self.metadata_interval_s
        self._guard(self._files[-1].stream.flush)
        self.write_metadata_yaml()

    def close(self) -> None:
        """Finish the current file (summary, statistics, footer) and write metadata.yaml."""
        if self._closed:
            return
        self._closed = True
        self._guard(self._finish, self._files[-1])
        self.write_metadata_yaml()

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.close()

    @property
    def files(self) -> list[str]:
        return [f.path for f in self._files]

    @property
    def message_count(self) -> int:
        return sum(f.message_count for f in self._files)

    @property
    def split_count(self) -> int:
        return len(self._files) - 1

    @property
    def bytes_on_disk(self) -> int:
        """Bytes handed to the files so far (finished chunks + closed files)."""
        current = self._files[-1].stream
        if current.closed:
            return sum(os.path.getsize(f.path) for f in self._files)
        return sum(os.path.getsize(f.path) for f in self._files[:-1]) + current.tell()

    def topic_stats(self) -> dict[str, tuple[int, int]]:
        """{topic: (message_count, payload_bytes)}"""
        return {t.name: (t.message_count, t.bytes) for t in self._topics.values()}

    def metadata(self) -> dict:
        """BagMetadata as a dict: the content of metadata.yaml under rosbag2_bagfile_information."""
        starts = [f.start_ns for f in self._files if f.start_ns is not None]
        ends = [f.end_ns for f in self._files if f.end_ns is not None]
        start = min(starts) if starts else 0
        end = max(ends) if ends else 0
        return {
            'version': METADATA_VERSION,
            'storage_identifier': 'mcap',
            'duration': {'nanoseconds': end - start},
            'starting_time': {'nanoseconds_since_epoch': start},
            'message_count': self.message_count,
            'topics_with_message_count': [{
                'topic_metadata': {
                    'name': t.name,
                    'type': t.type,
                    'serialization_format': t.serialization_format,
                    'offered_qos_profiles': t.offered_qos_profiles,
                    'type_description_hash': t.type_hash,
                },
                'message_count': t.message_count,
            } for t in self._topics.values()],
            'compression_format': '',
            'compression_mode': '',
            'relative_file_paths': [os.path.basename(f.path) for f in self._files],
            'files': [{
                'path': os.path.basename(f.path),
                'starting_time': {'nanoseconds_since_epoch': f.start_ns or 0},
                'duration': {'nanoseconds': (f.end_ns or 0) - (f.start_ns or 0)},
                'message_count': f.message_count,
            } for f in self._files],
            'custom_data': self.custom_data,
            'ros_distro': ROS_DISTRO,
        }

    def write_metadata_yaml(self) -> None:
        """Write metadata.yaml atomically (temp file + rename), so it is never half written."""
        path = os.path.join(self.directory, METADATA_YAML)
        text = dump_yaml({'rosbag2_bagfile_information': self.metadata()})
        self._guard(_write_atomically, path, text)

    # -- internals --------------------------------------------------------------------------
    def _guard(self, function, *args):
        """Run a file operation; turn OS errors (disk full, permissions) into BagError."""
        try:
            return function(*args)
        except OSError as exc:
            where = exc.filename or (self._files[-1].path if self._files else self.directory)
            raise BagError(f'{where}: cannot write: {exc.strerror or exc}') from exc

    def _create_directory(self):
        if os.path.isdir(self.directory) and os.listdir(self.directory):
            raise BagError(f'{self.directory}: output directory exists and is not empty')
        try:
            os.makedirs(self.directory, exist_ok=True)
        except OSError as exc:
            raise BagError(f'{self.directory}: cannot create output directory: '
                           f'{exc.strerror or exc}') from exc
        if not os.access(self.directory, os.W_OK | os.X_OK):
            raise BagError(f'{self.directory}: output directory is not writable')

    def _open_file(self):
        path = os.path.join(self.directory, f'{self.name}_{len(self._files)}.mcap')
        try:
            stream = _UnbufferedFile(path)
        except OSError as exc:
            raise BagError(f'{path}: cannot create: {exc.strerror or exc}') from exc
        mcap = Writer(stream, chunk_size=self.chunk_size,
                      compression=COMPRESSIONS[self.compression],
                      enable_crcs=True, enable_data_crcs=True)
        file = _File(path, stream, mcap)
        self._files.append(file)
        self._guard(self._start, file)

    def _start(self, file):
        file.mcap.start(profile=PROFILE, library=LIBRARY)
        self._add_rosbag2_record(file)
        for topic in self._topics.values():
            self._register(file, topic)
        file.stream.flush()

    def _register(self, file, topic):
        schema_id = file.schema_ids.get(topic.type)
        if schema_id is None:
            schema_id = file.mcap.register_schema(topic.type, 'ros2msg',
                                                  topic.schema_text.encode())
            file.schema_ids[topic.type] = schema_id
        file.channel_ids[topic.name] = file.mcap.register_channel(
            topic.name, topic.serialization_format, schema_id,
            metadata={'offered_qos_profiles': dump_profiles(topic.offered_qos_profiles),
                      'topic_type_hash': topic.type_hash})

    def _add_rosbag2_record(self, file):
        file.mcap.add_metadata('rosbag2', {'serialized_metadata': dump_yaml(self.metadata())})

    def _finish(self, file):
        self._add_rosbag2_record(file)
        file.mcap.finish()
        file.stream.flush()
        os.fsync(file.stream.fileno())
        file.stream.close()

    def _must_split(self, file, log_time_ns):
        if self.split_size_bytes and file.stream.tell() >= self.split_size_bytes:
            return True
        return bool(self.split_duration_ns
                    and log_time_ns - file.start_ns >= self.split_duration_ns)

    def _split(self):
        finished = self._files[-1]
        self._finish(finished)
        # The writer holds the file's chunk and message indexes until it is dropped: a recorder
        # that splits keeps its memory flat only if a finished file's writer goes.
        finished.mcap = finished.stream = None
        self._open_file()
        self.write_metadata_yaml()


def _write_atomically(path, text):
    tmp = path + '.tmp'
    with open(tmp, 'w', encoding='utf-8') as f:
        f.write(text)
    os.replace(tmp, path)
