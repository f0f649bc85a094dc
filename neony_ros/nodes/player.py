"""player_node (node name ``player``): replay a bag as the recorded graph published it.

Like ``ros2 bag play``: the recorded CDR bytes are published untouched (``Publisher.publish``
takes bytes), in log-time order, each topic with the QoS its publishers offered when it was
recorded (a latched topic is latched again; :func:`neony_ros.ros.bag_qos.offer_for_records`).
Timing is on the steady clock and every message is scheduled against one anchor (a wall time
and the bag time it stands for), never against the previous message, so delays do not add
up; the anchor moves only on resume, step and a change of ``rate``.

Start: the publishers are created at once and the first message goes out ``start_delay_s``
later (1 s by default), so subscribers that are already running are discovered and matched
and miss nothing; on a loaded machine discovery can take longer, and
``wait_for_subscribers`` also holds the start until that many subscriptions are matched.
At the end the player waits (at most ``wait_acked_s``) until every reliable subscriber has
acknowledged every message, then exits with code 0, or starts again with ``loop``.
``clock``: ``/clock`` carries the bag time, published before each message
with that message's log time and at ``clock_rate_hz`` in between, never passing a message
not yet published.

Publishing needs each topic's message type installed here, as with ``ros2 bag play`` (a bag's
own definitions are enough to read it, not to publish it): a topic whose type is not installed
is skipped with one warning sentence (in :attr:`PlayerNode.skipped`) and the others play; one
named in ``topics`` is refused.
"""

import time

from rclpy.duration import Duration
from rosgraph_msgs.msg import Clock
from std_srvs.srv import Trigger

from neony_ros.bag import BagError, BagReader, installed_class, message_class
from neony_ros.bag.config import PlayerConfig
from neony_ros.params import UsageError
from neony_ros.ros import topics as ifc
from neony_ros.ros.bag_qos import offer_for_records
from neony_ros.ros.counting import CountedNode
from neony_ros.ros.parameters import declare_config
from neony_ros.ros.process import end_process, run_node
from neony_ros.ros.waiting import STEADY


class Timeline:
    """Bag time <-> steady wall time for a replay at ``rate``, with pause (pure, no ROS).

    ``anchor(wall_ns, bag_ns)`` says that bag time ``bag_ns`` plays at ``wall_ns``; a
    message logged at ``t`` is due at ``wall_ns + (t - bag_ns) / rate``.
    """

    def __init__(self, rate: float, bag_ns: int, paused: bool):
        self.rate = rate
        self.paused = paused
        self._wall_ns = None  # None: not started (or paused); bag time stands at _bag_ns
        self._bag_ns = bag_ns

    def start(self, wall_ns: int) -> None:
        """Begin playing (unless paused) at ``wall_ns``."""
        if not self.paused:
            self._wall_ns = wall_ns

    def now(self, wall_ns: int) -> int:
        """Return the bag time that ``wall_ns`` stands for."""
        if self._wall_ns is None:
            return self._bag_ns
        return self._bag_ns + int((wall_ns - self._wall_ns) * self.rate)

    def due(self, bag_ns: int) -> int:
        """Return the wall time at which bag time ``bag_ns`` plays (only while playing)."""
        return self._wall_ns + int((bag_ns - self._bag_ns) / self.rate)

    @property
    def playing(self) -> bool:
        return self._wall_ns is not None

    def pause(self, wall_ns: int, limit_ns: int) -> None:
        """Stop the bag time where it is (at most ``limit_ns``, the next message's time)."""
        self._bag_ns = min(self.now(wall_ns), limit_ns)
        self._wall_ns = None
        self.paused = True

    def resume(self, wall_ns: int) -> None:
        """Play on from the bag time where it stopped."""
        self.paused = False
        self._wall_ns = wall_ns

    def jump(self, bag_ns: int) -> None:
        """Set the stopped bag time (a step published the message logged at ``bag_ns``)."""
        self._bag_ns = bag_ns

    def set_rate(self, wall_ns: int, rate: float) -> None:
        """Change the rate from now on: re-anchor at the current bag time."""
        if self._wall_ns is not None:
            self._bag_ns, self._wall_ns = self.now(wall_ns), wall_ns
        self.rate = rate

    def restart(self, wall_ns: int, bag_ns: int) -> None:
        """Anchor ``bag_ns`` at ``wall_ns`` (the start of another loop)."""
        self._bag_ns = bag_ns
        if self._wall_ns is not None:
            self._wall_ns = wall_ns


def _steady_ns() -> int:
    return STEADY.now().nanoseconds


class PlayerNode(CountedNode):
    """Holds the :class:`BagReader`, one publisher per replayed topic and the timeline.

    ``exit_at_end``: shut the context down when the replay ends (the executable's
    behaviour); an in-process user leaves it False and watches :attr:`finished`.
    """

    def __init__(self, exit_at_end: bool = True, **node_kwargs):
        super().__init__('player', **node_kwargs)
        self.config = declare_config(self, PlayerConfig, self._reconfigure)
        self.exit_at_end = exit_at_end
        self.finished = False
        self.published = 0
        self.skipped: dict[str, str] = {}  # topic -> the sentence that says why it is not played
        self.reader = self._open(self.config)
        self.topics = self._choose_topics()
        self._replaying = {}
        for name in self.topics:
            info = self.reader.topics[name]
            self._replaying[name] = self.create_publisher(
                message_class(info.type_name), name,
                offer_for_records(info.offered_qos, self.config.queue_depth))
        self._clock_pub = None
        if self.config.clock:
            self._clock_pub = self.create_publisher(Clock, ifc.CLOCK.name, ifc.CLOCK.qos)
            self.create_timer(1.0 / self.config.clock_rate_hz, self._tick_clock, clock=STEADY)
        self._first_ns = self.reader.start_ns + round(self.config.start_offset_s * 1e9)
        self._last_clock_ns = None
        self.timeline = Timeline(self.config.rate, self._first_ns, self.config.paused)
        self._rewind()
        if self._next is None:
            raise UsageError(
                f"parameter 'start_offset_s' is {self.config.start_offset_s:g}: no message of "
                f'{", ".join(self.topics)} is left after it (the bag lasts '
                f'{self.reader.duration_ns * 1e-9:g} s).')
        self._started = False  # the first message's start delay has passed
        self.create_service(Trigger, ifc.PLAYER_PAUSE.name, self._pause)
        self.create_service(Trigger, ifc.PLAYER_RESUME.name, self._resume)
        self.create_service(Trigger, ifc.PLAYER_STEP.name, self._step)
        self._timer = self.create_timer(max(self.config.start_delay_s, 1e-6), self._start,
                                        clock=STEADY)
        self._started_wall = None
        self._waiting = False
        count = sum(self.reader.topics[t].message_count for t in self.topics)
        self.get_logger().info(
            f'playing {self.config.bag}: {count} messages on {len(self.topics)} topics, '
            f'{self.reader.duration_ns * 1e-9:.3f} s at rate {self.config.rate:g}'
            + (' (paused)' if self.config.paused else ''))

    # -- set-up -----------------------------------------------------------------------------

    def _open(self, config: PlayerConfig) -> BagReader:
        if not config.bag:
            raise UsageError("parameter 'bag' is empty; give a bag folder or an .mcap file "
                              '(-p bag:=PATH).')
        try:
            reader = BagReader(config.bag)
        except BagError as exc:
            raise UsageError(str(exc)) from None
        if reader.notice:
            self.get_logger().warning(reader.notice)
        return reader

    def _choose_topics(self) -> list:
        available = self.reader.topics
        unknown = [t for t in self.config.topics if t not in available]
        if unknown:
            raise UsageError(f'{", ".join(unknown)} not in the bag {self.config.bag}; it has '
                              f'{", ".join(available) or "no topics"}.')
        chosen = list(self.config.topics) or list(available)
        if self.config.clock and ifc.CLOCK.name in chosen:
            chosen.remove(ifc.CLOCK.name)  # the replay's own /clock stands for it
        playable = []
        for name in chosen:
            type_name = available[name].type_name
            try:
                installed = installed_class(type_name) is not None
            except BagError:  # a type name of no ROS 2 form cannot be installed either
                installed = False
            if not installed:
                reason = (f'{name} is not replayed: its type {type_name} is not installed here, '
                          'and publishing needs the installed type (as ros2 bag play does).')
                if self.config.topics:
                    raise UsageError(reason)
                self.skipped[name] = reason
                self.get_logger().warning(reason)
                continue
            playable.append(name)
        if not any(available[t].message_count for t in playable):
            raise UsageError(f'the bag {self.config.bag} has no messages on '
                              f'{", ".join(playable) or "any replayable topic"}.')
        return playable

    def _all_publishers(self) -> list:
        pubs = list(self._replaying.values())
        return pubs + [self._clock_pub] if self._clock_pub is not None else pubs

    def _rewind(self) -> None:
        self._messages = iter(self.reader.messages(self.topics, start_ns=self._first_ns))
        self._next = next(self._messages, None)

    def _reconfigure(self, config: PlayerConfig) -> None:
        self.timeline.set_rate(_steady_ns(), config.rate)
        self.config = config
        if self._started:  # before, the timer waits out the start delay: leave it be
            self._arm()

    # -- playing ----------------------------------------------------------------------------

    def _start(self) -> None:
        matched = sum(pub.get_subscription_count() for pub in self._all_publishers())
        if matched < self.config.wait_for_subscribers:
            if not self._waiting:
                self._waiting = True
                self.get_logger().info(
                    f'waiting for {self.config.wait_for_subscribers} matched subscriptions '
                    f'({matched} so far)')
            self._timer.timer_period_ns = 10_000_000  # poll: matching raises no event
            self._timer.reset()
            return
        self._timer.cancel()
        self._timer.callback = self._play
        self._started = True
        self._started_wall = time.monotonic()
        self.timeline.start(_steady_ns())
        self._play()

    def _play(self) -> None:
        """Publish every message that is due, then sleep until the next one."""
        while self._next is not None and self.timeline.playing:
            if self.timeline.due(self._next[2]) > _steady_ns():
                break
            self._publish_next()
        if self._next is None:
            self._at_end()
        else:
            self._arm()

    def _arm(self) -> None:
        """Wake at the next message's due time (nothing to wake for while paused)."""
        if self._next is None or not self.timeline.playing:
            self._timer.cancel()
            return
        wait = max(self.timeline.due(self._next[2]) - _steady_ns(), 1)
        self._timer.timer_period_ns = wait
        self._timer.reset()

    def _publish_next(self) -> None:
        topic, data, log_time = self._next
        self._publish_clock(log_time)
        self._replaying[topic].publish(data)
        self.published += 1
        try:
            self._next = next(self._messages, None)
        except BagError as exc:  # a damaged chunk mid-bag: the replay ends there, and says so
            self.get_logger().error(f'replay stopped after {self.published} messages: {exc}')
            self._next = None

    def _publish_clock(self, bag_ns: int) -> None:
        if self._clock_pub is None:
            return
        if self._last_clock_ns is not None and bag_ns <= self._last_clock_ns:
            return
        self._last_clock_ns = bag_ns
        msg = Clock()
        msg.clock.sec, msg.clock.nanosec = divmod(bag_ns, 1_000_000_000)
        self._clock_pub.publish(msg)

    def _tick_clock(self) -> None:
        if self.finished:
            return
        now = self.timeline.now(_steady_ns())
        if self._next is not None:
            now = min(now, self._next[2])
        self._publish_clock(now)

    def _at_end(self) -> None:
        if self.config.loop:
            self._rewind()
            self._last_clock_ns = None  # the bag time starts again
            self.timeline.restart(_steady_ns(), self._first_ns)
            self._arm()
            return
        self._timer.cancel()
        took = time.monotonic() - (self._started_wall or time.monotonic())
        deadline = time.monotonic() + self.config.wait_acked_s
        unacked = [name for name, pub in self._replaying.items() if not pub.wait_for_all_acked(
            Duration(nanoseconds=max(0, int((deadline - time.monotonic()) * 1e9))))]
        if unacked:
            self.get_logger().warning(
                f'not every subscriber acknowledged every message on {", ".join(unacked)} '
                f'within {self.config.wait_acked_s:g} s.')
        self.get_logger().info(f'replay finished: {self.published} messages in {took:.3f} s')
        self.finished = True
        if self.exit_at_end:
            self.context.try_shutdown()

    # -- services ---------------------------------------------------------------------------

    def _pause(self, request, response):
        if self.timeline.paused:
            response.success, response.message = False, 'already paused'
            return response
        limit = self._next[2] if self._next is not None else self.timeline.now(_steady_ns())
        self.timeline.pause(_steady_ns(), limit)
        self._arm()
        response.success, response.message = True, 'paused'
        return response

    def _resume(self, request, response):
        if not self.timeline.paused:
            response.success, response.message = False, 'already playing'
            return response
        self.timeline.resume(_steady_ns())
        if self._started_wall is None:
            self._started_wall = time.monotonic()
        self._started = True
        self._timer.callback = self._play
        self._play()
        response.success, response.message = True, 'playing'
        return response

    def _step(self, request, response):
        if not self.timeline.paused:
            response.success = False
            response.message = 'step works while paused: call /player/pause first'
            return response
        if self._next is None:
            response.success, response.message = False, 'no message left'
            return response
        topic, _, log_time = self._next
        self.timeline.jump(log_time)
        self._publish_next()
        response.success = True
        response.message = f'{topic} at {log_time * 1e-9:.9f} s'
        if self._next is None:
            self._at_end()
        return response


def main(args=None):
    """Console script ``player_node``."""
    end_process(run_node(PlayerNode, args))


if __name__ == '__main__':
    main()
