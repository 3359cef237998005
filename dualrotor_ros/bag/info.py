"""`dualrotor bag info`: what `ros2 bag info` prints, plus a full validation of every file."""
import os
import sys
import time
from collections import Counter
from collections.abc import Callable

from mcap.opcode import Opcode

from dualrotor_ros.contract.units import NS_PER_S

from .reader import BagReader, McapFileInfo, open_bag
from .scan import Scanner, ScanStop, data_records


def _size_text(size_bytes):
    value = float(size_bytes)
    for unit in ('B', 'KiB', 'MiB', 'GiB'):
        if value < 1024 or unit == 'GiB':
            return f'{value:.0f} {unit}' if unit == 'B' else f'{value:.1f} {unit}'
        value /= 1024


def _time_text(ns):
    sec, nsec = divmod(ns, NS_PER_S)
    return f'{time.strftime("%b %d %Y %H:%M:%S", time.localtime(sec))}.{nsec:09d} ' \
           f'({sec}.{nsec:09d})'


SERVICE_EVENT_SUFFIX = '/_service_event'
Problems = list[tuple[str, str]]   # (file, text)


def is_service_event_topic(name: str, type_name: str) -> bool:
    """rosbag2's rule: '<service>/_service_event' of type 'pkg/srv/Name_Event'."""
    return (len(name) > len(SERVICE_EVENT_SUFFIX) and name.endswith(SERVICE_EVENT_SUFFIX)
            and '/srv/' in type_name and type_name.endswith('_Event')
            and len(type_name) > len('_Event'))


def format_info(bag: BagReader) -> str:
    """The `ros2 bag info` text for an open BagReader (service-event topics listed as services,
    their messages not counted under Messages, as rosbag2 does)."""
    all_topics = sorted(bag.topics().values(), key=lambda t: t.name)
    services = [t for t in all_topics if is_service_event_topic(t.name, t.type)]
    topics = [t for t in all_topics if t not in services]
    label = 'Files:'.ljust(19)
    lines = [label + os.path.basename(bag.files[0])]
    lines += [' ' * 19 + os.path.basename(f) for f in bag.files[1:]]
    lines += [
        f'{"Bag size:":<19}{_size_text(bag.size_bytes)}',
        f'{"Storage id:":<19}mcap',
        f'{"ROS Distro:":<19}{bag.ros_distro or "unknown"}',
        f'{"Duration:":<19}{bag.duration_ns / NS_PER_S:.9f}s',
        f'{"Start:":<19}{_time_text(bag.start_time_ns)}',
        f'{"End:":<19}{_time_text(bag.end_time_ns)}',
        f'{"Messages:":<19}{bag.message_count - sum(t.message_count for t in services)}',
        f'{"Compression:":<19}{bag.compression} (MCAP chunks)',
    ]
    label = 'Topic information: '
    for i, t in enumerate(topics):
        lines.append((label if i == 0 else ' ' * len(label)) +
                     f'Topic: {t.name} | Type: {t.type} | Count: {t.message_count} | '
                     f'Serialization Format: {t.serialization_format}')
    if not topics:
        lines.append(label)
    lines.append(f'{"Service:":<19}{len(services)}')
    label = 'Service information: '
    for i, t in enumerate(services):
        lines.append((label if i == 0 else ' ' * len(label)) +
                     f'Service: {t.name[:-len(SERVICE_EVENT_SUFFIX)]} | '
                     f'Type: {t.type[:-len("_Event")]} | Event Count: {t.message_count} | '
                     f'Serialization Format: {t.serialization_format}')
    if not services:
        lines.append(label)
    return '\n'.join(lines)


def validate_file(info: McapFileInfo) -> tuple[list[str], list[str], list[str]]:
    """(errors, warnings, notes) for one MCAP file.

    Scans every record, decompresses and CRC-checks every chunk, checks the data-section CRC,
    compares each chunk index with its chunk and the Statistics with the real messages.
    (The summary CRC is checked when the reader opens the file.)
    errors: reading fails or loses messages (bad CRC, damaged or truncated records, an index
    that points elsewhere or misses a chunk, a message before its channel record).
    warnings: every message still reads, but the file deviates from what a writer should do
    or from the MCAP specification's recommendations (summary-only channels, statistics that
    disagree with the messages); --strict counts them as errors.
    notes: facts worth knowing (messages stored out of log-time order: rosbag2 logs receive
    times, which interleave across topics).
    """
    errors, warnings, notes = [], [], []
    summary = info.summary
    chunks = {}
    counts = Counter()
    times = []
    data_channels, data_schemas = set(), set()
    last_log_time = None
    out_of_order = 0
    data_end = None
    with open(info.path, 'rb') as stream:
        scanner = Scanner(stream, info.size_bytes)
        try:
            for scanned, inner in data_records(scanner):
                if scanned.opcode == Opcode.DATA_END:
                    data_end = (scanned.record, scanner.data_section_crc)
                elif scanned.opcode == Opcode.CHUNK:
                    chunks[scanned.offset] = (scanned.length, scanned.record)
                for record in inner:
                    kind = type(record).__name__
                    if kind == 'Schema':
                        data_schemas.add(record.id)
                    elif kind == 'Channel':
                        data_channels.add(record.id)
                    elif kind == 'Message':
                        if record.channel_id not in data_channels:
                            errors.append(f'message on channel {record.channel_id} before '
                                          'its channel record')
                        counts[record.channel_id] += 1
                        times.append(record.log_time)
                        if last_log_time is not None and record.log_time < last_log_time:
                            out_of_order += 1
                        last_log_time = record.log_time
        except ScanStop as exc:
            errors.append(str(exc))
            return errors, warnings, notes
    if data_end is None:
        errors.append('no DataEnd record')
    elif data_end[0].data_section_crc not in (0, data_end[1]):
        errors.append(f'data section CRC mismatch (DataEnd {data_end[0].data_section_crc:#010x}'
                      f', computed {data_end[1]:#010x})')
    for index in summary.chunk_indexes:
        found = chunks.pop(index.chunk_start_offset, None)
        if found is None:
            errors.append(f'chunk index points at byte {index.chunk_start_offset}, '
                          'where there is no chunk')
            continue
        length, chunk = found
        expected = (length, chunk.message_start_time, chunk.message_end_time, chunk.compression,
                    len(chunk.data), chunk.uncompressed_size)
        indexed = (index.chunk_length, index.message_start_time, index.message_end_time,
                   index.compression, index.compressed_size, index.uncompressed_size)
        if expected != indexed:
            errors.append(f'chunk index at byte {index.chunk_start_offset} disagrees with the '
                          f'chunk: index {indexed}, chunk {expected}')
    if chunks:
        errors.append(f'{len(chunks)} chunk(s) missing from the chunk index (indexed readers '
                      'skip their messages)')
    stats = summary.statistics
    if stats.message_count != sum(counts.values()):
        warnings.append(f'statistics say {stats.message_count} messages, the file holds '
                        f'{sum(counts.values())}')
    if {k: v for k, v in stats.channel_message_counts.items() if v} != dict(counts):
        warnings.append('per-channel message counts in the statistics differ from the messages')
    if times and (stats.message_start_time, stats.message_end_time) != (min(times), max(times)):
        warnings.append(f'statistics start/end times ({stats.message_start_time}, '
                        f'{stats.message_end_time} ns) differ from the messages ({min(times)}, '
                        f'{max(times)} ns); info shows the statistics')
    if stats.chunk_count != len(summary.chunk_indexes):
        warnings.append(f'statistics say {stats.chunk_count} chunks, index has '
                        f'{len(summary.chunk_indexes)}')
    for channel_id, channel in summary.channels.items():
        if channel_id not in data_channels:
            warnings.append(f'channel {channel_id} ({channel.topic}, {counts[channel_id]} '
                            'messages) is only in the summary section, not in the data section '
                            '(the MCAP specification only requires a channel before its '
                            'messages)')
    for schema_id, schema in summary.schemas.items():
        if schema_id not in data_schemas:
            warnings.append(f'schema {schema_id} ({schema.name}) is only in the summary section, '
                            'not in the data section')
    if out_of_order:
        notes.append(f'{out_of_order} message(s) stored out of log-time order (readers sort)')
    return errors, warnings, notes


def validate_bag(bag: BagReader) -> tuple[Problems, Problems, Problems]:
    """(errors, warnings, notes), each a list of (file, text), for the bag's files and its
    metadata.yaml."""
    errors, warnings, notes = [], [], []
    for info in bag.file_infos:
        file_errors, file_warnings, file_notes = validate_file(info)
        errors += [(info.path, p) for p in file_errors]
        warnings += [(info.path, p) for p in file_warnings]
        notes += [(info.path, n) for n in file_notes]
    # A bare file's rosbag2 record describes the whole bag it was split from: only a
    # directory's metadata.yaml must match the files. rosbag2 reads the files, not these counts.
    if os.path.isdir(bag.path) and 'message_count' in bag.metadata:
        where = os.path.join(bag.path, 'metadata.yaml')
        if bag.metadata['message_count'] != bag.message_count:
            warnings.append((where, f'metadata says {bag.metadata["message_count"]} messages, '
                                    f'the files hold {bag.message_count}'))
        counts = {t.name: t.message_count for t in bag.topics().values()}
        for entry in bag.metadata.get('topics_with_message_count') or []:
            name = entry.get('topic_metadata', {}).get('name')
            if name in counts and entry.get('message_count') != counts[name]:
                warnings.append((where, f'metadata says {entry.get("message_count")} messages '
                                        f'on {name}, the files hold {counts[name]}'))
    return errors, warnings, notes


def main(path: str, check: bool = True, strict: bool = False,
         out: Callable[[str], object] = print,
         err: Callable[[str], object] | None = None) -> int:
    """Print the info (warnings and problems go to stderr); returns the exit code.

    Default mode: errors fail (exit 1), warnings are printed and pass (exit 0).
    strict: warnings count as errors.
    """
    err = err or (lambda text: print(text, file=sys.stderr))
    bag = open_bag(path)
    out(format_info(bag))
    if not check:
        return 0
    mode = 'strict mode: warnings count as errors' if strict else \
        'default mode: warnings pass; --strict counts them as errors'
    errors, warnings, notes = validate_bag(bag)
    for where, note in notes:
        out(f'note: {where}: {note}')
    if not strict:
        for where, warning in warnings:
            err(f'warning: {where}: {warning}')
    problems = errors + (warnings if strict else [])
    if problems:
        err(f'INVALID bag {path} ({mode}): {len(problems)} problem(s):')
        for where, problem in problems:
            err(f'  {where}: {problem}')
        return 1
    counted = f', {len(warnings)} warning(s)' if warnings else ', no warnings'
    out(f'\nValid: CRCs, chunk index and statistics checked in {len(bag.files)} file(s)'
        f'{counted} ({mode}).')
    return 0
