r"""What a node published, per topic: the count a bag is checked against (``make soak``).

Nothing else knows how many messages left a publisher. Every node of the package is a
:class:`CountedNode`: its publishers (rclpy's own ``/parameter_events`` one among them, and
those made in its constructor) are :class:`CountingPublisher`\ s, which add one to
:data:`PUBLISHED` per message (a dict increment, under 1 us). ``/rosout`` is published by rcl
itself and is not counted. A node process prints the counts once it stops spinning
(:func:`print_published`), into its log: only when its standard output is not a terminal (a
launcher's log file, a pipe), never on a user's terminal; :func:`parse_published` reads them
back from the log.
"""

from collections import Counter
import json
import sys

from rclpy.node import Node
from rclpy.publisher import Publisher

#: The line a node process prints when it stops spinning: this prefix, then JSON {topic: n}.
PUBLISHED_PREFIX = 'published per topic: '
#: Messages this process's CountedNodes published, per topic.
PUBLISHED = Counter()


class CountingPublisher(Publisher):
    """A publisher that counts each message it publishes in :data:`PUBLISHED`."""

    def publish(self, msg) -> None:
        """Publish ``msg`` (a message or its serialised bytes) and count it."""
        super().publish(msg)
        PUBLISHED[self.topic_name] += 1


class CountedNode(Node):
    """A Node whose publishers count what they publish (:class:`CountingPublisher`)."""

    def create_publisher(self, *args, **kwargs) -> Publisher:
        """Create a publisher as rclpy does, counting by default."""
        kwargs.setdefault('publisher_class', CountingPublisher)
        return super().create_publisher(*args, **kwargs)


def published_line() -> str:
    """Return the end-of-process line: :data:`PUBLISHED_PREFIX`, then the counts as JSON."""
    return PUBLISHED_PREFIX + json.dumps(dict(sorted(PUBLISHED.items())))


def print_published(stream=None) -> bool:
    """Print :func:`published_line` to ``stream`` (sys.stdout) unless it is a terminal.

    The line is for logs (``make soak``, the launcher's tests read it from a node's log file),
    not for a user who pressed Ctrl-C: on a terminal nothing is printed. Returns whether it
    was printed (not when there is no stream, or one already closed).
    """
    stream = sys.stdout if stream is None else stream
    try:
        if stream is None or stream.isatty():
            return False
        print(published_line(), file=stream, flush=True)
    except (OSError, ValueError):  # closed, or a pipe whose reader went away
        return False
    return True


def parse_published(text: str):
    """Return the counts of the last end-of-process line in a node's output, or None."""
    found = None
    for line in text.splitlines():
        at = line.find(PUBLISHED_PREFIX)
        if at >= 0:
            try:
                found = json.loads(line[at + len(PUBLISHED_PREFIX):])
            except ValueError:
                continue
    return found
