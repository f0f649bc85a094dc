"""The MCAP records of a bag file, read so that damage is one sentence and never a traceback.

A bag file can be damaged (bytes overwritten in a copy, a bad disk, a cut transfer): the lz4 or
zstd decompressor, the CRC check, ``struct`` and the mcap library each raise their own error on
such bytes. Here every such error is caught where it arises and becomes a :class:`DamagedChunk`
(a BagError) that names the file and the chunk's byte offset and says what can be done.

- :func:`chunk_records`: one chunk's records (decompressed, CRC-checked), else DamagedChunk;
- :func:`summary_problem`: whether a finished file's summary is intact (its footer's CRC);
- :func:`indexed_messages`: a finished file's messages through its chunk indexes, in log-time
  order, raising DamagedChunk at a damaged chunk or (``skipped`` given) passing over it.
"""

import heapq
import io
from pathlib import Path
import struct
import zlib

from mcap.data_stream import ReadDataStream
from mcap.exceptions import McapError
from mcap.opcode import Opcode
from mcap.records import Chunk, ChunkIndex, Message
from mcap.stream_reader import breakup_chunk, CRCValidationError

from neony_ros.bag.errors import BagError

try:
    from zstandard import ZstdError
except ImportError:  # without zstandard the mcap library refuses zstd chunks (an McapError)
    class ZstdError(Exception):
        """Stands in for zstandard's error where zstandard is not installed."""

MAGIC = b'\x89MCAP0\r\n'
# What the mcap library, struct and file reads raise on cut or corrupt records.
READ_ERRORS = (McapError, ValueError, EOFError, OSError, UnicodeDecodeError, KeyError,
               IndexError, OverflowError, MemoryError, struct.error)
# The footer record: opcode, length (20), summary start, summary offset start, summary CRC.
_FOOTER = struct.Struct('<BQQQI')
RECOVER_HINT = 'neony_bag recover copies every message that can still be read into a new bag'


class DamagedChunk(BagError):
    """A chunk of a bag file cannot be read; the message is one sentence (file, byte, why)."""

    def __init__(self, path: Path, offset: int, reason: str):
        self.path, self.offset, self.reason = Path(path), offset, reason
        super().__init__(f'{path} is damaged: its chunk at byte {offset} {reason}, so its '
                         f'messages cannot be read; {RECOVER_HINT}.')


def _reason(exc: Exception) -> str:
    text = str(exc).strip().splitlines()
    return text[0].rstrip('.') if text else type(exc).__name__


def chunk_records(chunk: Chunk, path: Path, offset: int) -> list:
    """Return the records of ``chunk`` (at byte ``offset`` of ``path``); DamagedChunk if none.

    The chunk is decompressed and, when it carries one, its CRC checked: a chunk that fails
    either, or whose records do not parse, is damaged.
    """
    try:
        return breakup_chunk(chunk, validate_crc=True)
    except CRCValidationError:
        reason = 'fails its CRC check'
    except RuntimeError as exc:  # lz4.frame's error for a frame it cannot decompress
        if chunk.compression != 'lz4':
            raise
        reason = f'does not decompress (lz4: {_reason(exc).rpartition("code: ")[2]})'
    except ZstdError as exc:
        reason = f'does not decompress (zstd: {_reason(exc)})'
    except READ_ERRORS as exc:
        reason = f'holds records that cannot be read ({type(exc).__name__}: {_reason(exc)})'
    raise DamagedChunk(path, offset, reason)


def read_chunk(stream, path: Path, index: ChunkIndex) -> list:
    """Return the records of the chunk that ``index`` points at in the open file ``stream``.

    The whole record (``chunk_length`` bytes, from the index) is read first, so a damaged
    length inside it cannot make a read run past it. DamagedChunk when it cannot be read.
    """
    offset = index.chunk_start_offset
    try:
        stream.seek(offset)
        raw = stream.read(index.chunk_length)
        if len(raw) < 9 or raw[0] != Opcode.CHUNK:
            raise DamagedChunk(path, offset, 'is not a chunk record')
        chunk = Chunk.read(ReadDataStream(io.BytesIO(raw[9:])))
    except READ_ERRORS as exc:
        raise DamagedChunk(path, offset, f'cannot be read ({type(exc).__name__}: '
                                         f'{_reason(exc)})') from None
    return chunk_records(chunk, path, offset)


def summary_problem(path: Path) -> str | None:
    """Return why the summary of a finished file is not to be trusted, or None.

    None also when the file has no footer (it is unfinished: there is nothing to check). A
    footer with a summary CRC that does not match the summary's bytes gives
    ``'fails its CRC check'``; a footer that points outside the file,
    ``'is not where its footer points'``.
    """
    size = path.stat().st_size
    tail_size = _FOOTER.size + len(MAGIC)
    if size < len(MAGIC) + tail_size:
        return None
    with path.open('rb') as stream:
        stream.seek(size - tail_size)
        tail = stream.read(tail_size)
        if tail[-len(MAGIC):] != MAGIC or tail[0] != Opcode.FOOTER:
            return None
        _op, _length, start, _offsets, crc = _FOOTER.unpack(tail[:_FOOTER.size])
        footer_start = size - tail_size
        if start == 0:
            return None  # no summary: nothing to check
        if not len(MAGIC) <= start <= footer_start:
            return 'is not where its footer points'
        if crc == 0:
            return None  # written without a CRC
        stream.seek(start)
        checksum = 0
        left = footer_start + _FOOTER.size - 4 - start  # the summary and the footer to its CRC
        while left > 0:
            block = stream.read(min(left, 1 << 20))
            if not block:
                return 'is not where its footer points'
            checksum = zlib.crc32(block, checksum)
            left -= len(block)
    return None if checksum == crc else 'fails its CRC check'


def indexed_messages(path: Path, summary, wanted: set[str] | None, start_ns: int | None,
                     skipped: list | None = None):
    """Yield ``(log_time, topic, data, publish_time)`` of a finished file in log-time order.

    The chunks are read through the summary's chunk indexes, in the order of their first log
    time, as the mcap library's reader does (equal times: file order). A damaged chunk raises
    DamagedChunk when it is reached, or, when ``skipped`` is a list, is appended to it and
    passed over. ``wanted``: only these topics; ``start_ns``: no message logged before it.
    """
    channels = summary.channels
    wanted_ids = None if wanted is None else {
        cid for cid, channel in channels.items() if channel.topic in wanted}
    heap = []
    for index in summary.chunk_indexes:
        if start_ns is not None and index.message_end_time < start_ns:
            continue
        if wanted_ids is not None and index.message_index_offsets and \
                not wanted_ids.intersection(index.message_index_offsets):
            continue
        heap.append((index.message_start_time, index.chunk_start_offset, -1, index))
    heapq.heapify(heap)
    with path.open('rb') as stream:
        while heap:
            _time, offset, position, item = heapq.heappop(heap)
            if position >= 0:
                yield item
                continue
            try:
                records = read_chunk(stream, path, item)
            except DamagedChunk as exc:
                if skipped is None:
                    raise
                skipped.append(exc)
                continue
            for position, record in enumerate(records):
                if not isinstance(record, Message):
                    continue
                channel = channels.get(record.channel_id)
                if channel is None or (wanted_ids is not None and
                                       record.channel_id not in wanted_ids):
                    continue
                if start_ns is not None and record.log_time < start_ns:
                    continue
                heapq.heappush(heap, (record.log_time, offset, position, (
                    record.log_time, channel.topic, record.data, record.publish_time)))
