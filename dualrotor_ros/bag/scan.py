"""Record-by-record scan of an MCAP file, independent of its summary section.

`bag info` uses it to check a file against its own index and statistics; `bag recover` uses it to
salvage the complete records of a file whose writer was killed.
"""
import struct
import zlib
from collections.abc import Iterator
from io import BytesIO
from typing import NamedTuple

from mcap.data_stream import ReadDataStream
from mcap.opcode import Opcode
from mcap.records import (Channel, Chunk, ChunkIndex, DataEnd, Footer, Header, Message,
                          Metadata, MetadataIndex, Schema, Statistics, SummaryOffset)
from mcap.stream_reader import breakup_chunk

MAGIC = b'\x89MCAP0\r\n'
RECORD_PREFIX = struct.Struct('<BQ')
RECORD_CLASSES = {
    Opcode.HEADER: Header, Opcode.FOOTER: Footer, Opcode.SCHEMA: Schema,
    Opcode.CHANNEL: Channel, Opcode.CHUNK: Chunk, Opcode.CHUNK_INDEX: ChunkIndex,
    Opcode.STATISTICS: Statistics, Opcode.METADATA: Metadata,
    Opcode.METADATA_INDEX: MetadataIndex, Opcode.DATA_END: DataEnd,
    Opcode.SUMMARY_OFFSET: SummaryOffset,
}


class ScanStop(Exception):
    """The scan cannot go on at `offset` (truncated or corrupted record)."""

    def __init__(self, offset, problem):
        super().__init__(f'at byte {offset}: {problem}')
        self.offset = offset
        self.problem = problem


class ScannedRecord(NamedTuple):
    offset: int
    length: int        # whole record, opcode and length prefix included
    opcode: int
    record: object     # parsed mcap record, or None for opcodes not needed here


def _parse(opcode, body):
    stream = ReadDataStream(BytesIO(body))
    if opcode == Opcode.MESSAGE:
        return Message.read(stream, len(body))
    cls = RECORD_CLASSES.get(opcode)
    return cls.read(stream) if cls else None


class Scanner:
    """Iterate the records of an open binary stream of `size` bytes.

    data_section_crc: CRC-32 of every byte before the DataEnd record (what DataEnd stores),
    valid once DataEnd has been yielded.
    """

    def __init__(self, stream, size):
        self.stream = stream
        self.size = size
        self.data_section_crc = 0

    def records(self) -> Iterator[ScannedRecord]:
        self.stream.seek(0)
        magic = self.stream.read(len(MAGIC))
        if magic != MAGIC:
            raise ScanStop(0, 'not an MCAP file (bad magic)')
        crc = zlib.crc32(magic)
        offset = len(MAGIC)
        while True:
            if offset + RECORD_PREFIX.size > self.size:
                raise ScanStop(offset, 'file ends before the footer (truncated)')
            prefix = self.stream.read(RECORD_PREFIX.size)
            opcode, length = RECORD_PREFIX.unpack(prefix)
            end = offset + RECORD_PREFIX.size + length
            if end > self.size:
                raise ScanStop(offset, f'record (opcode {opcode:#04x}, {length} bytes) runs past '
                                       f'the end of the file (truncated)')
            body = self.stream.read(length)
            try:
                record = _parse(opcode, body)
            except Exception as exc:   # corrupted bytes can fail in many ways
                raise ScanStop(offset, f'unreadable record (opcode {opcode:#04x}): {exc}') from None
            if opcode == Opcode.DATA_END:
                self.data_section_crc = crc
            else:
                crc = zlib.crc32(body, zlib.crc32(prefix, crc))
            yield ScannedRecord(offset, end - offset, opcode, record)
            offset = end
            if opcode == Opcode.FOOTER:
                return


def data_records(scanner: Scanner) -> Iterator[tuple[ScannedRecord, list]]:
    """(scanned, records) for each record of the data section, chunks opened (their records
    decompressed and CRC checked); stops at DataEnd, yielded with no records."""
    for scanned in scanner.records():
        if scanned.opcode == Opcode.DATA_END:
            yield scanned, []
            return
        if scanned.opcode == Opcode.CHUNK:
            yield scanned, chunk_records(scanned.record, scanned.offset)
        else:
            yield scanned, [scanned.record]


def chunk_records(chunk: Chunk, offset: int) -> list:
    """Records inside a chunk, decompressed, CRC checked; ScanStop if it is damaged."""
    try:
        return breakup_chunk(chunk, validate_crc=True)
    except Exception as exc:
        raise ScanStop(offset, f'damaged chunk: {exc}') from None
