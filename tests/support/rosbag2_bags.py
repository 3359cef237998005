"""Bags written the way rosbag2 wrote its own test bags, for the rosbag2-compatibility tests, and
checks that the rebuilds carry what a reader of the originals must handle.

`build(name, parent)` writes one of the six bags of rosbag2's test resources record by record
(`McapFile`: ids, record order, statistics and CRCs as given), with what the originals hold:
- `talker` (v4, Go writer, `talker.mcap`): Foxy QoS with zero durations in metadata.yaml but
  2147483647 s / 4294967295 ns in the channels, `/rosout` with a 10 s lifespan.
- `wbag` (v4, five split files): 6074 String messages, 726-804 per topic, many sharing a log
  time (also across a split), one schema per channel, channel order reversed from the second
  file on, no QoS, metadata.yaml start 2623 ns / duration 411 ns that disagree with the files.
- `convert_a` (v5, `convert_a/rewriter_a_0.mcap`): empty channel QoS while metadata.yaml offers
  two profiles on a_empty, a 0-byte `test_msgs/msg/Empty` schema, a Statistics start time that
  skips the message at log time 0 (the Go writer took 0 as unset).
- `cdr_test` (v7, libmcap 0.8.0, uncompressed): the full 2462-byte `test_msgs/msg/Arrays`
  schema (with BasicTypes, Constants, Defaults), keep_last 3/4 transient-local QoS, empty hashes.
- `bag_with_topics_and_service_events` (v8, libmcap 1.1.0, a bare `.mcap`): service events
  transient local and topics volatile, RIHS01 type hashes, two `rosbag2` metadata records (an
  empty one at open), schemas and channels written just before their first message, the
  service-event schema stored as the .srv text, `/events/write_split` only in the summary and
  left out of the Statistics' channel and schema counts.
- `test_bag_for_seek` (v6): type `test_msgs/BasicTypes` (no /msg/), empty QoS string.
The message contents are our own, made to the originals' sizes and layout.

`write_rosbag2` is a generic rosbag2-like writer (python mcap) for the versioned and rig bags.
"""
import os
import random
import re
import struct
import zlib
from dataclasses import dataclass, field

import yaml
import zstandard
from mcap.data_stream import RecordBuilder
from mcap.opcode import Opcode
from mcap.reader import make_reader
from mcap.records import (Channel, Chunk, ChunkIndex, DataEnd, Footer, Header, Message,
                          MessageIndex, Metadata, MetadataIndex, Schema, Statistics,
                          SummaryOffset)
from mcap.stream_reader import StreamReader, breakup_chunk
from mcap.writer import CompressionType, Writer

from dualrotor_ros import compat
from dualrotor_ros.bag import cdr, msgdefs

MAGIC = b'\x89MCAP0\r\n'
SEPARATOR = '=' * 80
# rmw enum values (rmw/types.h), as rosbag2 stores them before metadata v9.
ENUMS = {
    'history': {'system_default': 0, 'keep_last': 1, 'keep_all': 2, 'unknown': 3},
    'reliability': {'system_default': 0, 'reliable': 1, 'best_effort': 2, 'unknown': 3,
                    'best_available': 4},
    'durability': {'system_default': 0, 'transient_local': 1, 'volatile': 2, 'unknown': 3,
                   'best_available': 4},
    'liveliness': {'system_default': 0, 'automatic': 1, 'manual_by_topic': 3, 'unknown': 4,
                   'best_available': 5},
}
FOXY_ZERO = {'sec': 0, 'nsec': 0}                      # Foxy's metadata.yaml: unset = 0
FOXY_INFINITE = {'sec': 2147483647, 'nsec': 4294967295}  # Foxy's channel QoS: infinite
INFINITE = {'sec': 9223372036, 'nsec': 854775807}

# The definitions of rosbag2's test package types as its bags store them.
PRIMITIVES = ('bool', 'byte', 'char', 'float32', 'float64', 'int8', 'uint8', 'int16', 'uint16',
              'int32', 'uint32', 'int64', 'uint64')
BASIC_TYPES = ''.join(f'{t} {t}_value\n' for t in PRIMITIVES)
CONSTANT_VALUES = ('true', '50', '100', '1.125', '1.125', '-50', '200', '-1000', '2000',
                   '-30000', '60000', '-40000000', '50000000')
ARRAY_DEFAULTS = ('[false, true, false]', '[0, 1, 255]', '[0, 1, 127]', '[1.125, 0.0, -1.125]',
                  '[3.1415, 0.0, -3.1415]', '[0, 127, -128]', '[0, 1, 255]',
                  '[0, 32767, -32768]', '[0, 1, 65535]', '[0, 2147483647, -2147483648]',
                  '[0, 1, 4294967295]', '[0, 9223372036854775807, -9223372036854775808]',
                  '[0, 1, 18446744073709551615]', '["", "max value", "min value"]')
ARRAYS = ('# Arrays of different types\n'
          + ''.join(f'{t}[3] {t}_values\n' for t in PRIMITIVES + ('string',))
          + 'BasicTypes[3] basic_types_values\nConstants[3] constants_values\n'
            'Defaults[3] defaults_values\n'
          + ''.join(f'{t}[3] {t}_values_default {d}\n'
                    for t, d in zip(PRIMITIVES + ('string',), ARRAY_DEFAULTS))
          + '# Regression test: check alignment of basic field after an array field is correct\n'
            'int32 alignment_check\n'
          + f'\n{SEPARATOR}\nMSG: test_msgs/BasicTypes\n{BASIC_TYPES}'
          + f'\n{SEPARATOR}\nMSG: test_msgs/Constants\n'
          + ''.join(f'{t} {t.upper()}_CONST={v}\n' for t, v in zip(PRIMITIVES, CONSTANT_VALUES))
          + f'\n{SEPARATOR}\nMSG: test_msgs/Defaults\n'
          + ''.join(f'{t} {t}_value {v}\n' for t, v in zip(PRIMITIVES, CONSTANT_VALUES)))
QUOTED = ('"Hello world!"', '"Hello\'world!"', '\'Hello"world!\'', "'Hello\\'world!'",
          '"Hello\\"world!"')
STRINGS = ('string string_value\n'
           + ''.join(f'string string_value_default{k} {q}\n' for k, q in enumerate(QUOTED, 1))
           + 'string STRING_CONST="Hello world!"\nstring<=22 bounded_string_value\n'
           + ''.join(f'string<=22 bounded_string_value_default{k} {q}\n'
                     for k, q in enumerate(QUOTED, 1)))
BASIC_TYPES_SRV = (BASIC_TYPES + 'string string_value\n---\n' + BASIC_TYPES
                   + 'string string_value\n')
WRITE_SPLIT_EVENT = ('# The full path of the file that was finished and closed\n'
                     'string closed_file\n'
                     '# The full path of the new file that was created to continue recording\n'
                     'string opened_file\n')
TEST_SCHEMAS = {
    'test_msgs/msg/Empty': '',
    'test_msgs/msg/BasicTypes': BASIC_TYPES,
    'test_msgs/BasicTypes': BASIC_TYPES,   # test_bag_for_seek's old naming
    'test_msgs/msg/Arrays': ARRAYS,
    'test_msgs/msg/Strings': STRINGS,
    'test_msgs/srv/BasicTypes_Event': BASIC_TYPES_SRV,
    'rosbag2_interfaces/msg/WriteSplitEvent': WRITE_SPLIT_EVENT,
}
# RIHS01 hashes as the service-events bag stores them (its types are not installed here).
TYPE_HASHES = {
    'test_msgs/msg/Strings':
        'RIHS01_eee55533636293ac7c94c62432eedb5777eb849847d2a17b4dcead8c4a20ab32',
    'test_msgs/srv/BasicTypes_Event':
        'RIHS01_5b9988a4805a06ae22dff12903a774ccda710e9514926b826ffc884e3a9a982e',
    'rosbag2_interfaces/msg/WriteSplitEvent':
        'RIHS01_5ef58f7106a5cff8f5a794028c18117ee21015850ddcc567df449f41932960f8',
}
EMPTY_CDR = b'\x00\x01\x00\x00\x00'   # CDR header + the one byte an empty struct carries


def schema_text(type_name):
    if type_name in TEST_SCHEMAS:
        return TEST_SCHEMAS[type_name]
    return msgdefs.schema_text(msgdefs.full_type_name(type_name))


def encode(type_name, message):
    """CDR bytes of a message dict: installed types through the project's encoder, the test
    types through their stored definitions (service events: `service_event_cdr`)."""
    if type_name == 'test_msgs/msg/Empty':
        return EMPTY_CDR
    if type_name in TEST_SCHEMAS:
        # mcap_ros2 cannot encode array fields that have defaults; they do not change the bytes
        text = re.sub(r'^(\S+\[3\] \S+_default) .*$', r'\1', TEST_SCHEMAS[type_name], flags=re.M)
        return compat.cdr_encoders(type_name, text)[type_name](message)
    return cdr.encode(type_name, message)


def _pad(buffer, alignment):
    """CDR alignment, counted from the end of the 4-byte encapsulation header."""
    buffer += b'\x00' * (-(len(buffer) - 4) % alignment)


def basic_types_cdr(buffer, values):
    """Append a test_msgs BasicTypes request/response (13 primitives + string_value)."""
    formats = ('?', 'B', 'B', 'f', 'd', 'b', 'B', 'h', 'H', 'i', 'I', 'q', 'Q')
    for name, fmt in zip(PRIMITIVES, formats):
        _pad(buffer, struct.calcsize(fmt))
        buffer += struct.pack('<' + fmt, values.get(f'{name}_value', 0))
    text = values.get('string_value', '').encode() + b'\x00'
    _pad(buffer, 4)
    buffer += struct.pack('<I', len(text)) + text


def service_event_cdr(event_type, stamp_ns, client_gid, sequence_number, request=None,
                      response=None):
    """test_msgs/srv/BasicTypes_Event packed by hand (ServiceEventInfo, request[<=1],
    response[<=1]), independent of any ros2msg parser."""
    buffer = bytearray(b'\x00\x01\x00\x00')
    buffer += struct.pack('<B', event_type)
    _pad(buffer, 4)
    buffer += struct.pack('<iI', stamp_ns // 10**9, stamp_ns % 10**9)
    buffer += bytes(client_gid)
    _pad(buffer, 8)
    buffer += struct.pack('<q', sequence_number)
    for part in (request, response):
        _pad(buffer, 4)
        buffer += struct.pack('<I', 0 if part is None else 1)
        if part is not None:
            basic_types_cdr(buffer, part)
    return bytes(buffer)


def string_message(text):
    return encode('std_msgs/msg/String', {'data': text})


# -- QoS as rosbag2 stores it -------------------------------------------------------------------

def profile(history=3, depth=0, reliability=1, durability=2, liveliness=1, deadline=INFINITE,
            lifespan=INFINITE, lease=INFINITE):
    """One offered profile with rmw's integer enums (metadata v4-v8)."""
    return {'history': history, 'depth': depth, 'reliability': reliability,
            'durability': durability, 'deadline': dict(deadline), 'lifespan': dict(lifespan),
            'liveliness': liveliness, 'liveliness_lease_duration': dict(lease),
            'avoid_ros_namespace_conventions': False}


def qos_text(profiles):
    """The YAML string rosbag2 (yaml-cpp) writes for a list of profiles; '' for none."""
    lines = []
    for p in profiles:
        lines += [f'- history: {p["history"]}', f'  depth: {p["depth"]}',
                  f'  reliability: {p["reliability"]}', f'  durability: {p["durability"]}']
        for key in ('deadline', 'lifespan'):
            lines += [f'  {key}:', f'    sec: {p[key]["sec"]}', f'    nsec: {p[key]["nsec"]}']
        lines += [f'  liveliness: {p["liveliness"]}', '  liveliness_lease_duration:',
                  f'    sec: {p["liveliness_lease_duration"]["sec"]}',
                  f'    nsec: {p["liveliness_lease_duration"]["nsec"]}',
                  '  avoid_ros_namespace_conventions: false']
    return '\n'.join(lines)


def qos_for_version(profiles, version):
    """v9-style QoS dicts -> what that metadata version stores (integer enums before v9)."""
    if version >= 9:
        return [dict(p) for p in profiles]
    return [{k: ENUMS[k][v] if k in ENUMS else v for k, v in p.items()} for p in profiles]


def qos_string(profiles, version):
    return yaml.safe_dump(qos_for_version(profiles, version), sort_keys=False) if profiles else ''


# -- an MCAP file written record by record -----------------------------------------------------

def _record_bytes(record):
    builder = RecordBuilder()
    record.write(builder)
    return builder.end()


class McapFile:
    """One MCAP file: Header, metadata records given before the first message, one chunk with
    the schema/channel/message records in call order, its message indexes, the later metadata
    records, DataEnd, then the summary (every schema and channel, Statistics, chunk and
    metadata indexes, summary offsets) and a Footer with the summary CRC."""

    def __init__(self, library, compression='', chunk_crc=False):
        self.library, self.compression, self.chunk_crc = library, compression, chunk_crc
        self.schemas, self.channels = {}, {}
        self.chunk_records, self.before, self.after = [], [], []
        self.messages = []

    def schema(self, schema_id, name, text, in_data_section=True):
        record = Schema(id=schema_id, name=name, encoding='ros2msg', data=text.encode())
        self.schemas[schema_id] = record
        if in_data_section:
            self.chunk_records.append(record)

    def channel(self, channel_id, topic, schema_id, metadata, in_data_section=True):
        record = Channel(id=channel_id, topic=topic, message_encoding='cdr',
                         schema_id=schema_id, metadata=dict(metadata))
        self.channels[channel_id] = record
        if in_data_section:
            self.chunk_records.append(record)

    def message(self, channel_id, log_time, data, sequence=0):
        record = Message(channel_id=channel_id, sequence=sequence, log_time=log_time,
                         publish_time=log_time, data=data)
        self.messages.append(record)
        self.chunk_records.append(record)

    def metadata(self, name, values):
        record = Metadata(name=name, metadata=values)
        (self.after if self.messages else self.before).append(record)

    def write(self, path, index_order=None, **statistics):
        out = bytearray(MAGIC) + _record_bytes(Header(profile='ros2', library=self.library))
        metadata_indexes = []

        def add_metadata(records):
            for record in records:
                data = _record_bytes(record)
                metadata_indexes.append(MetadataIndex(offset=len(out), length=len(data),
                                                      name=record.name))
                out.extend(data)

        add_metadata(self.before)
        inner, offsets = bytearray(), {}
        for record in self.chunk_records:
            if isinstance(record, Message):
                offsets.setdefault(record.channel_id, []).append((record.log_time, len(inner)))
            inner += _record_bytes(record)
        times = [m.log_time for m in self.messages]
        data = zstandard.compress(bytes(inner)) if self.compression == 'zstd' else bytes(inner)
        chunk = Chunk(compression=self.compression, data=data,
                      message_start_time=min(times), message_end_time=max(times),
                      uncompressed_crc=zlib.crc32(inner) if self.chunk_crc else 0,
                      uncompressed_size=len(inner))
        chunk_start = len(out)
        out += _record_bytes(chunk)
        chunk_length = len(out) - chunk_start
        index_offsets = {}
        index_start = len(out)
        for channel_id in index_order or sorted(offsets):
            index_offsets[channel_id] = len(out)
            out += _record_bytes(MessageIndex(channel_id=channel_id, records=offsets[channel_id]))
        index_length = len(out) - index_start
        add_metadata(self.after)
        out += _record_bytes(DataEnd(data_section_crc=0))
        summary_start = len(out)
        counts = {}
        for m in self.messages:
            counts[m.channel_id] = counts.get(m.channel_id, 0) + 1
        stats = dict(message_count=len(self.messages), schema_count=len(self.schemas),
                     channel_count=len(self.channels), attachment_count=0,
                     metadata_count=len(self.before) + len(self.after), chunk_count=1,
                     message_start_time=min(times), message_end_time=max(times),
                     channel_message_counts=counts)
        stats.update(statistics)
        groups = [(Opcode.SCHEMA, [self.schemas[k] for k in sorted(self.schemas)]),
                  (Opcode.CHANNEL, [self.channels[k] for k in sorted(self.channels)]),
                  (Opcode.STATISTICS, [Statistics(**stats)]),
                  (Opcode.CHUNK_INDEX, [ChunkIndex(
                      message_start_time=chunk.message_start_time,
                      message_end_time=chunk.message_end_time, chunk_start_offset=chunk_start,
                      chunk_length=chunk_length, message_index_offsets=index_offsets,
                      message_index_length=index_length, compression=self.compression,
                      compressed_size=len(data), uncompressed_size=len(inner))])]
        if metadata_indexes:
            groups.append((Opcode.METADATA_INDEX, metadata_indexes))
        summary_offsets = []
        for opcode, records in groups:
            start = len(out)
            for record in records:
                out += _record_bytes(record)
            summary_offsets.append(SummaryOffset(group_opcode=opcode, group_start=start,
                                                 group_length=len(out) - start))
        summary_offset_start = len(out)
        for record in summary_offsets:
            out += _record_bytes(record)
        crc = zlib.crc32(out[summary_start:])
        crc = zlib.crc32(struct.pack('<BQQQ', Opcode.FOOTER, 20, summary_start,
                                     summary_offset_start), crc)
        out += _record_bytes(Footer(summary_start=summary_start,
                                    summary_offset_start=summary_offset_start, summary_crc=crc))
        out += MAGIC
        with open(path, 'wb') as f:
            f.write(out)


# -- metadata.yaml ------------------------------------------------------------------------------

def topic_entry(name, type_name, count, qos, version, type_hash=''):
    meta = {'name': name, 'type': type_name, 'serialization_format': 'cdr',
            'offered_qos_profiles': qos}
    if version >= 7:
        meta['type_description_hash'] = type_hash
    return {'topic_metadata': meta, 'message_count': count}


def bag_metadata(version, entries, files, start, duration, total=None):
    """The BagMetadata mapping of that version; files: [(path, start, duration, count)]."""
    data = {'version': version, 'storage_identifier': 'mcap',
            'duration': {'nanoseconds': duration},
            'starting_time': {'nanoseconds_since_epoch': start},
            'message_count': sum(e['message_count'] for e in entries) if total is None else total,
            'topics_with_message_count': entries, 'compression_format': '',
            'compression_mode': '', 'relative_file_paths': [f[0] for f in files]}
    if version >= 5:
        data['files'] = [{'path': p, 'starting_time': {'nanoseconds_since_epoch': s},
                          'duration': {'nanoseconds': d}, 'message_count': c}
                         for p, s, d, c in files]
    if version >= 6:
        data['custom_data'] = None
    if version >= 8:
        data['ros_distro'] = ''
    return data


def write_metadata_yaml(directory, data):
    with open(os.path.join(directory, 'metadata.yaml'), 'w') as f:
        yaml.safe_dump({'rosbag2_bagfile_information': data}, f, sort_keys=False)
    return data


# -- the six bags of rosbag2's test resources ---------------------------------------------------

GO_WRITER = 'mcap go #(devel)'


def talker_like(directory):
    """v4, `talker.mcap`: /rosout (Log) and /topic (String) 10 each, /parameter_events without
    messages; channel order /rosout, /parameter_events, /topic; sequence counts per channel."""
    os.makedirs(directory)
    types = {'/rosout': 'rcl_interfaces/msg/Log',
             '/parameter_events': 'rcl_interfaces/msg/ParameterEvent',
             '/topic': 'std_msgs/msg/String'}
    durability = {'/rosout': 1, '/parameter_events': 2, '/topic': 2}
    lifespan = {'/rosout': {'sec': 10, 'nsec': 0}}
    f = McapFile(GO_WRITER, 'zstd', chunk_crc=True)
    for channel_id, name in enumerate(types, 1):
        f.schema(channel_id, types[name], schema_text(types[name]))
        f.channel(channel_id, name, channel_id, {'offered_qos_profiles': qos_text([profile(
            durability=durability[name], deadline=FOXY_INFINITE,
            lifespan=lifespan.get(name, FOXY_INFINITE), lease=FOXY_INFINITE)])})
    t0 = 1_585_866_235_112_411_371
    times = []
    for k in range(10):
        t = t0 + k * 500_000_000 + (k * 37_211) % 90_000
        f.message(1, t, encode(types['/rosout'], {
            'stamp': {'sec': t // 10**9, 'nanosec': t % 10**9 - 280_683}, 'level': 20,
            'name': 'minimal_publisher', 'msg': f"Publishing: 'Hello, world! {k}'",
            'file': 'lambda.cpp', 'function': 'operator()', 'line': 38}), sequence=k)
        t_topic = t + 197_697 + 30_000_000 * (k == 9)
        f.message(3, t_topic, string_message(f'Hello, world! {k}'), sequence=k)
        times += [t, t_topic]
    f.write(os.path.join(directory, 'talker.mcap'))
    entries = [topic_entry(name, types[name], 0 if name == '/parameter_events' else 10,
                           qos_text([profile(durability=durability[name], deadline=FOXY_ZERO,
                                             lifespan=lifespan.get(name, FOXY_ZERO),
                                             lease=FOXY_ZERO)]), 4)
               for name in ('/topic', '/rosout', '/parameter_events')]
    return write_metadata_yaml(directory, bag_metadata(
        4, entries, [('talker.mcap', None, None, None)], min(times), max(times) - min(times)))


WBAG_TOPICS = ('AAA', 'BBB', 'CCC', 'DDD', 'EEE', 'FFF', 'GGG', 'HHH')
WBAG_COUNTS = {'AAA': 804, 'BBB': 742, 'CCC': 742, 'DDD': 753, 'EEE': 804, 'FFF': 772,
               'GGG': 731, 'HHH': 726}
WBAG_FILE_COUNTS = (1246, 1240, 1240, 1240, 1108)
WBAG_YAML_ORDER = ('HHH', 'GGG', 'FFF', 'EEE', 'CCC', 'DDD', 'BBB', 'AAA')


def wbag_messages():
    """[(topic, log time ns, text)]: 6074 messages at log times 1000-2998 ns, several per
    nanosecond, topics in a seeded random order with the original's counts."""
    rng = random.Random(2024)
    topics = [t for t in WBAG_TOPICS for _ in range(WBAG_COUNTS[t])]
    rng.shuffle(topics)
    ticks = sorted([0, 1998] + [rng.randrange(1999) for _ in range(len(topics) - 2)])
    for split in (2486, 4966):   # as in the original, a log time on both sides of a split
        ticks[split] = ticks[split - 1]
    messages, index_in_tick = [], {}
    for topic, tick in zip(topics, ticks):
        j = index_in_tick.get(tick, 0)
        index_in_tick[tick] = j + 1
        messages.append((topic, 1000 + tick, f'Hello, world! {tick} - {j}'))
    return messages


def wbag_like(directory):
    """v4, five split files `wbag_<i>.mcap` of 1246/1240/1240/1240/1108 messages; each file
    registers one schema per channel (AAA..HHH, from the second file HHH..AAA with DDD before
    CCC), empty QoS; metadata.yaml's start and duration are not the files'."""
    os.makedirs(directory)
    messages = wbag_messages()
    first = 0
    for index, count in enumerate(WBAG_FILE_COUNTS):
        order = WBAG_TOPICS if index == 0 else WBAG_YAML_ORDER
        f = McapFile(GO_WRITER, 'zstd', chunk_crc=True)
        ids = {}
        for channel_id, name in enumerate(order, 1):
            f.schema(channel_id, 'std_msgs/msg/String', schema_text('std_msgs/msg/String'))
            f.channel(channel_id, name, channel_id, {'offered_qos_profiles': ''})
            ids[name] = channel_id
        sequence = {}
        for topic, log_ns, text in messages[first:first + count]:
            f.message(ids[topic], log_ns, string_message(text), sequence.get(topic, 0))
            sequence[topic] = sequence.get(topic, 0) + 1
        first += count
        f.write(os.path.join(directory, f'wbag_{index}.mcap'))
    entries = [topic_entry(n, 'std_msgs/msg/String', WBAG_COUNTS[n], '', 4)
               for n in WBAG_YAML_ORDER]
    return write_metadata_yaml(directory, bag_metadata(
        4, entries, [(f'wbag_{i}.mcap', 0, 0, 0) for i in range(5)], 2623, 411))


def convert_a_like(directory):
    """v5, `convert_a/rewriter_a_0.mcap`: a_empty (Empty, 0-byte schema) 100 and b_basictypes
    50 from log time 0; channel QoS empty, metadata.yaml offers two profiles on a_empty; the
    Statistics start time skips the message at 0."""
    os.makedirs(directory)
    f = McapFile(GO_WRITER, 'zstd', chunk_crc=True)
    f.schema(1, 'test_msgs/msg/Empty', '')
    f.channel(1, 'a_empty', 1, {'offered_qos_profiles': ''})
    f.schema(2, 'test_msgs/msg/BasicTypes', BASIC_TYPES)
    f.channel(2, 'b_basictypes', 2, {'offered_qos_profiles': ''})
    empty_times = [0] + [t for k in range(1, 50) for t in (2 * k, 2 * k)] + [100]
    messages = [(1, ms) for ms in empty_times] + [(2, 2 * k + 1) for k in range(50)]
    sequence = {1: 0, 2: 0}
    for channel_id, ms in sorted(messages, key=lambda m: (m[1], m[0])):
        data = EMPTY_CDR if channel_id == 1 else encode('test_msgs/msg/BasicTypes', {
            'uint8_value': 100, 'int32_value': sequence[2]})
        f.message(channel_id, ms * 1_000_000, data, sequence[channel_id])
        sequence[channel_id] += 1
    f.write(os.path.join(directory, 'rewriter_a_0.mcap'), message_start_time=1_000_000)
    keep_last_1 = profile(history=1, depth=1, reliability=1, durability=1)
    entries = [topic_entry('a_empty', 'test_msgs/msg/Empty', 100, qos_text(
        [keep_last_1, profile(history=1, depth=2, reliability=2, durability=1)]), 5),
        topic_entry('b_basictypes', 'test_msgs/msg/BasicTypes', 50, qos_text([keep_last_1]), 5)]
    return write_metadata_yaml(directory, bag_metadata(
        5, entries, [('rewriter_a_0.mcap', 0, 100_000_000, 150)], 0, 100_000_000))


LIBMCAP_08 = 'libmcap 0.8.0'


def cdr_test_like(directory):
    """v7, libmcap 0.8.0, uncompressed: /test_topic (BasicTypes) 3 and /array_topic (Arrays, the
    full 2462-byte schema) 4; each schema and channel right before its first message."""
    os.makedirs(directory)
    f = McapFile(LIBMCAP_08)
    qos = {1: qos_text([profile(depth=3, durability=1, deadline=FOXY_ZERO, lifespan=FOXY_ZERO,
                                lease=FOXY_ZERO)]),
           2: qos_text([profile(depth=4, durability=1, deadline=FOXY_ZERO, lifespan=FOXY_ZERO,
                                lease=FOXY_ZERO)])}
    t0 = 1_586_406_456_763_032_325
    basic = encode('test_msgs/msg/BasicTypes', {'int32_value': 123})
    values = {f'{t}_values_default': yaml.safe_load(d)
              for t, d in zip(PRIMITIVES + ('string',), ARRAY_DEFAULTS)}
    values.update({f'{t}_values': [0.0 if t.startswith('float') else 0] * 3 for t in PRIMITIVES})
    values.update(bool_values=[True, False, True], basic_types_values=[{}, {}, {}],
                  string_values=['Complex Hello1', 'Complex Hello2', 'Complex Hello3'],
                  constants_values=[{}, {}, {}], defaults_values=[{}, {}, {}])
    arrays = encode('test_msgs/msg/Arrays', values)
    timeline = [(1, 0), (2, 19_651_175), (1, 49_957_600), (2, 51_017_275), (1, 100_350_303),
                (2, 103_298_199), (2, 151_137_181)]
    for channel_id, offset in timeline:
        if channel_id not in f.channels:
            name, type_name = {1: ('/test_topic', 'test_msgs/msg/BasicTypes'),
                               2: ('/array_topic', 'test_msgs/msg/Arrays')}[channel_id]
            f.schema(channel_id, type_name, TEST_SCHEMAS[type_name])
            f.channel(channel_id, name, channel_id, {'offered_qos_profiles': qos[channel_id],
                                                     'topic_type_hash': ''})
        f.message(channel_id, t0 + offset, basic if channel_id == 1 else arrays)
    f.write(os.path.join(directory, 'cdr_test_0.mcap'), index_order=[2, 1])
    entries = [topic_entry('/array_topic', 'test_msgs/msg/Arrays', 4, qos[2], 7),
               topic_entry('/test_topic', 'test_msgs/msg/BasicTypes', 3, qos[1], 7)]
    return write_metadata_yaml(directory, bag_metadata(
        7, entries, [('cdr_test_0.mcap', t0, 151_137_181, 7)], t0, 151_137_181))


SERVICE_BAG = 'bag_with_topics_and_service_events'
# (channel id, topic, schema id, type, durability): the recorder's subscription order.
SERVICE_CHANNELS = (
    (1, '/test_topic2', 1, 'test_msgs/msg/Strings', 2),
    (2, '/test_topic1', 1, 'test_msgs/msg/Strings', 2),
    (3, '/test_service2/_service_event', 2, 'test_msgs/srv/BasicTypes_Event', 1),
    (4, '/test_service1/_service_event', 2, 'test_msgs/srv/BasicTypes_Event', 1),
    (5, '/events/write_split', 3, 'rosbag2_interfaces/msg/WriteSplitEvent', 2))
REQUEST_SENT, RESPONSE_RECEIVED = 0, 3


def service_events():
    """[(channel id, log ns, event dict)] of two calls to each service (client side events)."""
    t0 = 1_699_345_836_270_074_454
    events = []
    for call in range(2):
        for k, (channel_id, offset) in enumerate(((4, 0), (3, 82_620))):
            gid = bytes([1, 15, 235, 125, 211, 122, 55, 121, 0, 0, 3, 0, 0, 0, 9 + 8 * k, 3])
            start = t0 + call * 10_271_865 + offset
            request = {'int32_value': 10 * call + k, 'string_value': f'call {call}'}
            response = {'int32_value': 10 * call + k + 1, 'string_value': f'done {call}'}
            events.append((channel_id, start, dict(
                event_type=REQUEST_SENT, stamp_ns=start - 70_000, client_gid=gid,
                sequence_number=call + 1, request=request)))
            events.append((channel_id, start + 46_823, dict(
                event_type=RESPONSE_RECEIVED, stamp_ns=start + 35_000, client_gid=gid,
                sequence_number=call + 1, response=response)))
    return sorted(events, key=lambda e: e[1])


def service_events_like(directory):
    """v8, libmcap 1.1.0, uncompressed, one bare file: 8 service events and /test_topic1,
    /test_topic2 one each; /events/write_split only in the summary."""
    os.makedirs(directory)
    t0 = 1_699_345_836_270_074_454
    f = McapFile('libmcap 1.1.0')
    file_name = f'{SERVICE_BAG}.mcap'
    recorded_as = 'get_service_info_for_bag_with_topics_and_services_1_mcap_0.mcap'

    def qos(durability):
        return qos_text([profile(durability=durability)])

    def record(entries, start, duration, count):
        data = bag_metadata(8, entries, [(recorded_as, start, duration, count)], start,
                            duration)
        return {'serialized_metadata': yaml.safe_dump(data, sort_keys=False)}

    f.metadata('rosbag2', record([], 2**63 - 1, 0, 0))   # written when the bag is opened
    timeline = [(c, t, service_event_cdr(**e)) for c, t, e in service_events()]
    timeline += [(2, t0 + 20_457_908, encode('test_msgs/msg/Strings', {})),
                 (1, t0 + 70_653_944, encode('test_msgs/msg/Strings', {}))]
    by_id = {c[0]: c for c in SERVICE_CHANNELS}
    for channel_id, log_ns, data in sorted(timeline, key=lambda m: m[1]):
        if channel_id not in f.channels:   # registered when its first message is written
            _, topic, schema_id, type_name, durability = by_id[channel_id]
            if schema_id not in f.schemas:
                f.schema(schema_id, type_name, TEST_SCHEMAS[type_name])
            f.channel(channel_id, topic, schema_id, {'offered_qos_profiles': qos(durability),
                                                     'topic_type_hash': TYPE_HASHES[type_name]})
        f.message(channel_id, log_ns, data)
    _, topic, schema_id, type_name, durability = SERVICE_CHANNELS[-1]
    f.schema(schema_id, type_name, TEST_SCHEMAS[type_name], in_data_section=False)
    f.channel(5, topic, schema_id, {'offered_qos_profiles': qos(durability),
                                    'topic_type_hash': TYPE_HASHES[type_name]},
              in_data_section=False)
    counts = {1: 1, 2: 1, 3: 4, 4: 4, 5: 0}
    entries = [topic_entry(topic, type_name, counts[c], qos(d), 8, TYPE_HASHES[type_name])
               for c, topic, _, type_name, d in sorted(SERVICE_CHANNELS, key=lambda c: c[1])]
    duration = 70_653_944
    f.metadata('rosbag2', record(entries, t0, duration, 10))
    # libmcap counted only the channels and schemas that had a message
    f.write(os.path.join(directory, file_name), channel_count=4, schema_count=2)
    return write_metadata_yaml(directory, bag_metadata(
        8, entries, [(file_name, t0, duration, 10)], t0, duration))


def seek_like(directory):
    """v6, libmcap 0.8.0, uncompressed: topic1 of type `test_msgs/BasicTypes` (no /msg/), 5
    messages at 1.0-1.4 s, empty QoS string."""
    os.makedirs(directory)
    f = McapFile(LIBMCAP_08)
    f.schema(1, 'test_msgs/BasicTypes', BASIC_TYPES)
    f.channel(1, 'topic1', 1, {'offered_qos_profiles': ''})
    for k in range(5):
        f.message(1, 1_000_000_000 + k * 100_000_000,
                  encode('test_msgs/BasicTypes', {'int32_value': k + 1}))
    f.write(os.path.join(directory, 'test_bag_for_seek_0.mcap'))
    entries = [topic_entry('topic1', 'test_msgs/BasicTypes', 5, '', 6)]
    return write_metadata_yaml(directory, bag_metadata(
        6, entries, [('test_bag_for_seek_0.mcap', 1_000_000_000, 400_000_000, 5)],
        1_000_000_000, 400_000_000))


# name: (builder, expected {topic: count}, services {service: (type, events)})
LIKE = {
    'talker': (talker_like, {'/topic': 10, '/rosout': 10, '/parameter_events': 0}, {}),
    'wbag': (wbag_like, dict(WBAG_COUNTS), {}),
    'convert_a': (convert_a_like, {'a_empty': 100, 'b_basictypes': 50}, {}),
    'cdr_test': (cdr_test_like, {'/test_topic': 3, '/array_topic': 4}, {}),
    SERVICE_BAG: (
        service_events_like, {'/test_topic1': 1, '/test_topic2': 1, '/events/write_split': 0},
        {'/test_service1': ('test_msgs/srv/BasicTypes', 4),
         '/test_service2': ('test_msgs/srv/BasicTypes', 4)}),
    'test_bag_for_seek': (seek_like, {'topic1': 5}, {}),
}
# The bag file names of the originals.
FILES = {
    'talker': ['talker.mcap'], 'wbag': [f'wbag_{i}.mcap' for i in range(5)],
    'convert_a': ['rewriter_a_0.mcap'], 'cdr_test': ['cdr_test_0.mcap'],
    SERVICE_BAG: [f'{SERVICE_BAG}.mcap'], 'test_bag_for_seek': ['test_bag_for_seek_0.mcap'],
}


def build(name, parent):
    """Write the `name`-like bag under `parent`; returns its directory."""
    directory = os.path.join(str(parent), name)
    LIKE[name][0](directory)
    return directory


# -- a generic rosbag2-like writer (versioned and rig bags of the other tests) -----------------

@dataclass
class Topic:
    name: str
    type: str
    qos: list = field(default_factory=list)    # v9-style dicts (string enums)

    @property
    def type_hash(self):
        try:
            return msgdefs.type_hash(msgdefs.full_type_name(self.type))
        except (msgdefs.MessageDefinitionError, OSError):
            return ''


def metadata(version, name, topics, counts, files, ros_distro=''):
    """The BagMetadata mapping of that version, consistent with the files."""
    starts = [f['start'] for f in files if f['count']]
    ends = [f['end'] for f in files if f['count']]
    start, end = (min(starts), max(ends)) if starts else (0, 0)
    entries = [topic_entry(t.name, t.type, counts.get(t.name, 0),
                           qos_for_version(t.qos, version) if version >= 9
                           else qos_string(t.qos, version), version, t.type_hash)
               for t in topics]
    data = bag_metadata(version, entries, [(f['path'], f['start'], f['end'] - f['start'],
                                            f['count']) for f in files], start, end - start)
    if version >= 8:
        data['ros_distro'] = ros_distro
    return data


def write_rosbag2(directory, version, topics, messages, files=1, ros_distro=''):
    """Write a bag directory as rosbag2's writer does (python mcap); returns the metadata.

    messages: (topic name, log time ns, CDR bytes) in time order, dealt into `files` split
    files `<name>_<i>.mcap` of about equal counts, each registering the topics in its own order.
    """
    os.makedirs(directory)
    name = os.path.basename(os.path.normpath(directory))
    messages = list(messages)
    per_file = -(-len(messages) // files) if messages else 0
    file_rows, counts = [], {}
    for index in range(files):
        part = messages[index * per_file:(index + 1) * per_file]
        path = f'{name}_{index}.mcap'
        with open(os.path.join(directory, path), 'wb') as stream:
            writer = Writer(stream, compression=CompressionType.ZSTD)
            writer.start(profile='ros2', library='rosbag2-like test writer')
            schemas, channels = {}, {}
            for t in (topics if index % 2 == 0 else topics[::-1]):
                if t.type not in schemas:
                    schemas[t.type] = writer.register_schema(t.type, 'ros2msg',
                                                             schema_text(t.type).encode())
                meta = {'offered_qos_profiles': qos_string(t.qos, version)}
                if version >= 7:
                    meta['topic_type_hash'] = t.type_hash
                channels[t.name] = writer.register_channel(t.name, 'cdr', schemas[t.type], meta)
            for topic, log_ns, data in part:
                writer.add_message(channels[topic], log_ns, data, log_ns)
                counts[topic] = counts.get(topic, 0) + 1
            file_rows.append({'path': path, 'count': len(part),
                              'start': min((m[1] for m in part), default=0),
                              'end': max((m[1] for m in part), default=0)})
            if version >= 8:
                writer.add_metadata('rosbag2', {'serialized_metadata': yaml.safe_dump(
                    metadata(version, name, topics, counts, file_rows, ros_distro),
                    sort_keys=False)})
            writer.finish()
    return write_metadata_yaml(directory, metadata(version, name, topics, counts, file_rows,
                                                   ros_distro))


# -- the rebuilds hold what rosbag2's bags hold -------------------------------------------------

def records(path):
    """Every record of a file in file order, chunk contents inline, up to DataEnd."""
    out = []
    with open(path, 'rb') as stream:
        for record in StreamReader(stream, emit_chunks=True).records:
            kind = type(record).__name__
            if kind == 'DataEnd':
                break
            out += list(breakup_chunk(record)) if kind == 'Chunk' else [record]
    return out


def summary(path):
    with open(path, 'rb') as stream:
        return make_reader(stream).get_summary()


def yaml_metadata(directory):
    with open(os.path.join(directory, 'metadata.yaml')) as f:
        return yaml.safe_load(f)['rosbag2_bagfile_information']


def log_times(directory, name):
    return [m.log_time for f in FILES[name] for m in records(os.path.join(directory, f))
            if isinstance(m, Message)]
