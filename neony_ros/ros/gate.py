"""The start gate between a launcher and its node processes: both sides of one protocol.

A launcher (``neony_launch``) starts a node process with :data:`START_GATE_ENV` set to
:data:`GATE_STDIN` (:func:`gate_env`): the process imports everything, then waits for a go
line on its standard input before it joins the ROS graph; end of input before it, and it exits
0 without having touched DDS. The launcher starts a run's processes while it looks whether the
domain is taken and releases them once it is not, so their imports, most of a node's start-up
CPU, overlap the look. A go line is :data:`START_LINE`, then optionally the executables it
releases (:func:`go_line`): a container hosting several nodes is released in steps, reading
later go lines while its first nodes spin (:class:`LaterReleases`).
"""

import queue
import sys
import threading
from typing import Mapping, Optional, Sequence

START_GATE_ENV = 'NEONY_START_GATE'
#: The one gate there is: the go line comes on standard input.
GATE_STDIN = 'stdin'
START_LINE = 'go'


def gate_env(env: Mapping[str, str]) -> dict:
    """Return ``env`` for a process started behind the gate."""
    return dict(env, **{START_GATE_ENV: GATE_STDIN})


def go_line(executables: Sequence[str] = ()) -> str:
    """Return the go line releasing ``executables`` (none named: every node of the process)."""
    return ' '.join([START_LINE, *executables]) + '\n'


def go_words(line: str) -> Optional[list]:
    """Return the executables a go line releases ([] for all), None for any other line."""
    words = line.split()
    if not words or words[0] != START_LINE:
        return None
    return words[1:]


class LaterReleases:
    """The go lines a gated process hosting several nodes reads while it spins.

    A thread reads standard input; each ``go exe ...`` line queues those executables and
    wakes the executor, whose thread then builds their nodes (:func:`run_nodes`).
    """

    def __init__(self):
        self.queue = queue.SimpleQueue()
        self.wake = None  # the executor's wake-up, once a node exists

    def start(self) -> None:
        threading.Thread(target=self._read, name='neony-gate', daemon=True).start()

    def _read(self) -> None:
        for line in sys.stdin:
            released = go_words(line)
            if released is not None:
                self.queue.put(released)
                if self.wake is not None:
                    self.wake()

    def due(self) -> list:
        """Return the executables released since the last call, in order."""
        names = []
        while True:
            try:
                names += self.queue.get_nowait()
            except queue.Empty:
                return names
