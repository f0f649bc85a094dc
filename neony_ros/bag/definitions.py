"""Message definitions and RIHS01 type hashes from the installed interface packages.

rosbag2 stores, per message type, the type's ``.msg`` text followed by the text of every type it
depends on (depth first, each dependency once, in sorted order per level), each preceded by a
line of 80 ``=`` and a line ``MSG: pkg/Type``. The text comes from the ``.msg`` files installed
under ``share/<pkg>/msg/``; the RIHS01 hash from the ``share/<pkg>/msg/<Type>.json`` type
description the interface generator installs next to it. Nothing here imports rclpy.
"""

from functools import lru_cache
import importlib.util
import json
import os
from pathlib import Path
import re
import sys

from neony_ros.bag.errors import BagError

SEPARATOR = '=' * 80
# A type name as rosbag2 writes it (pkg/msg/Type) or as .msg files reference it (pkg/Type).
_TYPE_NAME = re.compile(r'^([a-zA-Z0-9_]+)/(?:msg/)?([a-zA-Z0-9_]+)$')
# The type of each field or constant: the first word of a line (rosbag2's own expression).
_FIELD_TYPE = re.compile(r'(?:^|\n)\s*([a-zA-Z0-9_/]+)(?:\[[^\]]*\])?\s+')
_PRIMITIVES = frozenset({'bool', 'byte', 'char', 'float32', 'float64', 'int8', 'uint8', 'int16',
                         'uint16', 'int32', 'uint32', 'int64', 'uint64', 'string'})


def split_type_name(type_name: str) -> tuple[str, str]:
    """Return ``(package, Type)`` of ``pkg/msg/Type`` or ``pkg/Type``; BagError otherwise."""
    match = _TYPE_NAME.match(type_name)
    if not match:
        raise BagError(f'Message type {type_name!r} is not of the form pkg/msg/Type '
                       '(for example std_msgs/msg/Float64).')
    return match.group(1), match.group(2)


def _prefixes(package: str) -> list[Path]:
    """Install prefixes that may hold ``share/<package>``, most specific first."""
    prefixes = [Path(p) for p in os.environ.get('AMENT_PREFIX_PATH', '').split(os.pathsep) if p]
    try:
        spec = importlib.util.find_spec(package)  # where pip put the package's Python module
    except (ImportError, ValueError):
        spec = None
    parents = Path(spec.origin).resolve().parents if spec is not None and spec.origin else []
    if len(parents) > 4:  # <prefix>/lib/pythonX.Y/site-packages/<package>/__init__.py
        prefixes.append(parents[4])
    prefixes.append(Path(sys.prefix))
    return list(dict.fromkeys(prefixes))  # each once, in order


@lru_cache(maxsize=None)
def share_dir(package: str) -> Path:
    """Return the installed ``share/<package>`` folder of an interface package."""
    try:
        from ament_index_python.packages import get_package_share_directory
        return Path(get_package_share_directory(package))
    except Exception:  # no ament index in this environment, or the package is not in it
        pass
    tried = []
    for prefix in _prefixes(package):
        candidate = prefix / 'share' / package
        tried.append(str(candidate))
        if (candidate / 'msg').is_dir():
            return candidate
    raise BagError(f'The interface package {package!r} is not installed '
                   f'(looked for its msg/ folder in {", ".join(tried)}).')


def _msg_file(package: str, name: str, suffix: str) -> Path:
    path = share_dir(package) / 'msg' / f'{name}{suffix}'
    if not path.is_file():
        raise BagError(f'{package}/msg/{name} has no {path.name} in {path.parent}.')
    return path


@lru_cache(maxsize=None)
def _msg_text(package: str, name: str) -> str:
    return _msg_file(package, name, '.msg').read_text()


def _dependencies(text: str, package: str) -> list[str]:
    """Non-primitive field types of a .msg text as ``pkg/Type``, sorted (rosbag2's order)."""
    deps = set()
    for match in _FIELD_TYPE.finditer(text):
        field_type = match.group(1)
        if field_type in _PRIMITIVES:
            continue
        deps.add(field_type if '/' in field_type else f'{package}/{field_type}')
    return sorted(deps)


@lru_cache(maxsize=None)
def message_definition(type_name: str) -> str:
    """Return the full ``ros2msg`` schema text of ``type_name``, built as rosbag2 builds it."""
    package, name = split_type_name(type_name)
    seen: set[str] = set()

    def append(pkg: str, msg: str, depth: int) -> str:
        if depth <= 0:
            raise BagError(f'The definition of {type_name} nests deeper than 50 types.')
        text = _msg_text(pkg, msg)
        result = text
        for dep in _dependencies(text, pkg):
            if dep in seen:
                continue
            seen.add(dep)
            dep_pkg, dep_name = split_type_name(dep)
            result += f'\n{SEPARATOR}\nMSG: {dep}\n' + append(dep_pkg, dep_name, depth - 1)
        return result

    return append(package, name, 50)


@lru_cache(maxsize=None)
def type_hash(type_name: str) -> str:
    """Return the RIHS01 hash of ``type_name`` from its installed type-description JSON."""
    package, name = split_type_name(type_name)
    path = _msg_file(package, name, '.json')
    full_name = f'{package}/msg/{name}'
    try:
        hashes = json.loads(path.read_text())['type_hashes']
        return next(h['hash_string'] for h in hashes if h['type_name'] == full_name)
    except (ValueError, KeyError, StopIteration):
        raise BagError(f'{path} holds no type hash for {full_name}.') from None


#: What every live-view channel carries: the ROS 2 wire bytes, described by the .msg text.
MESSAGE_ENCODING = 'cdr'
SCHEMA_ENCODING = 'ros2msg'


def channel_schema(type_name: str) -> tuple:
    """Return ``(schema name, schema encoding, schema text)`` of ``pkg/msg/Type``.

    The name and text are those rosbag2 (and this project's recorder) writes into a bag:
    BagError when the type's .msg files are not installed.
    """
    return type_name, SCHEMA_ENCODING, message_definition(type_name)
