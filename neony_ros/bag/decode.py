"""Decode CDR messages from the ``ros2msg`` definitions a bag carries (types not installed here).

rosbag2 writes each type's full definition into the MCAP file (its ``.msg`` text and every type
it depends on, separated by ``MSG: pkg/Type`` sections), so a bag can be read where its types
are not installed, as rosbags, mcap-ros2-support and Foxglove read it. The decoding is the
``rosbags`` type store's (2.6x faster than mcap-ros2-support, as
``python -m neony_ros.bench.schema_decode`` measures; docs/bags.md has the figure): the
definition is parsed once per text and the store generates a decoder per type. Messages
come back as rosbags' dataclasses, with the fields of the definition (fixed and primitive
sequences as numpy arrays). No rclpy.
"""

from collections.abc import Callable
import re

from neony_ros.bag.errors import BagError

ROS2MSG = 'ros2msg'
# A field or constant of type ``byte`` (also ``byte[3]``, ``byte[]``, ``byte[<=4]``).
_BYTE_FIELD = re.compile(r'^(\s*)byte(?=(\[[^\]]*\])?\s)', re.MULTILINE)


def ros2_octets(definition: str) -> str:
    """Return ``definition`` with ``byte`` read as ``uint8``.

    In ROS 2 a ``byte`` is an octet, 0 to 255 (rosidl maps it to IDL ``octet``; rclpy and
    mcap-ros2-support read it unsigned), while rosbags reads the .msg ``byte`` as ROS 1's
    signed int8. The wire layout is the same (one byte, no alignment), so only the value's
    sign changes.
    """
    return _BYTE_FIELD.sub(r'\1uint8', definition)


def _first_line(exc: Exception) -> str:
    lines = [line.strip() for line in str(exc).strip().splitlines() if line.strip()]
    if not lines:
        return type(exc).__name__
    if lines[0].startswith('Could not parse') and len(lines) > 1:
        # rosbags' parse error: its message, the text, a position, then the text from there
        return f'it stops at {lines[-1][:80]!r}'
    return lines[0].rstrip('.')


class SchemaDecoders:
    """One decoder per (type name, definition text), parsed on first use and kept."""

    def __init__(self) -> None:
        self._decoders: dict[tuple[str, str], Callable[[bytes], object]] = {}

    def decoder(self, type_name: str, definition: str, encoding: str = ROS2MSG
                ) -> Callable[[bytes], object]:
        """Return ``decode(cdr_bytes) -> message`` for ``type_name`` from ``definition``.

        ``encoding`` is the schema's (``''``: the bag has no schema for the type). An empty
        ros2msg text is the definition of a message with no fields (``test_msgs/msg/Empty``,
        ``std_srvs/srv/Empty_Request``): decoded as one, its one-byte CDR body is no field.
        BagError (one sentence) when the bag has no ros2msg definition of the type or the
        definition does not parse.
        """
        key = (type_name, definition)
        found = self._decoders.get(key)
        if found is not None:
            return found
        if not encoding and not definition.strip():
            raise BagError(f'The message type {type_name} is not installed and the bag carries '
                           'no definition of it, so its messages can only be read as bytes.')
        if encoding != ROS2MSG:
            raise BagError(f'The message type {type_name} is not installed and the bag defines '
                           f'it as {encoding or "an unnamed encoding"}, not ros2msg, so its '
                           'messages can only be read as bytes.')
        from rosbags.typesys import get_types_from_msg, get_typestore, Stores

        store = get_typestore(Stores.EMPTY)  # one store per definition: no clashes between bags
        try:
            types = get_types_from_msg(ros2_octets(definition), type_name)
            store.register(types)
            name = next(iter(types))  # the type itself, named as rosbags names it
            store.get_msgdef(name)  # generate the decoder now, so a bad definition fails here
        except Exception as exc:  # rosbags raises several kinds for a text it cannot parse
            raise BagError(f'The definition of {type_name} in the bag does not parse: '
                           f'{_first_line(exc)}.') from None

        def decode(data: bytes) -> object:
            return store.deserialize_cdr(data, name)

        self._decoders[key] = decode
        return decode


def decode_error(topic: str, type_name: str, log_time_ns: int, exc: Exception) -> BagError:
    """Return the one-sentence error for a message whose bytes do not fit its definition."""
    return BagError(f'The message on {topic} logged at {log_time_ns} ns does not decode as '
                    f'{type_name}: {_first_line(exc)}.')
