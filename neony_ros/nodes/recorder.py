"""recorder_node (node name ``recorder``): the graph's topics into one rosbag2-compatible bag.

Like ``ros2 bag record -a -s mcap``: every topic with a publisher is recorded, topics that
appear later too (the graph is polled on a steady timer, so polling goes on while sim time
stands still), hidden topics (a name part starting with ``_``) left out, ``/rosout`` and
``/parameter_events`` recorded like the rest; or only the ``topics`` named. Subscriptions are
raw (the CDR bytes go to the bag untouched) with a QoS adapted to what the publishers offer
(:func:`neony_ros.ros.bag_qos.request_for_offers`), and those offered profiles are stored.

The subscriptions are never in the executor's wait set: a steady timer drains them every
``DRAIN_PERIOD_S`` (5 ms), taking what each holds and then writing each topic's messages as one
batch (:meth:`neony_ros.bag.BagWriter.write_batches`, which packs the MCAP message records
with one ``struct.pack`` each). Woken per message, the recorder would spend most of its CPU
rebuilding the wait set of every recorded topic. Every topic is polled in every drain: a take
that finds nothing costs about 0.5 us (each subscription's handle is held in use from its
creation to :meth:`RecorderNode.finish`, not entered per take), 36 topics about 20 us a drain,
less than asking an rcl wait set with a zero timeout which of them hold messages (about 75 us
when none does), and polling keeps every topic's log times within ``DRAIN_PERIOD_S``.

A message's log time is the time of its drain on the node's clock (sim time under
``use_sim_time``): the clock is read once per drain, after the takes, so each message of the
drain arrived before that time, at most ``DRAIN_PERIOD_S`` (and the drain's own takes) earlier.
Its publish time is the publisher's source timestamp, as rosbag2 writes them (receive time and
source timestamp). A throttled topic keeps the first message of a drain that comes at least its
period after the last one in the bag, and the rest of that drain (logged 0 ns after it) out.

Chunks older than ``max_chunk_age_s`` of wall time are written out by a steady timer, so a
SIGKILL loses at most that much. A normal stop, Ctrl-C or SIGTERM (rclpy's signal handlers
shut the context down; :func:`neony_ros.ros.process.run_node` then destroys the node) first
takes what the subscriptions still hold, then finishes the bag (summary, metadata.yaml).
"""

from datetime import datetime
from pathlib import Path
import re
import signal
import threading
import time

from rclpy.event_handler import SubscriptionEventCallbacks
from std_srvs.srv import Trigger

from neony_ros.bag import BagError, BagWriter, message_class
from neony_ros.bag.config import RecorderConfig, throttle_periods
from neony_ros.params import UsageError
from neony_ros.ros import topics as ifc
from neony_ros.ros.bag_qos import qos_to_record, request_for_offers, selects
from neony_ros.ros.counting import CountedNode
from neony_ros.ros.parameters import declare_config
from neony_ros.ros.process import end_process, run_node
from neony_ros.ros.waiting import STEADY

# Messages one drain takes from one subscription: at DRAIN_PERIOD_S that is 51,200 msg/s per
# topic, and few enough that the other topics, timers and services get their turn.
BATCH = 256
#: Wall-clock period of taking what the subscriptions hold (s).
DRAIN_PERIOD_S = 0.005


_NO_EVENTS = SubscriptionEventCallbacks(use_default_callbacks=False)


def _never_called(_data) -> None:  # pragma: no cover - a Polled group is never executed
    raise AssertionError('a drained subscription was executed')


def default_output(now: datetime = None) -> Path:
    """``runs/<date-time>/bag`` under the current directory: one folder per run."""
    stamp = (now or datetime.now()).strftime('%Y-%m-%d_%H-%M-%S')
    return Path('runs') / stamp / 'bag'


class RecorderNode(CountedNode):
    """Holds the :class:`BagWriter` and one raw subscription per recorded topic."""

    def __init__(self, **node_kwargs):
        super().__init__('recorder', **node_kwargs)
        self.config = declare_config(self, RecorderConfig)
        self.folder = Path(self.config.output) if self.config.output else default_output()
        try:
            self.writer = BagWriter(self.folder, compression=self.config.compression,
                                    chunk_size=self.config.chunk_size,
                                    max_chunk_age_s=self.config.max_chunk_age_s)
        except BagError as exc:
            raise UsageError(str(exc)) from None
        self.paused = False
        self.dropped_while_paused = 0
        self._exclude = [re.compile(p) for p in self.config.exclude]
        self._throttle = throttle_periods(self.config.throttle)
        self._last_ns = {}  # a throttled topic's last log time in the bag
        self.throttled = 0  # messages a throttle kept out of the bag
        self._recorded = {}
        self._takers = []  # (topic, its subscription's take_message, message class)
        self._held = []  # the subscriptions' handles, held in use while they are drained
        self._refused = {}  # topic -> the sentence said once about why it is not recorded
        self.create_service(Trigger, ifc.RECORDER_PAUSE.name, self._pause)
        self.create_service(Trigger, ifc.RECORDER_RESUME.name, self._resume)
        self.create_service(Trigger, ifc.RECORDER_SPLIT.name, self._split)
        self._drained = ifc.Polled()
        self.peak_rate = 0  # most messages taken within one whole second of steady time
        self.drain_s = 0.0  # wall time spent in the drains (taking and writing)
        self._second, self._in_second = None, 0
        self.create_timer(self.config.polling_interval_s, self._poll, clock=STEADY)
        self.create_timer(DRAIN_PERIOD_S, self._drain_tick, clock=STEADY)
        self.create_timer(min(0.1, self.config.max_chunk_age_s / 2), self.writer.flush_due,
                          clock=STEADY)
        what = ', '.join(self.config.topics) if self.config.topics else 'every topic'
        self.get_logger().info(f'recording {what} to {self.folder.resolve()}')
        self._poll()

    # -- topics -----------------------------------------------------------------------------

    def selected(self, topic: str) -> bool:
        """Whether ``topic`` is to be recorded (named, or not hidden; and not excluded)."""
        return selects(topic, self.config.topics, self._exclude)

    def _poll(self) -> None:
        for topic, types in self.get_topic_names_and_types():
            if topic in self._recorded or topic in self._refused or \
                    not self.selected(topic):
                continue
            offers = [info.qos_profile for info in self.get_publishers_info_by_topic(topic)]
            if not offers:  # subscribers only: the first publisher's offer decides the QoS
                continue
            if len(types) != 1:
                self._refuse(topic, f'topic {topic} has several types ({", ".join(types)}); '
                             'it is not recorded.')
                continue
            try:
                cls = message_class(types[0])
                self.writer.add_topic(topic, types[0], [qos_to_record(q) for q in offers])
            except BagError as exc:
                self._refuse(topic, f'topic {topic} is not recorded: {exc}')
                continue
            qos = request_for_offers(offers, self.config.queue_depth)
            # No QoS-event handler: the request is derived from the offers, so it matches
            # every publisher, and each handler would be one more waitable in every turn.
            sub = self._recorded[topic] = self.create_subscription(
                cls, topic, _never_called, qos, raw=True, callback_group=self._drained,
                event_callbacks=_NO_EVENTS)
            # Held in use until finish() (rclpy then destroys it), so that a take needs no
            # ``with sub.handle`` of its own: that halves what an empty take costs.
            self._held.append(sub.handle)
            sub.handle.__enter__()
            self._takers.append((topic, sub.handle.take_message, sub.msg_type))
            self.get_logger().info(
                f'recording {topic} ({types[0]}, {qos.reliability.name.lower()}, '
                f'{qos.durability.name.lower()})')

    def _refuse(self, topic: str, sentence: str) -> None:
        self._refused[topic] = sentence
        self.get_logger().warning(sentence)

    def _drain_tick(self) -> None:
        start = time.perf_counter()
        taken = self._drain(BATCH)
        second = int(time.monotonic())  # the graph's rate, counted per whole steady second
        if second != self._second:
            self._second, self._in_second = second, 0
        self._in_second += taken
        self.peak_rate = max(self.peak_rate, self._in_second)
        self.drain_s += time.perf_counter() - start

    def _drain(self, limit: int) -> int:
        """Take up to ``limit`` messages from each subscription, then write them; return how many.

        The clock is read once, after the takes, for every message of the drain: each was
        taken (and so had arrived) before that reading.
        """
        batches = []
        taken = 0
        for topic, take, cls in self._takers:
            batch = []
            while len(batch) < limit:
                item = take(cls, True)
                if item is None:
                    break
                batch.append((item[0], item[1].get('source_timestamp') or None))
            if batch:
                batches.append((topic, batch))
                taken += len(batch)
        if batches:
            now = self.get_clock().now().nanoseconds
            if self.paused:
                self.dropped_while_paused += taken
            else:
                self.writer.write_batches(now, self._throttled(batches, now))
        return taken

    def _throttled(self, batches: list, now: int) -> list:
        """Return the ``(topic, batch)`` pairs of a drain at ``now`` with the throttles applied.

        A throttled topic keeps the first message of a drain that comes at least its period
        after the last one in the bag (the rest of the drain would be 0 ns after it).
        """
        if not self._throttle:
            return batches
        kept = []
        for topic, batch in batches:
            period = self._throttle.get(topic)
            if period is not None:
                last = self._last_ns.get(topic)
                if last is not None and now - last < period:
                    self.throttled += len(batch)
                    continue
                self._last_ns[topic] = now
                self.throttled += len(batch) - 1
                batch = batch[:1]
            kept.append((topic, batch))
        return kept

    # -- services ---------------------------------------------------------------------------

    def _pause(self, request, response):
        response.success = not self.paused
        response.message = 'paused' if response.success else 'already paused'
        self.paused = True
        return response

    def _resume(self, request, response):
        response.success = self.paused
        response.message = 'recording' if response.success else 'already recording'
        self.paused = False
        return response

    def _split(self, request, response):
        path = self.writer.split()
        self.get_logger().info(f'split: now writing {path}')
        response.success, response.message = True, str(path)
        return response

    # -- stop -------------------------------------------------------------------------------

    def drain(self) -> int:
        """Write everything the subscriptions still hold (at the stop)."""
        drained = 0
        while True:
            taken = self._drain(BATCH)
            drained += taken
            if not taken:
                return drained

    def _release(self) -> None:
        """Let go of the subscriptions' handles (held since each was created)."""
        while self._held:
            self._held.pop().__exit__(None, None, None)

    def finish(self) -> None:
        """Drain the subscriptions and finish the bag (summary, metadata.yaml); idempotent.

        When a signal stopped the node, a second Ctrl-C or SIGTERM while the bag is being
        finished is ignored: it would otherwise interrupt the writing of the summary.
        """
        if self.writer.closed:
            return
        if not self.context.ok() and threading.current_thread() is threading.main_thread():
            for sig in (signal.SIGINT, signal.SIGTERM):
                signal.signal(sig, signal.SIG_IGN)
        drained = 0
        try:
            drained = self.drain()
        except Exception as exc:  # a subscription already gone: what was written stays
            self._say(f'warning: could not take the last messages: {exc}')
        self._takers = []
        self._release()
        self.writer.close()
        counts = self.writer.message_counts
        missing = [t for t in self.config.topics if t not in counts]
        if missing:
            self._say(f'warning: never saw a publisher on {", ".join(missing)}.')
        self._say(f'bag finished: {self.folder.resolve()} ({sum(counts.values())} messages on '
                  f'{len(counts)} topics, {drained} of them taken at the stop, at most '
                  f'{self.peak_rate} in one second of wall time, {self.drain_s:.3f} s in its '
                  f'drains; {self.throttled} kept out by its throttle; '
                  f'{len(self.writer.files)} file(s))')

    def _say(self, sentence: str) -> None:
        """Log; after Ctrl-C or SIGTERM the context is gone, so print instead of /rosout."""
        if self.context.ok():
            self.get_logger().info(sentence)
        else:
            print(f'[recorder] {sentence}', flush=True)

    def destroy_node(self):
        """Finish the bag first: every way of stopping the process comes through here."""
        self.finish()
        return super().destroy_node()


def main(args=None):
    """Console script ``recorder_node``."""
    end_process(run_node(RecorderNode, args))


if __name__ == '__main__':
    main()
