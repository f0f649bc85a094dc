"""The rosbag2 form of an offered QoS profile, without rclpy.

rosbag2 (metadata version 9, Jazzy) stores each publisher's offered profile as a mapping with
policy names as lower-case strings (the rmw ``*_to_str`` spellings) and durations as
``{sec, nsec}``; the same list, dumped as a YAML string, is the MCAP channel's
``offered_qos_profiles`` metadata. ``QosRecord`` holds one profile with durations in integer
nanoseconds; converting from and to ``rclpy.qos.QoSProfile`` is the recording node's job.
"""

from dataclasses import dataclass

from neony_ros.bag.errors import BagError

# rmw's RMW_DURATION_INFINITE ({sec: 9223372036, nsec: 854775807}) in nanoseconds: int64 max.
DURATION_INFINITE_NS = 2**63 - 1
# rmw's RMW_DURATION_UNSPECIFIED ({0, 0}): "use the middleware's default".
DURATION_UNSPECIFIED_NS = 0

HISTORY = ('system_default', 'keep_last', 'keep_all', 'unknown')
RELIABILITY = ('system_default', 'reliable', 'best_effort', 'unknown', 'best_available')
DURABILITY = ('system_default', 'transient_local', 'volatile', 'unknown', 'best_available')
LIVELINESS = ('system_default', 'automatic', 'manual_by_topic', 'unknown', 'best_available')

# rosbag2 before metadata version 9 wrote the rmw enum values as integers; read them too
# (manual_by_node is deprecated in rmw and has no string form: read as unknown).
_LEGACY_INTS = {
    'history': HISTORY,
    'reliability': RELIABILITY,
    'durability': DURABILITY,
    'liveliness': ('system_default', 'automatic', 'manual_by_node', 'manual_by_topic',
                   'unknown', 'best_available'),
}


@dataclass(frozen=True)
class QosRecord:
    """One offered QoS profile as rosbag2 records it (durations in nanoseconds)."""

    history: str = 'keep_last'
    depth: int = 10
    reliability: str = 'reliable'
    durability: str = 'volatile'
    deadline_ns: int = DURATION_INFINITE_NS
    lifespan_ns: int = DURATION_INFINITE_NS
    liveliness: str = 'automatic'
    liveliness_lease_duration_ns: int = DURATION_INFINITE_NS
    avoid_ros_namespace_conventions: bool = False

    def __post_init__(self):
        for field, allowed in (('history', HISTORY), ('reliability', RELIABILITY),
                               ('durability', DURABILITY), ('liveliness', LIVELINESS)):
            if getattr(self, field) not in allowed:
                raise BagError(f'QoS {field} {getattr(self, field)!r} is not one of '
                               f'{", ".join(allowed)}.')
        for field in ('depth', 'deadline_ns', 'lifespan_ns', 'liveliness_lease_duration_ns'):
            value = getattr(self, field)
            if isinstance(value, bool) or not isinstance(value, int) or value < 0:
                raise BagError(f'QoS {field} must be a non-negative integer, not {value!r}.')

    def to_dict(self) -> dict:
        """Return the mapping rosbag2 writes (key order as rosbag2 writes it)."""
        return {
            'history': self.history,
            'depth': self.depth,
            'reliability': self.reliability,
            'durability': self.durability,
            'deadline': _duration_dict(self.deadline_ns),
            'lifespan': _duration_dict(self.lifespan_ns),
            'liveliness': self.liveliness,
            'liveliness_lease_duration': _duration_dict(self.liveliness_lease_duration_ns),
            'avoid_ros_namespace_conventions': bool(self.avoid_ros_namespace_conventions),
        }

    @classmethod
    def from_dict(cls, item: dict) -> 'QosRecord':
        """Read one profile as rosbag2 wrote it (version 9 strings, or older integers)."""
        try:
            return cls(
                history=_policy(item, 'history'),
                depth=int(item['depth']),
                reliability=_policy(item, 'reliability'),
                durability=_policy(item, 'durability'),
                deadline_ns=_duration_ns(item['deadline']),
                lifespan_ns=_duration_ns(item['lifespan']),
                liveliness=_policy(item, 'liveliness'),
                liveliness_lease_duration_ns=_duration_ns(item['liveliness_lease_duration']),
                avoid_ros_namespace_conventions=bool(item['avoid_ros_namespace_conventions']),
            )
        except (KeyError, TypeError, ValueError) as exc:
            raise BagError(f'An offered QoS profile is malformed ({exc!r} in {item!r}).') from None


def _duration_dict(ns: int) -> dict:
    return {'sec': ns // 1_000_000_000, 'nsec': ns % 1_000_000_000}


def _duration_ns(item: dict) -> int:
    return int(item['sec']) * 1_000_000_000 + int(item['nsec'])


def _policy(item: dict, field: str) -> str:
    value = item[field]
    if isinstance(value, int) and not isinstance(value, bool):
        names = _LEGACY_INTS[field]
        name = names[value] if 0 <= value < len(names) else 'unknown'
        return 'unknown' if name == 'manual_by_node' else name
    return str(value).lower()
