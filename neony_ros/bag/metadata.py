"""rosbag2's ``metadata.yaml`` (version 9, as Jazzy writes it), written and read without ROS.

The writer emits the same keys, key order, nesting and block style as rosbag2's yaml-cpp
emitter, so a diff against a bag from ``ros2 bag record`` shows only the values.
"""

from dataclasses import dataclass, field
from functools import lru_cache
import math
import re

import yaml

from neony_ros.bag.errors import BagError
from neony_ros.bag.qos import QosRecord

VERSION = 9
STORAGE_ID = 'mcap'
SERIALIZATION_FORMAT = 'cdr'
# rosbag2 starts both times at the largest time point and leaves them there in a bag with no
# messages; such a bag's metadata says exactly that.
NO_TIME = 2**63 - 1
#: libyaml's safe loader where PyYAML has it (about 10x the pure-Python one's speed: reading a
#: bag's metadata and QoS profiles was most of the time a run spent writing its run.json).
YAML_LOADER = getattr(yaml, 'CSafeLoader', yaml.SafeLoader)


def load_yaml(text: str):
    """``yaml.safe_load`` with :data:`YAML_LOADER`: the same objects, the same errors.

    Text libyaml refuses is parsed again by the pure-Python loader, whose error (raised) names
    the problem in the words the damage notices quote.
    """
    try:
        return yaml.load(text, Loader=YAML_LOADER)
    except yaml.YAMLError:
        return yaml.load(text, Loader=yaml.SafeLoader)


@dataclass
class FileInfo:
    """One bag file's entry under ``files``."""

    path: str
    starting_time_ns: int = NO_TIME
    duration_ns: int = 0
    message_count: int = 0


@dataclass
class TopicRecord:
    """One entry under ``topics_with_message_count``."""

    name: str
    type_name: str
    offered_qos: list[QosRecord]
    type_hash: str
    message_count: int = 0
    serialization_format: str = SERIALIZATION_FORMAT


@dataclass
class BagMetadata:
    """The whole ``rosbag2_bagfile_information`` mapping."""

    files: list[FileInfo] = field(default_factory=list)
    topics: list[TopicRecord] = field(default_factory=list)
    starting_time_ns: int = NO_TIME
    duration_ns: int = 0
    compression_format: str = ''
    compression_mode: str = ''
    custom_data: dict[str, str] = field(default_factory=dict)
    ros_distro: str = ''
    version: int = VERSION
    storage_identifier: str = STORAGE_ID

    @property
    def message_count(self) -> int:
        return sum(t.message_count for t in self.topics)

    def to_dict(self) -> dict:
        """Return the mapping in rosbag2's key order."""
        return {
            'version': self.version,
            'storage_identifier': self.storage_identifier,
            'duration': {'nanoseconds': self.duration_ns},
            'starting_time': {'nanoseconds_since_epoch': self.starting_time_ns},
            'message_count': self.message_count,
            'topics_with_message_count': [
                {'topic_metadata': {
                    'name': t.name,
                    'type': t.type_name,
                    'serialization_format': t.serialization_format,
                    'offered_qos_profiles': [q.to_dict() for q in t.offered_qos],
                    'type_description_hash': t.type_hash,
                 },
                 'message_count': t.message_count}
                for t in self.topics],
            'compression_format': self.compression_format,
            'compression_mode': self.compression_mode,
            'relative_file_paths': [f.path for f in self.files],
            'files': [{'path': f.path,
                       'starting_time': {'nanoseconds_since_epoch': f.starting_time_ns},
                       'duration': {'nanoseconds': f.duration_ns},
                       'message_count': f.message_count}
                      for f in self.files],
            # yaml-cpp writes an empty map as a null node
            'custom_data': dict(self.custom_data) or None,
            'ros_distro': self.ros_distro,
        }

    def to_yaml(self, wrapped: bool = True) -> str:
        """Return metadata.yaml's text (``wrapped``) or the MCAP ``rosbag2`` record's text."""
        body = self.to_dict()
        return dump_yaml({'rosbag2_bagfile_information': body} if wrapped else body)

    @classmethod
    def from_yaml(cls, text: str, source: str) -> 'BagMetadata':
        """Parse metadata.yaml text; ``source`` names the file in the error sentence."""
        try:
            info = load_yaml(text)['rosbag2_bagfile_information']
            version = int(info['version'])
            topics = []
            for entry in info['topics_with_message_count']:
                meta = entry['topic_metadata']
                qos = meta.get('offered_qos_profiles') or []
                if isinstance(qos, str):  # versions before 9 stored a YAML string
                    qos = load_yaml(qos) or []
                topics.append(TopicRecord(
                    name=meta['name'], type_name=meta['type'],
                    serialization_format=meta['serialization_format'],
                    offered_qos=[QosRecord.from_dict(q) for q in qos],
                    type_hash=meta.get('type_description_hash', ''),
                    message_count=int(entry['message_count'])))
            paths = list(info['relative_file_paths'])
            files_by_path = {f['path']: f for f in info.get('files') or []}
            files = []
            for path in paths:
                item = files_by_path.get(path)
                files.append(FileInfo(path) if item is None else FileInfo(
                    path, int(item['starting_time']['nanoseconds_since_epoch']),
                    int(item['duration']['nanoseconds']), int(item['message_count'])))
            return cls(
                files=files, topics=topics,
                starting_time_ns=int(info['starting_time']['nanoseconds_since_epoch']),
                duration_ns=int(info['duration']['nanoseconds']),
                compression_format=info.get('compression_format') or '',
                compression_mode=info.get('compression_mode') or '',
                custom_data={str(k): str(v) for k, v in (info.get('custom_data') or {}).items()},
                ros_distro=info.get('ros_distro') or '',
                version=version,
                storage_identifier=info['storage_identifier'])
        except BagError as exc:  # a malformed QoS profile
            text = str(exc)
            raise BagError(f'{source} is not rosbag2 metadata: {text[:1].lower()}{text[1:]}'
                           ) from None
        except (yaml.YAMLError, KeyError, TypeError, ValueError, AttributeError) as exc:
            raise BagError(f'{source} is not rosbag2 metadata: {yaml_problem(exc)}.') from None


def yaml_problem(exc: Exception) -> str:
    """Say in one line why a text is not the YAML (or the mapping) it should be.

    ``it is not YAML at line 3, column 5 (found character '%' that cannot start any token)``;
    ``it has no key 'version'``; else the error's type and first line.
    """
    if isinstance(exc, yaml.YAMLError):
        mark = getattr(exc, 'problem_mark', None)
        lines = str(exc).strip().splitlines()
        problem = getattr(exc, 'problem', None) or (lines[0].rstrip('.:') if lines else
                                                     type(exc).__name__)
        where = f' at line {mark.line + 1}, column {mark.column + 1}' if mark else ''
        return f'it is not YAML{where} ({problem})'
    if isinstance(exc, KeyError):
        return f'it has no key {exc.args[0]!r}' if exc.args else 'a key is missing'
    lines = str(exc).strip().splitlines()
    return f'{type(exc).__name__}: {lines[0] if lines else "malformed"}'


def qos_yaml(profiles: list[QosRecord]) -> str:
    """Return the channel metadata ``offered_qos_profiles``: the profiles as a YAML string."""
    return _qos_yaml(tuple(profiles))


@lru_cache(maxsize=256)
def _qos_yaml(profiles: tuple) -> str:
    # A recorder's topics share a few profiles, and a dump takes about 1.4 ms.
    return dump_yaml([q.to_dict() for q in profiles])


def parse_qos_yaml(text: str) -> list[QosRecord]:
    """Read a channel's ``offered_qos_profiles`` string (empty: no profiles)."""
    if not text.strip():
        return []
    try:
        items = load_yaml(text)
    except yaml.YAMLError as exc:
        raise BagError(f"A channel's offered_qos_profiles is not YAML: "
                       f'{yaml_problem(exc)}.') from None
    if not isinstance(items, list):
        raise BagError(f"A channel's offered_qos_profiles is not a list: {text[:60]!r}.")
    return [QosRecord.from_dict(q) for q in items]


# ---------------------------------------------------------------------------------------------
# PyYAML in yaml-cpp's block layout: sequences indented under their key, null as ~, a string
# plain when it reads back as itself, else double-quoted (empty as ""), no line folding.

_PLAIN = re.compile(r'[A-Za-z0-9_./][A-Za-z0-9_./\-]*')


class _YamlCppDumper(yaml.SafeDumper):
    def increase_indent(self, flow=False, indentless=False):
        return super().increase_indent(flow, False)


def _represent_none(dumper, _):
    return dumper.represent_scalar('tag:yaml.org,2002:null', '~')


def _represent_str(dumper, text):
    plain = _PLAIN.fullmatch(text) and load_yaml(text) == text
    return dumper.represent_scalar('tag:yaml.org,2002:str', text, style=None if plain else '"')


_YamlCppDumper.add_representer(type(None), _represent_none)
_YamlCppDumper.add_representer(str, _represent_str)


def dump_yaml(value) -> str:
    """Return ``value`` (dicts, lists, scalars) as block YAML in yaml-cpp's layout.

    Like yaml-cpp's emitter (and so rosbag2's metadata.yaml and MCAP strings), the text has
    no newline after its last line.
    """
    return yaml.dump(value, Dumper=_YamlCppDumper, default_flow_style=False, sort_keys=False,
                     width=math.inf, allow_unicode=True).rstrip('\n')
