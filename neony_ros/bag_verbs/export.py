"""``neony_bag export``: topics as CSV, every field flattened into a column, plus the log time."""

import csv
import dataclasses
import itertools
import math
from pathlib import Path
import sys
from typing import Optional

from neony_ros.bag.errors import BagError
from neony_ros.bag.reader import BagReader
from neony_ros.bag_verbs.common import format_seconds

HELP = 'topics as CSV (fields flattened into columns, plus the log time)'
DESCRIPTION = ("Write each topic's messages as CSV rows: log_time_ns, log_time_s, then "
               'every field flattened (header.stamp.sec, position.0, ...; a labelled array '
               'gives a column per entry, named by its labels). With one topic '
               '--csv is the file; with several, each goes to <csv stem>_<topic with / as _>'
               '.csv beside it.')

#: The one member rosbags gives a message with no fields (the IDL's dummy member; the CDR's
#: one byte), which rclpy does not list.
EMPTY_PLACEHOLDER = 'structure_needs_at_least_one_member'


def add_arguments(parser) -> None:
    parser.add_argument('bag', nargs='+', help='bag folder(s) or .mcap file(s)')
    parser.add_argument('--topics', nargs='+', required=True, metavar='TOPIC')
    parser.add_argument('--csv', required=True, metavar='OUT', help='the CSV file to write')


def _axis_names(label: str, size: int) -> Optional[list]:
    """Return the names of one labelled axis's entries, or None when the label does not say.

    ``a,b,c`` (size 3) names each entry; ``name:v1,v2`` gives ``name=v1``, ``name=v2``; a
    plain ``name`` gives ``name=0``, ``name=1``, ...
    """
    head, colon, values = label.partition(':')
    if colon:
        parts = values.split(',')
        return [f'{head}={v}' for v in parts] if head and len(parts) == size else None
    parts = label.split(',')
    if len(parts) > 1:
        return parts if len(parts) == size and all(parts) else None
    return [f'{label}={i}' for i in range(size)] if label else None


def labelled_columns(msg, prefix: str = '') -> Optional[dict]:
    """Return a std_msgs ``*MultiArray`` as ``{entry name: value}`` where its labels name them.

    The project's arrays label their layout (``/decision/outcome``: one dimension labelled
    ``trial,outcome,run,state``; ``/decision/q_values``: ``distance_state`` x
    ``option:reach,walk,none``), so a column is named by its entry (``outcome``;
    ``distance_state=0,option=walk``) rather than ``data.1`` beside the label text. None when
    the message is not such an array, or its labels do not name every entry once (then it is
    flattened field by field).
    """
    layout, data = getattr(msg, 'layout', None), getattr(msg, 'data', None)
    dims = getattr(layout, 'dim', None)
    if dims is None or data is None or getattr(layout, 'data_offset', 0) or not len(dims):
        return None
    axes = [_axis_names(str(d.label), int(d.size)) for d in dims]
    if any(a is None for a in axes) or math.prod(len(a) for a in axes) != len(data):
        return None
    names = [','.join(parts) for parts in itertools.product(*axes)]
    if len(set(names)) != len(names):
        return None
    out = {}
    for name, value in zip(names, data):
        out.update(flatten(value, f'{prefix}{name}.'))
    return out


def flatten(msg, prefix: str = '') -> dict:
    """Return a message's fields as ``{column: value}``: nested joined by '.', arrays by index.

    ``header.stamp.sec``, ``position.0``, ``layout.dim.0.label``: the names pandas users
    expect from ``json_normalize``-style flattening. A labelled ``*MultiArray`` gives a column
    per entry, named by its labels (:func:`labelled_columns`).
    """
    labelled = labelled_columns(msg, prefix)
    if labelled is not None:
        return labelled
    out = {}
    if hasattr(msg, 'get_fields_and_field_types'):
        for name in msg.get_fields_and_field_types():
            out.update(flatten(getattr(msg, name), f'{prefix}{name}.'))
        return out
    if dataclasses.is_dataclass(msg) and not isinstance(msg, type):  # decoded from the bag
        # rosbags annotates constants and __msgtype__ as 'ClassVar[...]' strings, which
        # dataclasses takes for fields: they are not (rclpy lists no constants either)
        names = [f.name for f in dataclasses.fields(msg) if 'ClassVar' not in str(f.type)]
        if names == [EMPTY_PLACEHOLDER]:  # a message with no fields, as rclpy has it
            names = []
        for name in names:
            out.update(flatten(getattr(msg, name), f'{prefix}{name}.'))
        return out
    key = prefix[:-1]
    if isinstance(msg, (bytes, bytearray)):
        msg = list(msg)
    if hasattr(msg, 'item') and getattr(msg, 'ndim', 1) == 0:  # a numpy scalar
        msg = msg.item()
    if isinstance(msg, str):
        out[key] = msg
    elif hasattr(msg, '__len__') and hasattr(msg, '__getitem__'):
        for i, item in enumerate(msg):
            out.update(flatten(item, f'{prefix}{i}.'))
    elif isinstance(msg, float):
        out[key] = repr(float(msg))  # the shortest text that reads back as the same float
    else:
        out[key] = msg
    return out


def merge_columns(columns: list[str], row_keys) -> None:
    """Add a row's new columns to ``columns``, each right after the row's previous column.

    Rows of a variable-length array (``position.0`` in one row, ``position.0..2`` in the next)
    keep an array's columns together, in the message's field order.
    """
    known = set(columns)
    previous = None
    for key in row_keys:
        if key not in known:
            columns.insert(columns.index(previous) + 1 if previous is not None else 0, key)
            known.add(key)
        previous = key


def csv_paths(out: Path, topics: list[str]) -> dict[str, Path]:
    """One topic: ``out`` itself. Several: ``<out stem>_<topic with / as _>.csv`` beside it."""
    if len(topics) == 1:
        return {topics[0]: out}
    stem = out.stem if out.suffix == '.csv' else out.name
    return {t: out.with_name(f'{stem}_{t.strip("/").replace("/", "_")}.csv') for t in topics}


def main(args) -> int:
    reader = BagReader([Path(b) for b in args.bag])
    topics = list(dict.fromkeys(args.topics))
    # An unknown topic, or a type neither installed nor defined in the bag (or whose
    # definition does not parse), is refused before anything is written.
    reader.decoders(topics)
    paths = csv_paths(Path(args.csv), topics)
    for path in paths.values():  # a path that cannot be written is refused before any is
        if path.is_dir():
            raise BagError(f'--csv {path} is a folder; give the name of a .csv file.')
        above = next((d for d in path.parents if d.exists()), None)
        if above is not None and not above.is_dir():
            raise BagError(f'--csv {path} cannot be written: {above} is a file, not a folder.')
    if reader.notice:
        print(reader.notice, file=sys.stderr)
    rows: dict[str, list[dict]] = {t: [] for t in topics}
    for topic, msg, log_time in reader.deserialized(topics):
        row = {'log_time_ns': log_time, 'log_time_s': format_seconds(log_time)}
        row.update(flatten(msg))
        rows[topic].append(row)
    for topic, path in paths.items():
        columns = ['log_time_ns', 'log_time_s']
        shapes = set()
        for row in rows[topic]:
            shape = tuple(row)
            if shape not in shapes:  # rows of one shape add nothing new
                shapes.add(shape)
                merge_columns(columns, shape)
        try:
            path.parent.mkdir(parents=True, exist_ok=True)
            with path.open('w', newline='') as stream:
                writer = csv.DictWriter(stream, fieldnames=columns, restval='')
                writer.writeheader()
                writer.writerows(rows[topic])
        except OSError as exc:
            raise BagError(f'Cannot write {path}: {exc.strerror}.') from None
        print(f'{topic}: {len(rows[topic])} rows x {len(columns)} columns -> {path}')
    return 0
