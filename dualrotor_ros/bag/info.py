"""`dualrotor bag info`: what `ros2 bag info` prints, plus a full validation of every file."""
import os
import sys
import time
from collections import Counter

from mcap.opcode import Opcode

from .reader import open_bag
from .scan import Scanner, ScanStop, data_records


def _size_text(size_bytes):
    value = float(size_bytes)
    for unit in ('B', 'KiB', 'MiB', 'GiB'):
        if value < 1024 or unit == 'GiB':
            return f'{value:.0f} {unit}' if unit == 'B' else f'{value:.1f} {unit}'
        value /= 1024


def _time_text(ns):
    sec, nsec = divmod(ns, 1_000_000_000)
    return f'{time.strftime("%b %d %Y %H:%M:%S", time.localtime(sec))}.{nsec:09d} ' \
           f'({sec}.{nsec:09d})'


def format_info(bag):
    """The `ros2 bag info` text for an open BagReader."""
    topics = bag.topics()
    label = 'Files:'.ljust(19)
    lines = [label + os.path.basename(bag.files[0])]
    lines += [' ' * 19 + os.path.basename(f) for f in bag.files[1:]]
    lines += [
        f'{"Bag size:":<19}{_size_text(bag.size_bytes)}',
        f'{"Storage id:":<19}mcap',
        f'{"ROS Distro:":<19}{bag.metadata.get("ros_distro") or "unknown"}',
        f'{"Duration:":<19}{bag.duration_ns / 1e9:.9f}s',
        f'{"Start:":<19}{_time_text(bag.start_time_ns)}',
        f'{"End:":<19}{_time_text(bag.end_time_ns)}',
        f'{"Messages:":<19}{bag.message_count}',
        f'{"Compression:":<19}{bag.compression} (MCAP chunks)',
    ]
    label = 'Topic information: '
    for i, t in enumerate(sorted(topics.values(), key=lambda t: t.name)):
        lines.append((label if i == 0 else ' ' * len(label)) +
                     f'Topic: {t.name} | Type: {t.type} | Count: {t.message_count} | '
                     f'Serialization Format: {t.serialization_format}')
    if not topics:
        lines.append(label)
    lines += [f'{"Service:":<19}0', 'Service information: ']
    return '\n'.join(lines)


def validate_file(info):
    """(problems, notes) for one MCAP file; no problems: valid.

    Scans every record, decompresses and CRC-checks every chunk, checks the data-section CRC,
    compares each chunk index with its chunk and the Statistics with the real messages.
    (The summary CRC is checked when the reader opens the file.) Messages out of log-time
    order are only a note: rosbag2 logs receive times, which interleave across topics.
    """
    problems, notes = [], []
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
                            problems.append(f'message on channel {record.channel_id} before '
                                            'its channel record')
                        counts[record.channel_id] += 1
                        times.append(record.log_time)
                        if last_log_time is not None and record.log_time < last_log_time:
                            out_of_order += 1
                        last_log_time = record.log_time
        except ScanStop as exc:
            problems.append(str(exc))
            return problems, notes
    if data_end is None:
        problems.append('no DataEnd record')
    elif data_end[0].data_section_crc not in (0, data_end[1]):
        problems.append(f'data section CRC mismatch (DataEnd {data_end[0].data_section_crc:#010x}'
                        f', computed {data_end[1]:#010x})')
    for index in summary.chunk_indexes:
        found = chunks.pop(index.chunk_start_offset, None)
        if found is None:
            problems.append(f'chunk index points at byte {index.chunk_start_offset}, '
                            'where there is no chunk')
            continue
        length, chunk = found
        expected = (length, chunk.message_start_time, chunk.message_end_time, chunk.compression,
                    len(chunk.data), chunk.uncompressed_size)
        indexed = (index.chunk_length, index.message_start_time, index.message_end_time,
                   index.compression, index.compressed_size, index.uncompressed_size)
        if expected != indexed:
            problems.append(f'chunk index at byte {index.chunk_start_offset} disagrees with the '
                            f'chunk: index {indexed}, chunk {expected}')
    if chunks:
        problems.append(f'{len(chunks)} chunk(s) missing from the chunk index')
    stats = summary.statistics
    if stats.message_count != sum(counts.values()):
        problems.append(f'statistics say {stats.message_count} messages, the file holds '
                        f'{sum(counts.values())}')
    if {k: v for k, v in stats.channel_message_counts.items() if v} != dict(counts):
        problems.append('per-channel message counts in the statistics differ from the messages')
    if times and (stats.message_start_time, stats.message_end_time) != (min(times), max(times)):
        problems.append('statistics start/end times differ from the messages')
    if stats.chunk_count != len(summary.chunk_indexes):
        problems.append(f'statistics say {stats.chunk_count} chunks, index has '
                        f'{len(summary.chunk_indexes)}')
    for channel_id in summary.channels:
        if channel_id not in data_channels:
            problems.append(f'channel {channel_id} is only in the summary, not in the data section')
    for schema_id in summary.schemas:
        if schema_id not in data_schemas:
            problems.append(f'schema {schema_id} is only in the summary, not in the data section')
    if out_of_order:
        notes.append(f'{out_of_order} message(s) stored out of log-time order (readers sort)')
    return problems, notes


def validate_bag(bag):
    """([(file, problem)], [(file, note)]) for the bag's files and its metadata.yaml."""
    found, notes = [], []
    for info in bag.file_infos:
        problems, file_notes = validate_file(info)
        found += [(info.path, p) for p in problems]
        notes += [(info.path, n) for n in file_notes]
    # A bare file's rosbag2 record describes the whole bag it was split from: only a
    # directory's metadata.yaml must match the files.
    if os.path.isdir(bag.path) and 'message_count' in bag.metadata:
        where = os.path.join(bag.path, 'metadata.yaml')
        if bag.metadata['message_count'] != bag.message_count:
            found.append((where, f'metadata says {bag.metadata["message_count"]} messages, the '
                                 f'files hold {bag.message_count}'))
        counts = {t.name: t.message_count for t in bag.topics().values()}
        for entry in bag.metadata.get('topics_with_message_count') or []:
            name = entry.get('topic_metadata', {}).get('name')
            if name in counts and entry.get('message_count') != counts[name]:
                found.append((where, f'metadata says {entry.get("message_count")} messages on '
                                     f'{name}, the files hold {counts[name]}'))
    return found, notes


def main(path, check=True, out=print, err=None):
    """Print the info (problems go to stderr); returns the exit code."""
    bag = open_bag(path)
    out(format_info(bag))
    if not check:
        return 0
    problems, notes = validate_bag(bag)
    for where, note in notes:
        out(f'note: {where}: {note}')
    if problems:
        err = err or (lambda text: print(text, file=sys.stderr))
        err(f'INVALID bag {path}: {len(problems)} problem(s):')
        for where, problem in problems:
            err(f'  {where}: {problem}')
        return 1
    out(f'\nValid: CRCs, chunk index and statistics checked in {len(bag.files)} file(s).')
    return 0
