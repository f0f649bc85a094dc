"""BagWriter: a rosbag2-compatible MCAP bag (folder + metadata.yaml + <name>_k.mcap), no rclpy.

Layout and records follow rosbag2's Jazzy MCAP storage plugin: header profile ``ros2``; one
schema per message type (encoding ``ros2msg``, the full definition text); one channel per topic
(message encoding ``cdr``, metadata ``offered_qos_profiles`` and ``topic_type_hash``); a
metadata record ``rosbag2`` with ``serialized_metadata`` written when a file is opened and again
when it is closed; chunked messages with message indexes and a summary at the end.

The MCAP records are those the ``mcap`` library writes, byte for byte, written by
:class:`neony_ros.bag.mcap_out.McapOut`, which packs each message record into the open chunk
with one ``struct.pack`` instead of the library's Python per message;
:meth:`BagWriter.write_batches` takes what a recorder's drain took, every topic's messages
logged at one time, so the bag's counts, times and chunk age are kept once per drain.

Chunks are written to the file as soon as they end (by size, or by age through
``flush_due``), straight to the file descriptor: a writer killed with SIGKILL leaves every
complete chunk readable and loses at most the open chunk.
"""

from functools import lru_cache
from importlib import metadata as importlib_metadata
import os
from pathlib import Path
import re
import sys
import time

from neony_ros.bag import definitions
from neony_ros.bag.errors import BagError
from neony_ros.bag.mcap_out import COMPRESSION_NAMES, McapOut
from neony_ros.bag.metadata import BagMetadata, FileInfo, NO_TIME, qos_yaml, TopicRecord
from neony_ros.bag.qos import QosRecord

PROFILE = 'ros2'
SCHEMA_ENCODING = 'ros2msg'
MESSAGE_ENCODING = 'cdr'
#: The chunk compressions, by the name the recorder's ``compression`` parameter takes.
COMPRESSIONS = COMPRESSION_NAMES
# rosbag2's MCAP plugin inherits the MCAP C++ writer's default chunk size (768 KiB).
DEFAULT_CHUNK_SIZE = 768 * 1024


def _library() -> str:
    def version(dist: str) -> str:
        try:
            return importlib_metadata.version(dist)
        except importlib_metadata.PackageNotFoundError:
            return 'unknown'
    return f'neony_ros {version("neony_ros")} (mcap-python {version("mcap")})'


def ros_distro() -> str:
    """Return the ROS distribution: ``ROS_DISTRO``, else the one of the ros-<distro>- wheels."""
    return os.environ.get('ROS_DISTRO') or _wheel_distro()


#: The folder a ros-<distro>-rclpy (or -common-interfaces) wheel installs its metadata in.
_WHEEL_INFO = re.compile(r'ros[-_]([a-z]+)[-_](rclpy|common[-_]interfaces)-[^/]*\.dist-info')


@lru_cache(maxsize=1)
def _wheel_distro() -> str:
    # The metadata folders' names first: one listing per path entry, about 50x faster here than
    # parsing every installed distribution's metadata (each recorder's start, composed too).
    for entry in sys.path:
        try:
            names = sorted(os.listdir(entry or '.'))
        except OSError:
            continue
        for name in names:
            match = _WHEEL_INFO.fullmatch(name)
            if match:
                return match.group(1)
    for dist in importlib_metadata.distributions():
        name = dist.metadata['Name'] or ''
        match = re.fullmatch(r'ros-([a-z]+)-(rclpy|common-interfaces)', name)
        if match:
            return match.group(1)
    return ''


class _DirectFile:
    """A write-only file without a user-space buffer: each write reaches the kernel at once.

    A BufferedWriter would hold finished chunks in this process's memory, where SIGKILL loses
    them.
    """

    def __init__(self, path: Path):
        self._fd = os.open(path, os.O_WRONLY | os.O_CREAT | os.O_EXCL, 0o644)
        self._position = 0

    def write(self, data) -> int:
        view = memoryview(data)
        while view:
            written = os.write(self._fd, view)
            view = view[written:]
        self._position += len(data)
        return len(data)

    def tell(self) -> int:
        return self._position

    def flush(self) -> None:
        pass

    def close(self) -> None:
        if self._fd >= 0:
            os.close(self._fd)
            self._fd = -1


class BagWriter:
    """Write one bag folder.

    ``compression``: MCAP chunk compression, 'none', 'zstd' or 'lz4'. ``chunk_size``: bytes of
    messages per chunk before it is written. ``max_chunk_age_s``: ``flush_due`` (and ``write``)
    end a chunk older than this (monotonic seconds), bounding what a crash can lose.
    ``name``: file stem, the folder's name by default (files are ``<name>_0.mcap``, ...).
    ``custom_data``: rosbag2's free-form string map in metadata.yaml.
    """

    def __init__(self, folder, compression: str = 'none', chunk_size: int = DEFAULT_CHUNK_SIZE,
                 max_chunk_age_s: float = 1.0, name: str | None = None,
                 custom_data: dict[str, str] | None = None):
        self.folder = Path(folder)
        if compression not in COMPRESSIONS:
            raise BagError(f'Compression {compression!r} is not one of '
                           f'{", ".join(COMPRESSIONS)}.')
        if isinstance(chunk_size, bool) or not isinstance(chunk_size, int) or chunk_size < 1:
            raise BagError(f'chunk_size must be a positive number of bytes, not {chunk_size!r}.')
        if not max_chunk_age_s > 0:
            raise BagError(f'max_chunk_age_s must be positive, not {max_chunk_age_s!r}.')
        if self.folder.exists() and (not self.folder.is_dir() or any(self.folder.iterdir())):
            raise BagError(f'{self.folder} already exists and is not an empty folder: '
                           'choose a new bag folder.')
        self.name = name or self.folder.resolve().name
        if not re.fullmatch(r'[^/\\]+', self.name):
            raise BagError(f'Bag file name {self.name!r} must not contain a path separator.')
        self.compression = compression
        self.chunk_size = chunk_size
        self.max_chunk_age_s = max_chunk_age_s
        try:
            self.folder.mkdir(parents=True, exist_ok=True)
        except OSError as exc:
            raise BagError(f'The bag folder {self.folder} cannot be created '
                           f'({exc.strerror.lower() if exc.strerror else exc}): choose a folder '
                           'where you can write.') from None
        self._metadata = BagMetadata(custom_data=dict(custom_data or {}), ros_distro=ros_distro())
        self._topics: dict[str, TopicRecord] = {}
        self._channel_ids: dict[str, int] = {}
        self._schema_ids: dict[str, int] = {}
        self._definitions: dict[str, str] = {}
        self._chunk_bytes = 0
        self._chunk_started: float | None = None
        self._closed = False
        self._file: _DirectFile | None = None
        self._mcap: McapOut | None = None
        self._open_file()

    # -- topics and messages --------------------------------------------------------------

    def add_topic(self, name: str, type_name: str, offered_qos: list[QosRecord],
                  definition: str | None = None, type_hash: str | None = None) -> None:
        """Declare a topic before its first message (its schema and channel are written now).

        The definition and RIHS01 hash come from the installed interface package unless given
        (copying a bag keeps the ones it holds). Declaring a topic again with the same type is
        a no-op; with another type it is an error.
        """
        self._check_open()
        if name in self._topics:
            if self._topics[name].type_name != type_name:
                raise BagError(f'Topic {name} is already in the bag with type '
                               f'{self._topics[name].type_name}, not {type_name}.')
            return
        if not isinstance(name, str) or not name.startswith('/'):
            raise BagError(f'Topic name {name!r} must be an absolute name starting with /.')
        definitions.split_type_name(type_name)
        if '/msg/' not in type_name:
            raise BagError(f'Message type {type_name!r} must be written pkg/msg/Type.')
        offered = list(offered_qos)
        if not all(isinstance(q, QosRecord) for q in offered):
            raise BagError(f'offered_qos of {name} must be a list of QosRecord.')
        if type_name not in self._definitions:
            self._definitions[type_name] = (definitions.message_definition(type_name)
                                            if definition is None else definition)
        record = TopicRecord(name=name, type_name=type_name, offered_qos=offered,
                             type_hash=definitions.type_hash(type_name) if type_hash is None
                             else type_hash)
        self._topics[name] = record
        self._metadata.topics.append(record)
        self._register(record)

    def write(self, topic: str, data: bytes, log_time_ns: int,
              publish_time_ns: int | None = None) -> None:
        """Append one serialised (CDR) message; ``log_time_ns`` is its receive time."""
        self.write_many(topic, log_time_ns, ((data, publish_time_ns),))

    def write_many(self, topic: str, log_time_ns: int, items) -> None:
        """Append serialised (CDR) messages of ``topic``, all received at ``log_time_ns``.

        ``items``: a sequence of ``(data, publish_time_ns)``, a publish time of None meaning
        the log time. A chunk ends when its messages reach ``chunk_size`` (within the batch,
        at the message that reaches it) or, after the batch, when it is ``max_chunk_age_s``
        old.
        """
        self.write_batches(log_time_ns, ((topic, items),))

    def write_batches(self, log_time_ns: int, batches) -> None:
        """Append several topics' messages, all received at ``log_time_ns`` (a drain's).

        ``batches``: ``(topic, items)`` pairs, ``items`` as :meth:`write_many` takes them; the
        messages are written in that order, and chunks end as :meth:`write_many` ends them.
        """
        self._check_open()
        channels = self._channel_ids
        for topic, _items in batches:
            if topic not in channels:
                raise BagError(f'Topic {topic} was not added to the bag: call add_topic first.')
        if log_time_ns < 0:
            raise BagError(f'Log time {log_time_ns} of a message on '
                           f'{", ".join(t for t, _ in batches)} is negative.')
        total = sum(len(items) for _topic, items in batches)
        if not total:
            return
        info = self._metadata.files[-1]
        self._note_time(info, log_time_ns)
        info.message_count += total
        now = time.monotonic()
        add = self._mcap.add_messages
        for topic, items in batches:
            n = len(items)
            self._topics[topic].message_count += n
            channel = channels[topic]
            done = 0
            while done < n:
                if self._chunk_started is None:
                    self._chunk_started = now
                done, spent = add(channel, log_time_ns, items, done,
                                  self.chunk_size - self._chunk_bytes)
                self._chunk_bytes += spent
                if self._chunk_bytes >= self.chunk_size:
                    self._end_chunk()
        if self._chunk_started is not None and now - self._chunk_started >= self.max_chunk_age_s:
            self._end_chunk()

    def _note_time(self, info: FileInfo, t: int) -> None:
        """Widen the bag's and the file's [start, start + duration] to include ``t``."""
        for holder in (self._metadata, info):
            if holder.starting_time_ns == NO_TIME:
                holder.starting_time_ns, holder.duration_ns = t, 0
                continue
            end = max(holder.starting_time_ns + holder.duration_ns, t)
            holder.starting_time_ns = min(holder.starting_time_ns, t)
            holder.duration_ns = end - holder.starting_time_ns

    def flush_due(self, now_s: float | None = None) -> bool:
        """End the open chunk if it is older than ``max_chunk_age_s``; return whether it did.

        ``now_s`` is ``time.monotonic()`` by default. Call it from a timer so that a quiet
        topic's last messages reach the file within that age.
        """
        if self._closed or self._chunk_started is None:
            return False
        now = time.monotonic() if now_s is None else now_s
        if now - self._chunk_started < self.max_chunk_age_s:
            return False
        self._end_chunk()
        return True

    def split(self) -> Path:
        """Finish the current file and continue in the next ``<name>_<k+1>.mcap``; return it."""
        self._check_open()
        self._close_file()
        return self._open_file()

    def close(self) -> None:
        """Finish the current file (summary) and write metadata.yaml. Safe to call again."""
        if self._closed:
            return
        self._closed = True
        self._close_file()
        (self.folder / 'metadata.yaml').write_text(self._metadata.to_yaml())

    def __enter__(self) -> 'BagWriter':
        return self

    def __exit__(self, *exc) -> None:
        self.close()

    # -- state ------------------------------------------------------------------------------

    @property
    def message_counts(self) -> dict[str, int]:
        """Messages written so far per topic."""
        return {name: t.message_count for name, t in self._topics.items()}

    @property
    def files(self) -> list[Path]:
        """Every file of the bag so far, the open one last."""
        return [self.folder / f.path for f in self._metadata.files]

    @property
    def closed(self) -> bool:
        return self._closed

    # -- internals --------------------------------------------------------------------------

    def _check_open(self) -> None:
        if self._closed:
            raise BagError(f'The bag {self.folder} is closed.')

    def _open_file(self) -> Path:
        relative = f'{self.name}_{len(self._metadata.files)}.mcap'
        path = self.folder / relative
        try:
            self._file = _DirectFile(path)
        except OSError as exc:
            raise BagError(f'Cannot create {path}: {exc.strerror}.') from None
        self._mcap = McapOut(self._file, compression=self.compression)
        self._mcap.start(profile=PROFILE, library=_library())
        self._metadata.files.append(FileInfo(relative))
        self._schema_ids = {}
        self._channel_ids = {}
        self._mcap.add_metadata('rosbag2', {'serialized_metadata':
                                            self._metadata.to_yaml(wrapped=False)})
        for record in self._topics.values():
            self._register(record)
        return path

    def _register(self, record: TopicRecord) -> None:
        schema = self._schema_ids.get(record.type_name)
        if schema is None:
            schema = self._mcap.register_schema(
                name=record.type_name, encoding=SCHEMA_ENCODING,
                data=self._definitions[record.type_name].encode())
            self._schema_ids[record.type_name] = schema
        self._channel_ids[record.name] = self._mcap.register_channel(
            topic=record.name, message_encoding=MESSAGE_ENCODING, schema_id=schema,
            metadata={'offered_qos_profiles': qos_yaml(record.offered_qos),
                      'topic_type_hash': record.type_hash})

    def _end_chunk(self) -> None:
        self._mcap.end_chunk()
        self._chunk_bytes = 0
        self._chunk_started = None

    def _close_file(self) -> None:
        self._end_chunk()
        self._mcap.add_metadata('rosbag2', {'serialized_metadata':
                                            self._metadata.to_yaml(wrapped=False)})
        self._mcap.finish()
        self._file.close()
