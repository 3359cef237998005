"""`dualrotor bag recover`: salvage a bag whose recorder died (SIGKILL, power loss).

An MCAP file that was never finished has no summary, no statistics and no footer, and readers
refuse it. Every record up to the last complete, CRC-valid chunk is still there: this scans the
files record by record and writes what survives into a new, valid bag (summary, statistics,
metadata.yaml). Topics keep their schema text, QoS and type hash from the original records.
"""
import contextlib
import os
import re
from collections import Counter
from collections.abc import Callable
from dataclasses import dataclass, field

import yaml
from mcap.opcode import Opcode

from .errors import BagError
from .qos import load_profiles
from .scan import MAGIC, Scanner, ScanStop, data_records
from .writer import METADATA_YAML, BagWriter

SPLIT_INDEX = re.compile(r'_(\d+)\.mcap$')


@dataclass
class RecoveryReport:
    output: str
    message_count: int = 0
    per_topic: Counter = field(default_factory=Counter)
    stops: list = field(default_factory=list)        # (file, problem) where a scan had to stop
    last_log_time_ns: int = None


def input_files(path: str) -> list[str]:
    """The MCAP files of a bag directory (split order) or the single file."""
    if os.path.isdir(path):
        names = [n for n in os.listdir(path) if n.endswith('.mcap')]

        def split_index(name):
            match = SPLIT_INDEX.search(name)
            return (int(match.group(1)) if match else -1, name)
        files = [os.path.join(path, n) for n in sorted(names, key=split_index)]
    elif os.path.isfile(path):
        files = [path]
    else:
        raise BagError(f'{path}: no such file or directory')
    if not files:
        raise BagError(f'{path}: no .mcap files to recover')
    return files


def default_output(path: str) -> str:
    base = os.path.abspath(path).rstrip(os.sep)
    if not os.path.isdir(base):
        base = os.path.splitext(base)[0]
    return base + '_recovered'


def _salvage_file(path, writer, report, compression_seen):
    """Copy the complete records of one file into writer; note where and why the scan stopped."""
    schemas, channels = {}, {}
    custom_data = None
    try:
        size = os.path.getsize(path)
        stream = open(path, 'rb')
    except OSError as exc:
        raise BagError(f'{path}: cannot read: {exc.strerror or exc}') from None
    with stream:
        scanner = Scanner(stream, size)
        try:
            for scanned, records in data_records(scanner):
                if scanned.opcode == Opcode.CHUNK:
                    compression_seen.add(scanned.record.compression or 'none')
                for record in records:
                    kind = type(record).__name__
                    if kind == 'Schema':
                        schemas[record.id] = record
                    elif kind == 'Channel':
                        channels[record.id] = record
                        _add_topic(path, record, schemas, writer)
                    elif kind == 'Metadata' and record.name == 'rosbag2':
                        custom_data = _custom_data(record) or custom_data
                    elif kind == 'Message':
                        _copy_message(path, record, schemas, channels, writer, report)
        except ScanStop as exc:
            report.stops.append((path, str(exc)))
    return custom_data


def _custom_data(record):
    try:
        meta = yaml.safe_load(record.metadata.get('serialized_metadata', '')) or {}
    except yaml.YAMLError:
        return None
    return meta.get('custom_data') if isinstance(meta, dict) else None


def _add_topic(path, channel, schemas, writer):
    """Declare the channel's topic in the output (topics without messages are kept too)."""
    if writer.has_topic(channel.topic):
        return
    schema = schemas.get(channel.schema_id)
    if schema is None:
        raise BagError(f'{path}: channel {channel.topic} has no schema record')
    writer.add_topic(channel.topic, schema.name,
                     offered_qos_profiles=load_profiles(
                         channel.metadata.get('offered_qos_profiles', '')),
                     type_hash=channel.metadata.get('topic_type_hash', ''),
                     schema_text=schema.data.decode(errors='replace'),
                     serialization_format=channel.message_encoding)


def _copy_message(path, message, schemas, channels, writer, report):
    channel = channels.get(message.channel_id)
    if channel is None:
        report.stops.append((path, f'message on unknown channel {message.channel_id} skipped'))
        return
    _add_topic(path, channel, schemas, writer)
    writer.write(channel.topic, message.data, message.log_time, message.publish_time)
    report.message_count += 1
    report.per_topic[channel.topic] += 1
    report.last_log_time_ns = message.log_time


def _check_magic(files):
    """BagError unless at least one file starts like an MCAP file (nothing else to salvage)."""
    problems = []
    for f in files:
        try:
            with open(f, 'rb') as stream:
                head = stream.read(len(MAGIC))
        except OSError as exc:
            raise BagError(f'{f}: cannot read: {exc.strerror or exc}') from None
        if head == MAGIC:
            return
        problems.append(f'{f}: ' +
                        ('empty file' if not head else 'not an MCAP file (bad magic at start)'))
    raise BagError(f'nothing to recover: {"; ".join(problems)}')


def _remove_output(writer):
    """Take away the empty bag a failed recovery created (only the files it wrote)."""
    for f in writer.files + [os.path.join(writer.directory, METADATA_YAML)]:
        with contextlib.suppress(OSError):
            os.remove(f)
    with contextlib.suppress(OSError):
        os.rmdir(writer.directory)


def recover(path: str, out: str | None = None, compression: str = 'zstd') -> RecoveryReport:
    """Write the salvageable content of the bag/file at `path` into a new bag `out`.

    BagError if nothing at all can be salvaged (not MCAP, or not one complete message); the
    output is then not left behind.
    """
    files = input_files(path)
    _check_magic(files)
    out = out or default_output(path)
    report = RecoveryReport(output=os.path.abspath(out))
    compression_seen = set()
    writer = BagWriter(out, compression=compression)
    try:
        custom_data = None
        for f in files:
            custom_data = _salvage_file(f, writer, report, compression_seen) or custom_data
        writer.custom_data = {**(custom_data or {}), 'recovered_from': os.path.abspath(path)}
        writer.close()
    except BaseException:
        with contextlib.suppress(Exception):
            writer.close()
        _remove_output(writer)
        raise
    if report.message_count == 0:
        _remove_output(writer)
        why = '; '.join(f'{os.path.basename(w)} {p}' for w, p in report.stops) or \
            'the files hold no message'
        raise BagError(f'{path}: nothing recovered (no complete message): {why}')
    return report


def main(path: str, out: str | None = None, compression: str = 'zstd',
         echo: Callable[[str], object] = print) -> int:
    report = recover(path, out, compression)
    echo(f'recovered {report.message_count} messages into {report.output}')
    for topic, count in sorted(report.per_topic.items()):
        echo(f'  {topic}: {count}')
    for where, problem in report.stops:
        echo(f'  stopped reading {where} {problem}')
    return 0
