"""BagReader: read rosbag2 MCAP bags (a folder, one .mcap, or several) without rclpy.

A finished file is read through its summary (seeking). A file without one (its writer was
killed) is read by a forward scan of its complete chunks; what follows the last complete chunk
is lost, and ``notice`` says so in one sentence. A damaged file is bad input, never a
traceback: a summary that fails its CRC check is read by a scan instead, a scan passes over a
chunk that does not decompress (both said in ``notice``), an unreadable metadata.yaml is read
around, and a damaged chunk that a finished file's messages are read from is a BagError naming
the file and the chunk (:mod:`neony_ros.bag.chunks`), unless ``records(skip_damaged=True)``.
``deserialized`` decodes a type that is installed here with rclpy and any other from the
``ros2msg`` definition the bag carries (:mod:`neony_ros.bag.decode`), so a bag from another
recorder, with its own types, is read too.
"""

from dataclasses import dataclass, field
import heapq
import importlib
from pathlib import Path
import re

from mcap.reader import SeekingReader
from mcap.records import Channel, Chunk, DataEnd, Message, Metadata, Schema
from mcap.stream_reader import StreamReader
from mcap.summary import Summary
import yaml

from neony_ros.bag.chunks import (
    chunk_records,
    DamagedChunk,
    indexed_messages,
    READ_ERRORS,
    RECOVER_HINT,
    summary_problem,
)
from neony_ros.bag.decode import decode_error, SchemaDecoders
from neony_ros.bag.errors import BagError
from neony_ros.bag.metadata import BagMetadata, load_yaml, parse_qos_yaml
from neony_ros.bag.qos import QosRecord

MCAP_MAGIC = b'\x89MCAP0\r\n'


@dataclass(frozen=True)
class TopicInfo:
    """What a bag holds about one topic."""

    name: str
    type_name: str
    serialization_format: str
    offered_qos: list[QosRecord]
    type_hash: str
    message_count: int
    definition: str = field(default='', repr=False)  # the schema text (ros2msg)
    definition_encoding: str = ''  # the schema's encoding: 'ros2msg' ('' without a schema)


@dataclass
class _File:
    """One MCAP file's index: records needed to list topics and to iterate messages."""

    path: Path
    complete: bool
    schemas: dict[int, Schema] = field(default_factory=dict)
    channels: dict[int, Channel] = field(default_factory=dict)
    counts: dict[int, int] = field(default_factory=dict)
    start_ns: int | None = None
    end_ns: int | None = None
    chunks: int = 0
    ros_distro: str = ''  # from the file's rosbag2 metadata record, if any
    summary: Summary | None = None  # a finished file's summary (its chunk indexes)
    damaged: int = 0  # chunks a scan passed over: they do not decompress or parse
    summary_problem: str | None = None  # why a finished file's summary was not used

    def take_metadata(self, record: Metadata) -> None:
        if record.name != 'rosbag2' or 'serialized_metadata' not in record.metadata:
            return
        try:
            info = load_yaml(record.metadata['serialized_metadata'])
            self.ros_distro = str(info.get('ros_distro') or '') or self.ros_distro
        except (yaml.YAMLError, AttributeError):
            pass  # a foreign record of that name: its distro stays unknown

    def note(self, message: Message) -> None:
        self.counts[message.channel_id] = self.counts.get(message.channel_id, 0) + 1
        t = message.log_time
        self.start_ns = t if self.start_ns is None else min(self.start_ns, t)
        self.end_ns = t if self.end_ns is None else max(self.end_ns, t)


def _check_magic(path: Path) -> None:
    try:
        with path.open('rb') as stream:
            magic = stream.read(len(MCAP_MAGIC))
    except OSError as exc:
        raise BagError(f'Cannot read {path}: {exc.strerror}.') from None
    # A file cut before the end of its magic (a writer killed as it created it) is a
    # truncated MCAP file, not a foreign one.
    if not MCAP_MAGIC.startswith(magic):
        raise BagError(f'{path} is not an MCAP file (it does not start with the MCAP magic).')


def _scan(path: Path, keep_messages: bool = False) -> tuple[_File, list[Message]]:
    """Read ``path`` front to back, stopping at the first incomplete or unreadable record."""
    index = _File(path, complete=False)
    messages: list[Message] = []

    def take(record) -> None:
        if isinstance(record, Schema):
            index.schemas[record.id] = record
        elif isinstance(record, Channel):
            index.channels[record.id] = record
        elif isinstance(record, Metadata):
            index.take_metadata(record)
        elif isinstance(record, Message):
            index.note(record)
            if keep_messages:
                messages.append(record)

    with path.open('rb') as stream:
        records = StreamReader(stream, emit_chunks=True, validate_crcs=True,
                               record_size_limit=path.stat().st_size).records
        try:
            for record in records:
                if isinstance(record, Chunk):
                    try:
                        inner = chunk_records(record, path, 0)
                    except DamagedChunk:
                        index.damaged += 1  # complete but unreadable: the next may be fine
                        continue
                    index.chunks += 1
                    for item in inner:
                        take(item)
                elif isinstance(record, DataEnd):
                    _take_summary_records(index, records)
                    break
                else:
                    take(record)
        except READ_ERRORS:
            pass  # the end of what the writer completed (or the start of garbage)
    return index, messages


def _take_summary_records(index: _File, records) -> None:
    """After a scan's DataEnd: take the schemas and channels the data section lacked.

    The summary of a file read by a scan may be the damaged part, so it only fills in
    (the channels of a damaged first chunk, say), and a channel whose QoS text does not
    parse is left out.
    """
    try:
        for record in records:
            if isinstance(record, Schema) and record.id not in index.schemas:
                index.schemas[record.id] = record
            elif isinstance(record, Channel) and record.id not in index.channels:
                try:
                    parse_qos_yaml(record.metadata.get('offered_qos_profiles') or '')
                except BagError:
                    continue
                index.channels[record.id] = record
    except READ_ERRORS:
        pass  # the rest of the summary cannot be read


def _summarised(path: Path) -> tuple[_File | None, str | None]:
    """Index ``path`` from its summary: ``(index, None)``; without one, ``(None, why)``.

    ``why`` is None for a file without a footer (unfinished), else what is wrong with the
    summary of a finished file (``'fails its CRC check'``, ...).
    """
    problem = summary_problem(path)
    if problem is not None:
        return None, problem
    finished = _ends_with_magic(path)
    try:
        with path.open('rb') as stream:
            reader = SeekingReader(stream, validate_crcs=True)
            summary = reader.get_summary()
            if summary is None or summary.statistics is None:
                return None, None  # read by a scan, as an unfinished file is
            stats = summary.statistics
            index = _File(path, complete=True, schemas=dict(summary.schemas),
                          channels=dict(summary.channels),
                          counts={k: v for k, v in stats.channel_message_counts.items() if v},
                          chunks=len(summary.chunk_indexes), summary=summary)
            if stats.message_count:
                index.start_ns, index.end_ns = stats.message_start_time, stats.message_end_time
            try:
                for record in reader.iter_metadata():
                    index.take_metadata(record)
            except READ_ERRORS:
                pass  # an unreadable metadata record costs only the distro's name
            return index, None
    except READ_ERRORS:
        return None, 'cannot be read' if finished else None


def _ends_with_magic(path: Path) -> bool:
    """Whether ``path`` ends as a finished MCAP file does (its writer wrote the footer)."""
    try:
        with path.open('rb') as stream:
            stream.seek(0, 2)
            if stream.tell() < 2 * len(MCAP_MAGIC):
                return False
            stream.seek(-len(MCAP_MAGIC), 2)
            return stream.read() == MCAP_MAGIC
    except OSError:
        return False


def _numbered(path: Path) -> tuple:
    """Sort key: ``bag_10.mcap`` after ``bag_9.mcap``."""
    match = re.search(r'_(\d+)\.mcap$', path.name)
    return (path.name[:match.start()] if match else path.stem,
            int(match.group(1)) if match else -1, path.name)


class BagReader:
    """Read one bag or several as one (topics merged, messages in log-time order).

    ``path_or_paths``: a bag folder, a single ``.mcap`` file, or a list of either.
    Attributes: ``topics`` (name -> TopicInfo), ``start_ns``, ``end_ns``, ``duration_ns``,
    ``message_count``, ``files``, ``size_bytes``, ``complete``, ``notice``, ``ros_distro``,
    ``metadata`` (the BagMetadata of each folder that has a metadata.yaml, by folder).
    """

    def __init__(self, path_or_paths):
        paths = ([path_or_paths] if isinstance(path_or_paths, (str, Path))
                 else list(path_or_paths))
        if not paths:
            raise BagError('No bag was given.')
        self.metadata: dict[Path, BagMetadata] = {}
        self.size_bytes = 0
        #: The damaged chunks that ``records(skip_damaged=True)`` passed over, as it met them.
        self.skipped: list[DamagedChunk] = []
        files: list[Path] = []
        problems: list[tuple[str, str]] = []  # (unfinished | damaged, what)
        for item in map(Path, paths):
            files.extend(self._expand(item, problems))
        self.files = files
        self._index: list[_File] = []
        for path in files:
            _check_magic(path)
            index, problem = _summarised(path)
            if index is None:
                index, _ = _scan(path)
                index.summary_problem = problem
                problems.append(_scan_problem(index))
            self._index.append(index)
        if not any(ix.complete or ix.chunks or ix.counts for ix in self._index):
            names = ', '.join(str(p) for p in files)
            damaged = sum(ix.damaged for ix in self._index)
            raise BagError(f'{names} hold{"s" if len(files) == 1 else ""} no complete MCAP '
                           'chunk: truncated, or not a bag.' if not damaged else
                           f'{names} is damaged: none of its chunks can be read (they do not '
                           'decompress or fail their CRC check).')
        self.complete = not problems
        self.notice = _notice(problems)
        self.topics = self._merge_topics()
        self._schemas = SchemaDecoders()
        starts = [ix.start_ns for ix in self._index if ix.start_ns is not None]
        ends = [ix.end_ns for ix in self._index if ix.end_ns is not None]
        self.start_ns = min(starts) if starts else 0
        self.end_ns = max(ends) if ends else 0
        self.duration_ns = self.end_ns - self.start_ns
        self.message_count = sum(t.message_count for t in self.topics.values())
        distros = {m.ros_distro for m in self.metadata.values()} | \
            {ix.ros_distro for ix in self._index}
        self.ros_distro = ', '.join(sorted(d for d in distros if d))  # '' when unknown

    # -- opening ----------------------------------------------------------------------------

    def _expand(self, path: Path, problems: list[str]) -> list[Path]:
        if not path.exists():
            raise BagError(f'{path} does not exist: give a bag folder or an .mcap file.')
        if path.is_file():
            self.size_bytes += path.stat().st_size
            return [path]
        self.size_bytes += sum(p.stat().st_size for p in path.rglob('*') if p.is_file())
        meta_path = path / 'metadata.yaml'
        meta, unreadable = None, None
        if meta_path.is_file():
            try:
                meta = BagMetadata.from_yaml(meta_path.read_bytes().decode(), str(meta_path))
            except UnicodeDecodeError:
                unreadable = f'{meta_path} is not text'
            except BagError as exc:
                unreadable = str(exc).rstrip('.')
        if meta is not None:
            if meta.storage_identifier != 'mcap':
                raise BagError(f'{path} is a {meta.storage_identifier!r} bag; only MCAP bags '
                               'can be read.')
            self.metadata[path] = meta
            listed = [path / Path(f.path).name for f in meta.files]
            missing = [str(p) for p in listed if not p.is_file()]
            if missing:
                raise BagError(f'{path}/metadata.yaml lists files that are missing: '
                               f'{", ".join(missing)}.')
            return listed
        found = sorted(path.glob('*.mcap'), key=_numbered)
        if unreadable is not None:  # the .mcap files describe themselves: read them without it
            if not found:
                raise BagError(f'{unreadable}, and the folder holds no .mcap file to read '
                               'without it.')
            problems.append(('damaged', f'{unreadable}, so the .mcap files of {path} were read '
                                        'without it'))
            return found
        if not found:
            raise BagError(f'{path} is not a bag: it holds neither metadata.yaml nor .mcap '
                           f'files{_what_to_give(path)}.')
        problems.append(('unfinished', f'{path} has no metadata.yaml'))
        return found

    def _merge_topics(self) -> dict[str, TopicInfo]:
        from_metadata = {t.name: t for meta in self.metadata.values() for t in meta.topics}
        merged: dict[str, dict] = {}
        for index in self._index:
            for channel_id, channel in index.channels.items():
                schema = index.schemas.get(channel.schema_id)
                entry = merged.get(channel.topic)
                if entry is not None and schema is not None and \
                        entry['type_name'] != schema.name:
                    raise BagError(f'Topic {channel.topic} has type {entry["type_name"]} in one '
                                   f'file and {schema.name} in {index.path}: these are not one '
                                   'bag.')
                if entry is None:
                    recorded = from_metadata.get(channel.topic)
                    qos_text = channel.metadata.get('offered_qos_profiles')
                    try:
                        offered = (parse_qos_yaml(qos_text) if qos_text is not None else
                                   (recorded.offered_qos if recorded else []))
                    except BagError as exc:
                        raise BagError(f'{index.path} is damaged: the channel of '
                                       f'{channel.topic} says {str(exc)[0].lower()}'
                                       f'{str(exc)[1:-1]}; {RECOVER_HINT}.') from None
                    entry = merged[channel.topic] = {
                        'name': channel.topic,
                        'type_name': schema.name if schema else
                        (recorded.type_name if recorded else ''),
                        'serialization_format': channel.message_encoding,
                        'offered_qos': offered,
                        'type_hash': channel.metadata.get('topic_type_hash') or
                        (recorded.type_hash if recorded else ''),
                        'message_count': 0,
                        'definition': schema.data.decode(errors='replace') if schema else '',
                        'definition_encoding': schema.encoding if schema else '',
                    }
                entry['message_count'] += index.counts.get(channel_id, 0)
        return {name: TopicInfo(**entry) for name, entry in sorted(merged.items())}

    # -- reading ----------------------------------------------------------------------------

    def _check_topics(self, topics) -> set[str] | None:
        if topics is None:
            return None
        wanted = {topics} if isinstance(topics, str) else set(topics)
        unknown = sorted(wanted - set(self.topics))
        if unknown:
            verb = 'Topics {} are' if len(unknown) > 1 else 'Topic {} is'
            why = f'; {self.notice[0].lower()}{self.notice[1:-1]}' if self.notice else ''
            raise BagError(f'{verb.format(", ".join(unknown))} not in the bag; it has '
                           f'{", ".join(self.topics) or "no topics"}{why}.')
        return wanted

    def _file_messages(self, index: _File, wanted: set[str] | None, start_ns: int | None,
                       skipped: list | None = None):
        """(log_time, topic, data, publish_time) of one file in log-time order.

        A finished file is read chunk by chunk through its index (a damaged chunk: a
        BagError when it is reached, or appended to ``skipped`` and passed over); an
        unfinished one has no index, so its messages are scanned into memory and sorted (a
        recovery path only: its damaged chunks are passed over, as ``notice`` says).
        """
        if index.complete:
            yield from indexed_messages(index.path, index.summary, wanted, start_ns, skipped)
            return
        scanned, messages = _scan(index.path, keep_messages=True)
        messages.sort(key=lambda m: m.log_time)  # stable: file order among equal times
        for message in messages:
            channel = scanned.channels.get(message.channel_id)
            if channel is None:
                continue
            if wanted is not None and channel.topic not in wanted:
                continue
            if start_ns is not None and message.log_time < start_ns:
                continue
            yield message.log_time, channel.topic, message.data, message.publish_time

    def _merged(self, topics, start_ns, skip_damaged: bool = False):
        wanted = self._check_topics(topics)
        skipped = self.skipped if skip_damaged else None
        streams = [self._file_messages(ix, wanted, start_ns, skipped) for ix in self._index]
        return heapq.merge(*streams, key=lambda m: m[0])

    def messages(self, topics=None, start_ns: int | None = None):
        """Return an iterator of ``(topic, data, log_time_ns)`` in log-time order, all files.

        ``topics``: only these (an unknown topic is a BagError, raised here at once);
        ``start_ns``: skip messages logged before this time. A damaged chunk of a finished
        file is a BagError (one sentence: the file, the chunk's byte offset, what to do) when
        the iteration reaches it.
        """
        merged = self._merged(topics, start_ns)
        return ((topic, data, log_time) for log_time, topic, data, _pub in merged)

    def records(self, topics=None, start_ns: int | None = None, skip_damaged: bool = False):
        """Like :meth:`messages`, with the publish time: ``(topic, data, log_ns, publish_ns)``.

        ``skip_damaged``: pass over a damaged chunk instead of raising, appending it to
        ``skipped`` (how ``neony_bag recover`` copies what can still be read).
        """
        merged = self._merged(topics, start_ns, skip_damaged)
        return ((topic, data, log_time, pub) for log_time, topic, data, pub in merged)

    def decoders(self, topics=None) -> dict:
        """Return ``{topic: decode(cdr_bytes) -> message}``, checking every topic now.

        A type installed here is deserialised by rclpy into its message class; any other (or
        every one, without rclpy) is decoded from the definition the bag carries. A type that
        is neither installed nor defined in the bag, or whose definition does not parse, is a
        BagError (one sentence) here, before any message is read.
        """
        wanted = self._check_topics(topics)
        try:
            from rclpy.serialization import deserialize_message
        except ImportError:
            deserialize_message = None
        out = {}
        for name, info in self.topics.items():
            if wanted is not None and name not in wanted:
                continue
            try:
                cls = installed_class(info.type_name) if deserialize_message else None
            except BagError:  # a name of another form: only the bag's definition can say
                cls = None
            if cls is not None:
                out[name] = (lambda c: lambda data: deserialize_message(data, c))(cls)
            else:
                out[name] = self._schemas.decoder(info.type_name, info.definition,
                                                  info.definition_encoding)
        return out

    def deserialized(self, topics=None, start_ns: int | None = None):
        """Return an iterator of ``(topic, message, log_time_ns)`` (see :meth:`decoders`)."""
        decoders = self.decoders(topics)

        def decoded():
            for topic, data, log_time in self.messages(list(decoders), start_ns):
                try:
                    message = decoders[topic](data)
                except BagError:
                    raise
                except Exception as exc:  # bytes that do not match the definition
                    raise decode_error(topic, self.topics[topic].type_name, log_time,
                                       exc) from None
                yield topic, message, log_time
        return decoded()

    def close(self) -> None:
        """Nothing stays open between calls; present for ``with`` symmetry."""

    def __enter__(self) -> 'BagReader':
        return self

    def __exit__(self, *exc) -> None:
        self.close()


def _scan_problem(index: _File) -> tuple[str, str]:
    """Return what the notice says of a file read by a scan: ``(unfinished | damaged, what)``."""
    chunks = (f'{index.chunks} complete chunks were' if index.chunks != 1
              else 'one complete chunk was')
    passed = (f' ({index.damaged} damaged chunk{"s" if index.damaged != 1 else ""} that '
              'could not be read passed over)' if index.damaged else '')
    if index.summary_problem is not None:
        return ('damaged', f'the summary of {index.path.name} {index.summary_problem}, so its '
                           f'{chunks} read by a scan{passed}')
    return ('unfinished', f'{index.path.name} has no summary, so its {chunks} read by a '
                          f'scan{passed} and anything written after them is lost')


def _notice(problems: list[tuple[str, str]]) -> str | None:
    """Return the one sentence of ``notice``: what was unfinished or damaged, or None."""
    if not problems:
        return None
    kinds = {kind for kind, _ in problems}
    opening = {frozenset({'unfinished'}): 'This bag was not finished by its writer',
               frozenset({'damaged'}): 'This bag is damaged'}.get(
        frozenset(kinds), 'This bag was not finished by its writer and is damaged')
    hint = f' ({RECOVER_HINT})' if 'damaged' in kinds else ''
    return f'{opening}: {"; ".join(what for _, what in problems)}{hint}.'


# pkg/msg/Type (rosbag2 since Galactic), pkg/Type (Foxy and earlier), pkg/srv/Type_Event
# (service introspection).
_TYPE_NAME = re.compile(r'([a-zA-Z0-9_]+)/(?:(msg|srv)/)?([a-zA-Z0-9_]+)')


def installed_class(type_name: str):
    """Return the Python class of ``pkg/msg/Type`` (or ``pkg/Type``), None if not installed.

    A name of neither form is a BagError.
    """
    match = _TYPE_NAME.fullmatch(type_name)
    if not match:
        raise BagError(f'Message type {type_name!r} is not of the form pkg/msg/Type '
                       '(or pkg/Type).')
    package, kind, name = match.group(1), match.group(2) or 'msg', match.group(3)
    try:
        return getattr(importlib.import_module(f'{package}.{kind}'), name)
    except (ImportError, AttributeError):
        return None


def message_class(type_name: str):
    """Import the Python class of ``pkg/msg/Type`` (or ``pkg/Type``); BagError if absent."""
    cls = installed_class(type_name)
    if cls is None:
        raise BagError(f'The message type {type_name} is not installed, so its messages can '
                       'only be read as bytes.')
    return cls



def _is_bag_folder(path: Path) -> bool:
    return (path / 'metadata.yaml').is_file() or any(path.glob('*.mcap'))


def _what_to_give(path: Path) -> str:
    """Return where the bag is when ``path`` is a run folder or a folder of runs ('' if not).

    A run folder (``neony_launch --out``'s ``<run>/``) holds its bag in ``bag/``; a set folder
    holds run folders (or bag folders) one level down.
    """
    if (path / 'bag').is_dir():
        return f"; it is a run folder: its bag is {path / 'bag'}"
    try:
        runs = sorted(p for p in path.iterdir() if p.is_dir() and (p / 'bag').is_dir())
        bags = sorted(p for p in path.iterdir() if p.is_dir() and _is_bag_folder(p))
    except OSError:
        return ''
    if runs:
        pattern = path / f"{runs[0].name.split('-', 1)[0]}-*"
        return (f'; it is a folder of {len(runs)} run(s): give a run folder ({runs[0]}; '
                f'neony_report takes several, e.g. {pattern}) or its bag ({runs[0] / "bag"})')
    if bags:
        return f'; it is a folder of {len(bags)} bag(s): give one of them, e.g. {bags[0]}'
    return ''
