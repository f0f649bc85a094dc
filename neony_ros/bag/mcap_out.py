"""McapOut: a chunked MCAP file written with little Python per message (no rclpy).

It writes what ``mcap.writer.Writer`` (mcap-python 1.6, chunked, every index, CRCs on, no
data-section CRC) writes for the same calls, byte for byte (``test/test_bag_mcap_out.py``
checks it): schema and channel records in the open chunk, message indexes after each chunk,
and at the end a summary of schemas, channels, statistics, chunk, attachment and metadata
indexes, summary offsets and a footer with the summary's CRC. The records written once per file
or per chunk are the mcap library's own (``mcap.records``); a message record (opcode 0x05,
u64 length, u16 channel id, u32 sequence, u64 log time, u64 publish time, data) is packed here
straight into the chunk's buffer, with its message-index entry kept as two integers, so a
message costs one ``struct.pack`` and a few appends instead of the library's record objects.

Chunks end only when :meth:`end_chunk` is called (the bag writer decides by size and age); a
chunk without messages is not written and its schema and channel records stay for the next.
"""

import struct
import zlib

from mcap.data_stream import RecordBuilder
from mcap.opcode import Opcode
from mcap.records import (
    Channel,
    ChunkIndex,
    DataEnd,
    Footer,
    Header,
    Metadata,
    MetadataIndex,
    Schema,
    Statistics,
    SummaryOffset,
)

try:
    import lz4.frame as _lz4_frame
except ImportError:  # pragma: no cover - lz4 is a dependency of the project
    _lz4_frame = None
try:
    import zstandard as _zstandard
except ImportError:  # pragma: no cover - zstandard is a dependency of the project
    _zstandard = None

MAGIC = b'\x89MCAP0\r\n'
#: Chunk compressions: name -> the ``compression`` string of the chunk record.
COMPRESSION_NAMES = {'none': '', 'zstd': 'zstd', 'lz4': 'lz4'}
# A message record's fixed part: opcode, record length, channel id, sequence, log, publish time.
_MESSAGE = struct.Struct('<BQHIQQ')
#: Bytes a message record adds to a chunk besides its data.
MESSAGE_OVERHEAD = _MESSAGE.size
_MESSAGE_FIELDS = _MESSAGE.size - 9  # the record length counts what follows opcode and length
_MESSAGE_INDEX = struct.Struct('<BQHI')  # opcode, record length, channel id, entries' length
# A chunk record up to its compression's name: opcode, record length, message start and end
# time, uncompressed size and CRC, the name's length.
_CHUNK_HEAD = struct.Struct('<BQQQQII')
_U64 = struct.Struct('<Q')
_FOOTER_HEAD = struct.Struct('<BQQQ')  # opcode, length, summary start, summary offset start


def _compressor(compression: str):
    if compression == 'lz4':
        if _lz4_frame is None:  # pragma: no cover
            raise ValueError('lz4 compression needs the lz4 package')
        return _lz4_frame.compress
    if compression == 'zstd':
        if _zstandard is None:  # pragma: no cover
            raise ValueError('zstd compression needs the zstandard package')
        return _zstandard.compress
    return None


class McapOut:
    """One MCAP file on ``stream`` (``write(bytes)`` and ``tell()``).

    ``compression``: a key of :data:`COMPRESSION_NAMES`.
    """

    def __init__(self, stream, compression: str = 'zstd'):
        self._stream = stream
        self._compression = COMPRESSION_NAMES[compression]
        self._compress = _compressor(compression)
        self._schemas: dict[int, Schema] = {}
        self._channels: dict[int, Channel] = {}
        self._chunk_indexes: list[ChunkIndex] = []
        self._metadata_indexes: list[MetadataIndex] = []
        self._counts: dict[int, int] = {}  # channel -> messages, in the order of their first
        self._message_count = 0
        self._start = self._end = 0
        self._chunk = bytearray()
        self._new_chunk()

    def _new_chunk(self) -> None:
        self._chunk_messages = 0
        self._chunk_start = self._chunk_end = 0
        # channel -> [log time, offset, log time, offset, ...] of its messages in the chunk
        self._index: dict[int, list[int]] = {}

    def _record(self, record) -> bytes:
        builder = RecordBuilder()
        record.write(builder)
        return builder.end()

    # -- the data section ------------------------------------------------------------------

    def start(self, profile: str, library: str) -> None:
        """Write the magic and the header."""
        self._stream.write(MAGIC)
        self._stream.write(self._record(Header(profile, library)))

    def register_schema(self, name: str, encoding: str, data: bytes) -> int:
        """Add a schema (to the open chunk); return its id (1, 2, ...)."""
        schema = Schema(id=len(self._schemas) + 1, data=data, encoding=encoding, name=name)
        self._schemas[schema.id] = schema
        self._chunk += self._record(schema)
        return schema.id

    def register_channel(self, topic: str, message_encoding: str, schema_id: int,
                         metadata: dict[str, str]) -> int:
        """Add a channel (to the open chunk); return its id (1, 2, ...)."""
        channel = Channel(id=len(self._channels) + 1, topic=topic,
                          message_encoding=message_encoding, schema_id=schema_id,
                          metadata=metadata)
        self._channels[channel.id] = channel
        self._chunk += self._record(channel)
        return channel.id

    def add_metadata(self, name: str, data: dict[str, str]) -> None:
        """Write a metadata record now (outside any chunk) and index it."""
        raw = self._record(Metadata(name=name, metadata=data))
        self._metadata_indexes.append(MetadataIndex(offset=self._stream.tell(), length=len(raw),
                                                    name=name))
        self._stream.write(raw)

    @property
    def chunk_messages(self) -> int:
        """Messages in the open chunk."""
        return self._chunk_messages

    def add_messages(self, channel: int, log_time: int, items, first: int = 0,
                     budget: int = -1) -> tuple[int, int]:
        """Append messages of one channel, all logged at ``log_time``, to the open chunk.

        ``items``: ``(data, publish_time)`` pairs, a publish time of None meaning the log time;
        from ``items[first]`` on, until the messages' data plus :data:`MESSAGE_OVERHEAD` each
        reach ``budget`` bytes (the message that reaches it included; -1: no limit). Returns
        the index after the last message appended and the bytes they count.
        """
        chunk = self._chunk
        index = self._index.get(channel)
        if index is None:
            index = self._index[channel] = []
        pack = _MESSAGE.pack
        fields = _MESSAGE_FIELDS
        spent = 0
        i, n = first, len(items)
        while i < n:
            data, publish = items[i]
            i += 1
            index += (log_time, len(chunk))
            chunk += pack(5, fields + len(data), channel, 0, log_time,
                          log_time if publish is None else publish)
            chunk += data
            spent += MESSAGE_OVERHEAD + len(data)
            if 0 <= budget <= spent:
                break
        count = i - first
        if count:
            self._note(channel, log_time, count)
        return i, spent

    def _note(self, channel: int, log_time: int, count: int) -> None:
        """Count ``count`` messages of ``channel`` at ``log_time`` in the file and the chunk."""
        self._start = min(self._start, log_time) if self._message_count else log_time
        self._end = max(self._end, log_time)
        self._message_count += count
        self._counts[channel] = self._counts.get(channel, 0) + count
        self._chunk_start = (min(self._chunk_start, log_time) if self._chunk_messages
                             else log_time)
        self._chunk_end = max(self._chunk_end, log_time)
        self._chunk_messages += count

    def end_chunk(self) -> None:
        """Write the open chunk and its message indexes, if it holds a message.

        The chunk record's fixed part is packed here and written before the records, so the
        chunk's bytes are not copied on their way to the file.
        """
        if self._chunk_messages == 0:
            return
        data = self._chunk
        packed = data if self._compress is None else self._compress(data)
        name = self._compression.encode()
        head = _CHUNK_HEAD.pack(Opcode.CHUNK, 8 + 8 + 8 + 4 + 4 + len(name) + 8 + len(packed),
                                self._chunk_start, self._chunk_end, len(data),
                                zlib.crc32(data), len(name)) + name + _U64.pack(len(packed))
        start = self._stream.tell()
        self._stream.write(head)
        self._stream.write(packed)
        length = len(head) + len(packed)
        indexes = bytearray()
        offsets = {}
        index_start = start + length
        for channel, entries in self._index.items():
            offsets[channel] = index_start + len(indexes)
            indexes += _MESSAGE_INDEX.pack(Opcode.MESSAGE_INDEX, 6 + 8 * len(entries), channel,
                                           8 * len(entries))
            indexes += struct.pack(f'<{len(entries)}Q', *entries)
        self._stream.write(indexes)
        self._chunk_indexes.append(ChunkIndex(
            message_start_time=self._chunk_start, message_end_time=self._chunk_end,
            chunk_start_offset=start, chunk_length=length, message_index_offsets=offsets,
            message_index_length=len(indexes), compression=self._compression,
            compressed_size=len(packed), uncompressed_size=len(data)))
        self._chunk = bytearray()
        self._new_chunk()

    # -- the end ---------------------------------------------------------------------------

    def finish(self) -> None:
        """End the open chunk and write the data end, the summary, the footer and the magic."""
        self.end_chunk()
        self._stream.write(self._record(DataEnd(0)))
        summary_start = self._stream.tell()
        summary = RecordBuilder()
        offsets = []

        def group(opcode, records) -> None:
            begin = summary.count
            for record in records:
                record.write(summary)
            offsets.append(SummaryOffset(group_opcode=opcode, group_start=summary_start + begin,
                                         group_length=summary.count - begin))

        statistics = Statistics(
            attachment_count=0, channel_count=len(self._channels),
            channel_message_counts=dict(self._counts), chunk_count=len(self._chunk_indexes),
            message_count=self._message_count, metadata_count=len(self._metadata_indexes),
            message_start_time=self._start, message_end_time=self._end,
            schema_count=len(self._schemas))
        group(Opcode.SCHEMA, self._schemas.values())
        group(Opcode.CHANNEL, self._channels.values())
        group(Opcode.STATISTICS, [statistics])
        group(Opcode.CHUNK_INDEX, self._chunk_indexes)
        group(Opcode.ATTACHMENT_INDEX, [])
        group(Opcode.METADATA_INDEX, self._metadata_indexes)
        offset_start = summary_start + summary.count
        for offset in offsets:
            offset.write(summary)
        data = summary.end()
        start = summary_start if data else 0
        crc = zlib.crc32(_FOOTER_HEAD.pack(Opcode.FOOTER, 20, start, offset_start),
                         zlib.crc32(data))
        self._stream.write(data)
        self._stream.write(self._record(Footer(summary_start=start,
                                               summary_offset_start=offset_start,
                                               summary_crc=crc)))
        self._stream.write(MAGIC)
