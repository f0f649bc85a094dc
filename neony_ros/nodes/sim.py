"""sim_node (node name ``sim``): the MuJoCo infant humanoid, the object and sim time.

Lockstep (``mode: lockstep``, the default). Physics advances only while
a commanded motion runs. A ``/neony/joint_trajectory`` message is validated on arrival (unknown
or repeated joint names, no points, a point whose number of positions differs from the number
of names, NaN/inf, times not strictly increasing or not positive, targets outside the joint
ranges: rejected with one logged sentence, nothing changes). A valid one runs for exactly
round(T / timestep) physics steps, T = the last point's ``time_from_start``; targets are
interpolated linearly from those in force (velocities and accelerations in the message are
ignored). Joints not named keep their targets. Then the sim holds: no physics while idle.

Trajectories that arrive while one runs are queued (FIFO, at most ``QUEUE_LIMIT``; more are
rejected) and each starts, in arrival order, from the targets the previous one ended with: no
replacement, so the result depends only on the sequence of commands, never on timing.

Publishing during a motion, all stamped with sim time = whole physics steps x timestep
(exact in nanoseconds; sim time never rewinds, not even on reset):

- every 1/``state_rate_hz`` of sim time from the motion's start: ``/clock`` then
  ``/joint_states`` (and ``/neony/odom`` in between when ``odom_every_sample`` is set, and
  always in realtime mode: dense odometry costs about 0.1 of the lockstep physics speed); in
  lockstep ``/clock`` only if 1/``clock_max_rate_hz`` of wall time has passed since the last
  one (every use_sim_time node wakes for each ``/clock``, and a lockstep motion runs at
  20-300x real time; 0 = with every sample);
- at the motion's end, in this order: ``/clock`` (end time), ``/neony/touch``,
  ``/neony/fallen``, ``/object/distance``, ``/neony/odom``, then ``/joint_states`` stamped
  start + duration, ``/neony/joint_targets`` (latched: the targets now in force), the motion's
  ``/neony/motion_result``, then ``/sim/real_time_factor`` (sim s / wall s of that motion).

``/neony/scene`` (visualization_msgs/MarkerArray, frame ``world``): the robot, the ball and
the floor as markers (:mod:`neony_ros.physics.scene`: one per MJCF geom, a capsule as a
cylinder and two spheres) at the geom poses MuJoCo computed in its last step, every
``ceil(1/(scene_rate_hz * timestep_s))`` physics steps of a motion (at most ``scene_rate_hz``
in sim time, held and sent with the slice's state samples), with every final state and while
idle; realtime mode: at most that often, with the state samples.

``/neony/touch`` and ``/neony/fallen`` (latched) published at a motion's end report the
motion as a whole: true if a hand touched the ball / the robot was fallen at ANY physics step
of it (the semantics of ``Robot.execute``'s ``MotionResult``), not just at its last step.

Every trajectory message gets exactly one result (diagnostic_msgs/DiagnosticStatus, see
``interfaces.MOTION_RESULT``) named by the trajectory's ``header.frame_id``, the command id its
sender chose, on the commander's topic (``names.motion_result_topic``: the walking and reaching
nodes' own ``/neony/motion_result/<node>``, everybody else ``/neony/motion_result``): ``done``
(with what the motion did and the state it ended in: touched, fell, advance, the torso pose,
the ball and its distance, the joint targets in force, start and end stamps; equal to the
latched topics after it), ``rejected`` (the sentence) or ``cancelled`` (by ``/sim/reset``). A
non-empty id seen before is not run again: its stored result is republished (the last
``KNOWN_IDS`` ids are kept), so senders may resend.

Idle in lockstep, the node republishes the held ``/clock``, ``/joint_states`` and
``/neony/odom`` every 1/``idle_rate_hz`` s of wall time (steady timer), same stamps: a late
subscriber sees the state, and time does not move.

Other commands: ``/object/place`` (PointStamped, frame ``world`` or empty; NaN/inf or a height
outside (0, 0.6] m rejected) moves the ball at once, even mid-motion, and republishes
``/object/pose`` and ``/object/distance``; ``/sim/reset`` (Trigger) cancels the running and
queued motions, puts the robot (not the ball) in the ``stand`` keyframe with seeded noise of
``reset_noise_deg`` and publishes the state (touch/fallen: instantaneous values);
``/sim/step`` (Trigger) runs one control period (1/``state_rate_hz``) holding the targets and
publishes like a motion's end; it is refused while a motion runs. Setting parameter ``mature``
applies or releases the maturity tie at once (walking onset).

Execution: a motion runs in slices of at most ``SLICE_STEPS`` physics steps per executor
callback (the first in the callback that starts the motion, the next ones on a guard
condition that re-arms itself), so services, placements and parameter changes are
served between slices while lockstep determinism is untouched (slicing never changes the
physics). In lockstep the state samples of a slice (``/clock``, ``/joint_states``) are encoded
as they are stepped and sent together when the slice ends or the motion finishes, in the same
order with the same stamps: a DDS send between two physics steps evicts the physics' working
set from the caches (batched, the sim node runs at about 0.78 of raw ``mj_step``'s speed,
sending per step at 0.72; ``bench/sim_throughput``). With ``odom_every_sample`` every sample
goes out at once (the odometry message is reused). The stepping itself is
``Robot.advance_steps`` (slice-at-once interpolation, cheap per-step touch/fall watch), so a
node motion is bit-identical to ``Robot.execute``.

``mode: realtime`` free-runs physics on a wall-clock (steady) timer at ``real_time_factor``,
holding the targets when no motion runs; the sim itself never uses sim time for its timers.
"""

from collections import deque, OrderedDict
import dataclasses
import math
import time

from builtin_interfaces.msg import Time
from diagnostic_msgs.msg import DiagnosticStatus
from geometry_msgs.msg import PointStamped
import numpy as np
from rclpy.clock import Clock, ClockType
from std_msgs.msg import Float64

from neony_ros import names
from neony_ros.names import WORLD_FRAME
from neony_ros.params import UsageError
from neony_ros.physics import robot as rb
from neony_ros.physics.config import SimConfig
from neony_ros.physics.scene import scene_shapes, ScenePoses
from neony_ros.ros import topics as ifc
from neony_ros.ros.counting import CountedNode
from neony_ros.ros.parameters import declare_config, declare_own
from neony_ros.ros.process import end_process, run_node
from neony_ros.ros.scene_wire import SceneWire
from neony_ros.ros.wire import (
    ClockWire,
    DiagnosticStatusWire,
    JointStateWire,
    OdometryWire,
    scalar_bytes,
)

#: Trajectories waiting behind the running one; more are rejected.
QUEUE_LIMIT = 100
#: Command ids remembered (with their results) so that a resent trajectory runs only once.
KNOWN_IDS = 1000
#: Physics steps run per executor callback before other callbacks get a turn.
SLICE_STEPS = 1000
#: Highest ball centre the dowel supports (m).
OBJECT_MAX_HEIGHT_M = 0.6


@dataclasses.dataclass
class _Run:
    """Bookkeeping of the motion the Robot is executing (the physics state is the Robot's)."""

    n_steps: int
    start_wall: float
    command_id: str
    start_ns: int
    start_xy: tuple
    done: int = 0


def trajectory_arrays(msg) -> tuple[list, np.ndarray, np.ndarray]:
    """Turn a JointTrajectory into (names, times, positions), refusing ragged points."""
    names = list(msg.joint_names)
    if len(msg.points) == 0:
        raise ValueError('A trajectory needs at least one point.')
    for i, p in enumerate(msg.points):
        if len(p.positions) != len(names):
            raise ValueError(f'Trajectory point {i} has {len(p.positions)} positions for '
                             f'{len(names)} joint names.')
    # Whole nanoseconds / 1e9 is the double nearest to the duration the sender meant (0.6, not
    # 0 + 600000000 * 1e-9 = 0.6000000000000001), so a node motion equals Robot.execute's.
    times = np.array([(p.time_from_start.sec * 1_000_000_000 + p.time_from_start.nanosec) / 1e9
                      for p in msg.points])
    positions = np.array([list(p.positions) for p in msg.points], dtype=float)
    return names, times, positions.reshape(len(msg.points), len(names))


class SimNode(CountedNode):
    """Owns one :class:`Robot`; runs commanded motions and publishes the simulated world."""

    def __init__(self, **node_kwargs):
        super().__init__('sim', **node_kwargs)
        own = declare_own(self, 'sim')
        self.config = declare_config(self, SimConfig, self._reconfigure, extra=tuple(own))
        c = self.config
        path = own['model'] or None
        try:
            self.robot = rb.Robot(path, timestep_s=c.timestep_s, mature=c.mature,
                                  fall_height_m=c.fall_height_m, fall_tilt_rad=c.fall_tilt_rad)
        except ValueError as exc:
            raise UsageError(str(exc)) from exc
        self.dt_ns = round(c.timestep_s * 1e9)
        if abs(self.dt_ns * 1e-9 - c.timestep_s) > 1e-15:
            raise UsageError(f"parameter 'timestep_s' is {c.timestep_s!r}, not a whole number "
                              'of nanoseconds.')
        period = 1.0 / (c.state_rate_hz * c.timestep_s)
        self.steps_per_state = round(period)
        if self.steps_per_state < 1 or abs(period - self.steps_per_state) > 1e-6:
            raise UsageError(
                f"parameter 'state_rate_hz' is {c.state_rate_hz!r}: 1/(state_rate_hz * "
                f'timestep_s) = {period:g} is not a whole number of physics steps.')
        self.rng = np.random.default_rng(c.seed)
        torso = self.robot.torso_position()
        self.robot.place_object(torso[0] + c.object_distance_m, torso[1], c.object_height_m)
        self.steps = 0  # sim time in whole physics steps: the source of every stamp
        self.run: _Run | None = None
        self.queue: deque = deque()
        self.rejected: list[str] = []  # every rejection sentence, for tests and diagnostics
        self.motions_done = 0
        self._known: OrderedDict = OrderedDict()  # command id -> its result (None: pending)
        self._pub = {t.name: ifc.advertise(self, t) for t in (
            ifc.CLOCK, ifc.JOINT_STATES, ifc.ODOM, ifc.TOUCH, ifc.FALLEN, ifc.OBJECT_POSE,
            ifc.OBJECT_DISTANCE, ifc.REAL_TIME_FACTOR, ifc.JOINT_TARGETS,
            *ifc.MOTION_RESULTS.values())}
        self._scene = None  # /neony/scene: the shapes' wire and poses, its period in steps
        if c.scene_rate_hz > 0:
            shapes = scene_shapes(self.robot.model)
            self._scene = SceneWire(shapes, WORLD_FRAME)
            self._scene_poses_of = ScenePoses(shapes)
            self._scene_poses = np.empty((len(shapes), 7))
            # a whole number of steps, rounded up: at most scene_rate_hz
            self.steps_per_scene = max(1, math.ceil(1.0 / (c.scene_rate_hz * c.timestep_s)
                                                    - 1e-9))
            self._scene_bytes, self._scene_step = b'', 0
            self._pub[ifc.SCENE.name] = ifc.advertise(self, ifc.SCENE)
        # /clock and /joint_states go out as CDR bytes (see neony_ros/ros/wire.py); the last
        # ones are kept for the idle republishing.
        self._joint_state_wire = JointStateWire(self.robot.joint_names)
        self._clock_wire = ClockWire()
        self._joint_state_bytes = self._clock_bytes = b''
        self._held: list | None = None  # a slice's state samples: (publisher, CDR bytes)
        self._clock_wall = -math.inf  # steady time of the last /clock of a motion's sample
        self._targets_wire = JointStateWire(self.robot.joint_names, arrays=1)
        self._odom_wire = OdometryWire(WORLD_FRAME, rb.TORSO_BODY)
        self._odom_bytes = b''
        self._result_wire = DiagnosticStatusWire()
        # Placements first: one that arrives with a trajectory moves the ball before the motion's
        # first slice runs (in the trajectory's callback).
        ifc.subscribe(self, ifc.OBJECT_PLACE, self._on_place)
        ifc.subscribe(self, ifc.JOINT_TRAJECTORY, self._on_trajectory)
        self.create_service(ifc.SIM_RESET.type, ifc.SIM_RESET.name, self._on_reset)
        self.create_service(ifc.SIM_STEP.type, ifc.SIM_STEP.name, self._on_step)
        self._steady = Clock(clock_type=ClockType.STEADY_TIME)
        self._viewer = None
        if c.mode == 'lockstep':
            self._pump = self.create_guard_condition(self._on_pump)
            if c.idle_rate_hz > 0:
                self._idle_timer = self.create_timer(1.0 / c.idle_rate_hz, self._on_idle,
                                                     clock=self._steady)
        else:
            self._rt_last = (time.monotonic(), self.steps)
            self._timer = self.create_timer(self._tick_period(), self._on_tick,
                                            clock=self._steady)
            if c.viewer:
                self._open_viewer()
        self._publish_object()
        self._publish_state(final=True, touched=self.robot.hand_touches_object(),
                            fell=self.robot.fallen())
        self._publish_targets()
        self.get_logger().info(
            f'ready: mode={c.mode} timestep={c.timestep_s:g} s state_rate={c.state_rate_hz:g} '
            f'Hz mature={c.mature} object at {c.object_distance_m:g} m')

    # ---------------------------------------------------------------- set-up
    def _tick_period(self) -> float:
        return self.steps_per_state * self.config.timestep_s / self.config.real_time_factor

    def _open_viewer(self) -> None:
        try:
            import mujoco.viewer
            self._viewer = mujoco.viewer.launch_passive(self.robot.model, self.robot.data)
        except Exception as exc:  # no display, no GL: watching is optional
            self.get_logger().warning(f'no MuJoCo viewer: {exc}')

    def _reconfigure(self, config: SimConfig) -> None:
        old, self.config = self.config, config
        self.robot.fall_height_m = config.fall_height_m
        self.robot.fall_tilt_rad = config.fall_tilt_rad
        if config.mature != old.mature:
            self.robot.mature = config.mature
            self.get_logger().info(
                f"mature={config.mature}: maturity tie {'released' if config.mature else 'on'} "
                f'at t={self._now_s():.3f} s')
        if config.real_time_factor != old.real_time_factor and config.mode == 'realtime':
            self.destroy_timer(self._timer)
            self._timer = self.create_timer(self._tick_period(), self._on_tick,
                                            clock=self._steady)

    # -------------------------------------------------------------- commands
    def _reject(self, what: str, why: str) -> str:
        sentence = f'rejected {what}: {why}'
        self.rejected.append(sentence)
        self.get_logger().error(sentence)
        return sentence

    def _on_trajectory(self, msg) -> None:
        command_id = msg.header.frame_id
        if command_id and command_id in self._known:  # a resend: run each id once
            if self._known[command_id] is not None:
                self._pub[ifc.motion_result_topic(command_id).name].publish(
                    self._known[command_id])
            return
        what = f'a {ifc.JOINT_TRAJECTORY.name} message' + (f' ({command_id})' if command_id
                                                          else '')
        why = None
        try:
            names, times, positions = trajectory_arrays(msg)
            # The Robot's validator (its sentences); arming waits until the motion's turn.
            self.robot.check_trajectory(names, times, positions)
        except ValueError as exc:
            why = str(exc)
        if why is None and len(self.queue) >= QUEUE_LIMIT:
            why = f'{QUEUE_LIMIT} trajectories are already queued.'
        if why is not None:
            self._publish_result(command_id, 'rejected', self._reject(what, why))
            return
        self.queue.append((names, times, positions, command_id))
        if command_id:
            self._known[command_id] = None
        if self.run is None:
            self._start_next()
            if self.config.mode == 'lockstep':
                self._on_pump()  # the first slice now: a wake-up less per motion

    def _start_next(self) -> None:
        names, times, positions, command_id = self.queue.popleft()
        duration = self.robot.start_motion(names, times, positions)
        x, y, _ = self.robot.torso_position().tolist()
        self.run = _Run(n_steps=max(1, int(round(duration / self.robot.timestep_s))),
                        start_wall=time.perf_counter(), command_id=command_id,
                        start_ns=self.steps * self.dt_ns, start_xy=(x, y))

    def _on_place(self, msg: PointStamped) -> None:
        p = msg.point
        what = f'a {ifc.OBJECT_PLACE.name} message'
        if msg.header.frame_id not in ('', WORLD_FRAME):
            self._reject(what, f"frame {msg.header.frame_id!r} is not '{WORLD_FRAME}'.")
            return
        if not all(math.isfinite(v) for v in (p.x, p.y, p.z)):
            self._reject(what, 'the object position must be finite numbers of metres.')
            return
        if not 0.0 < p.z <= OBJECT_MAX_HEIGHT_M:
            self._reject(what, f'the ball height {p.z:g} m is outside (0, '
                               f'{OBJECT_MAX_HEIGHT_M:g}] m.')
            return
        self.robot.place_object(p.x, p.y, p.z)
        self._publish_object()

    def _on_reset(self, request, response):
        ids = ([self.run.command_id] if self.run is not None else []) + [
            q[3] for q in self.queue]
        cancelled = len(ids)
        self.run = None
        self.queue.clear()
        noise = math.radians(self.config.reset_noise_deg)
        self.robot.reset(noise_rad=noise, rng=self.rng if noise > 0 else None)
        self._publish_state(final=True, touched=self.robot.hand_touches_object(),
                            fell=self.robot.fallen())
        self._publish_targets()
        for command_id in ids:
            self._publish_result(command_id, 'cancelled',
                                 f'cancelled by {ifc.SIM_RESET.name} at t={self._now_s():.3f} s.')
        response.success = True
        response.message = (f'robot reset to the stand pose at t={self._now_s():.3f} s'
                            + (f'; {cancelled} motion(s) cancelled.' if cancelled else '.'))
        if cancelled:
            self.get_logger().warning(response.message)
        return response

    def _on_step(self, request, response):
        if self.run is not None:
            response.success = False
            response.message = 'a motion is running: /sim/step is refused until it ends.'
            self.get_logger().error(response.message)
            return response
        r = self.robot
        touched, fell = r.hand_touches_object(), r.fallen()
        for _ in range(self.steps_per_state):
            r.step(1)
            touched = touched or r.hand_touches_object()
            fell = fell or r.fallen()
        self.steps += self.steps_per_state
        self._publish_state(final=True, touched=touched, fell=fell)
        response.success = True
        response.message = f'stepped to t={self._now_s():.3f} s'
        return response

    # --------------------------------------------------------------- physics
    def _on_pump(self) -> None:
        """Run one slice of the current motion (lockstep); re-arm while work remains."""
        budget = SLICE_STEPS
        self._held = None if self.config.odom_every_sample else []
        try:
            while self.run is not None and budget > 0:
                budget -= self._advance_run(budget)
        finally:
            self._send_held()
            self._held = None
        if self.run is not None:
            self._pump.trigger()

    def _on_tick(self) -> None:
        """Run one control period in real time: the motion if any, else hold the targets."""
        if self.run is not None:
            self._advance_run(self.steps_per_state)
        else:
            self.robot.step(self.steps_per_state)
            self.steps += self.steps_per_state
            self._publish_state(final=False)
            if self._scene is not None and self.steps - self._scene_step >= self.steps_per_scene:
                self._publish_scene(hold=False)
        now = time.monotonic()
        wall0, steps0 = self._rt_last
        if now - wall0 >= 1.0:
            rtf = (self.steps - steps0) * self.config.timestep_s / (now - wall0)
            self._pub[ifc.REAL_TIME_FACTOR.name].publish(Float64(data=rtf))
            self._rt_last = (now, self.steps)
        if self._viewer is not None and self._viewer.is_running():
            self._viewer.sync()

    def _advance_run(self, budget: int) -> int:
        """Step the running motion up to the next state sample (at most ``budget`` steps).

        Returns the number of steps taken; publishes the state sample, or the final state and
        the next queued motion when the motion ends.
        """
        run = self.run
        to_sample = self.steps_per_state - run.done % self.steps_per_state
        if self._scene is not None:  # scene samples on whole multiples of its period
            to_sample = min(to_sample, self.steps_per_scene - self.steps % self.steps_per_scene)
        n = self.robot.advance_steps(min(budget, to_sample, run.n_steps - run.done))
        run.done += n
        self.steps += n
        if run.done >= run.n_steps:
            self._send_held()  # the samples before the final state, which goes out at once
            self._finish_run()
            return n
        if run.done % self.steps_per_state == 0:
            self._publish_state(final=False)
        if self._scene is not None and self.steps % self.steps_per_scene == 0:
            self._publish_scene(hold=True)
        return n

    def _send_held(self) -> None:
        """Send the state samples held back in this slice so far, in order."""
        if self._held:
            for pub, data in self._held:
                pub.publish(data)
            self._held.clear()

    def _send(self, name: str, data: bytes, hold: bool) -> None:
        """Publish CDR bytes, or hold a sample until the slice ends while a slice runs."""
        if hold and self._held is not None:
            self._held.append((self._pub[name], data))
        else:
            self._pub[name].publish(data)

    def _finish_run(self) -> None:
        run, result = self.run, self.robot.motion_result
        self.run = None
        self.motions_done += 1
        self._publish_state(final=True, touched=result.touched, fell=result.fell)
        self._publish_targets()
        self._publish_result(run.command_id, 'done', 'motion done.', run=run, result=result)
        wall = time.perf_counter() - run.start_wall
        sim = run.n_steps * self.config.timestep_s
        self._pub[ifc.REAL_TIME_FACTOR.name].publish(Float64(data=sim / max(wall, 1e-9)))
        if self.queue:
            self._start_next()

    # ------------------------------------------------------------ publishing
    def _now_s(self) -> float:
        return self.steps * self.dt_ns * 1e-9

    def _stamp(self) -> Time:
        ns = self.steps * self.dt_ns
        return Time(sec=ns // 1_000_000_000, nanosec=ns % 1_000_000_000)

    def _on_idle(self) -> None:
        """Lockstep, idle: republish the held clock, joint state and odometry (same stamps)."""
        if self.run is not None or self.queue:
            return
        self._pub[ifc.CLOCK.name].publish(self._clock_bytes)
        self._pub[ifc.ODOM.name].publish(self._odom_bytes)
        self._pub[ifc.JOINT_STATES.name].publish(self._joint_state_bytes)
        if self._scene is not None and self._scene_bytes:
            self._pub[ifc.SCENE.name].publish(self._scene_bytes)
        elif self._scene is not None:  # none made while nobody listened: now, if one does
            self._publish_scene(hold=False)

    def _publish_scene(self, hold: bool) -> None:
        """Publish the scene's markers at the poses MuJoCo computed, stamped with sim time.

        Only while someone subscribes (a viewer, the recorder): a scene costs about a tenth of
        the lockstep physics speed at 10 Hz of sim time, for nobody otherwise.
        """
        if self._scene is None:
            return
        if self._pub[ifc.SCENE.name].get_subscription_count() == 0:
            self._scene_bytes = b''  # nobody to draw it for (a viewer or a recorder may come)
            return
        sec, nanosec = divmod(self.steps * self.dt_ns, 1_000_000_000)
        poses = self._scene_poses_of(self.robot.data, self._scene_poses)
        self._scene_bytes = self._scene.encode(sec, nanosec, poses)
        self._scene_step = self.steps
        self._send(ifc.SCENE.name, self._scene_bytes, hold=hold)

    def _publish_targets(self) -> None:
        """Publish the joint targets in force (latched), stamped with the sim time now."""
        sec, nanosec = divmod(self.steps * self.dt_ns, 1_000_000_000)
        self._pub[ifc.JOINT_TARGETS.name].publish(self._targets_wire.encode(
            sec, nanosec, np.fromiter(self.robot.targets().values(), float)))

    def _publish_result(self, command_id: str, status: str, sentence: str, run=None,
                        result=None) -> None:
        """Publish the result of one trajectory message (see ``interfaces.MOTION_RESULT``)."""
        level = ord({'done': DiagnosticStatus.OK, 'cancelled': DiagnosticStatus.WARN,
                     'rejected': DiagnosticStatus.ERROR}[status])
        r = self.robot
        values = {'status': status}
        if run is not None:
            end_x, end_y, end_z = r.torso_position().tolist()
            qw, qx, qy, qz = r.torso_quaternion().tolist()
            obj = r.object_position().tolist()
            values.update({
                'touched': str(bool(result.touched)).lower(),
                'fell': str(bool(result.fell)).lower(),
                'advance_m': repr(float(result.moved_m)),
                'start_x_m': repr(run.start_xy[0]), 'start_y_m': repr(run.start_xy[1]),
                'end_x_m': repr(end_x), 'end_y_m': repr(end_y), 'end_z_m': repr(end_z),
                'end_qw': repr(qw), 'end_qx': repr(qx), 'end_qy': repr(qy), 'end_qz': repr(qz),
                'end_yaw_rad': repr(math.atan2(2.0 * (qw * qz + qx * qy),
                                               1.0 - 2.0 * (qy * qy + qz * qz))),
                'object_x_m': repr(obj[0]), 'object_y_m': repr(obj[1]),
                'object_z_m': repr(obj[2]), 'object_distance_m': repr(r.object_distance_m()),
                'start_stamp_ns': str(run.start_ns),
                'end_stamp_ns': str(self.steps * self.dt_ns)})
            values.update(zip(names.MOTION_RESULT_TARGET_KEYS,
                              map(repr, r.targets().values()), strict=True))
        msg = self._result_wire.encode(level, command_id, sentence, 'sim', values)
        if command_id:
            self._known[command_id] = msg
            while len(self._known) > KNOWN_IDS:
                self._known.popitem(last=False)
        self._pub[ifc.motion_result_topic(command_id).name].publish(msg)

    def _publish_state(self, final: bool, touched: bool = False, fell: bool = False) -> None:
        """Publish one state sample; a final one adds touch, fallen and distance first."""
        ns = self.steps * self.dt_ns
        sec, nanosec = divmod(ns, 1_000_000_000)
        r = self.robot
        if final or self._clock_due():
            self._clock_bytes = self._clock_wire.encode(sec, nanosec)
            self._send(ifc.CLOCK.name, self._clock_bytes, hold=not final)
        if final:
            self._pub[ifc.TOUCH.name].publish(scalar_bytes('?', bool(touched)))
            self._pub[ifc.FALLEN.name].publish(scalar_bytes('?', bool(fell)))
            self._pub[ifc.OBJECT_DISTANCE.name].publish(scalar_bytes('d', r.object_distance_m()))
        if final or self.config.odom_every_sample or self.config.mode == 'realtime':
            self._publish_odom(sec, nanosec)
        self._joint_state_bytes = self._joint_state_wire.encode(
            sec, nanosec, r.joint_positions(), r.joint_velocities(), r.joint_efforts())
        self._send(ifc.JOINT_STATES.name, self._joint_state_bytes, hold=not final)
        if final:
            self._publish_scene(hold=False)

    def _clock_due(self) -> bool:
        """Whether a motion's state sample also goes out on /clock (see clock_max_rate_hz)."""
        c = self.config
        if c.mode == 'realtime' or c.clock_max_rate_hz <= 0:
            return True
        now = time.monotonic()
        if now - self._clock_wall < 1.0 / c.clock_max_rate_hz:
            return False
        self._clock_wall = now
        return True

    def _publish_odom(self, sec: int, nanosec: int) -> None:
        r = self.robot
        self._odom_bytes = self._odom_wire.encode(
            sec, nanosec, r.torso_position(), r.torso_quaternion(), r.torso_linear_velocity(),
            r.torso_angular_velocity())
        self._pub[ifc.ODOM.name].publish(self._odom_bytes)

    def _publish_object(self) -> None:
        r = self.robot
        x, y, z = r.object_position().tolist()
        pose = PointStamped()
        pose.header.stamp = self._stamp()
        pose.header.frame_id = WORLD_FRAME
        pose.point.x, pose.point.y, pose.point.z = x, y, z
        self._pub[ifc.OBJECT_POSE.name].publish(pose)
        self._pub[ifc.OBJECT_DISTANCE.name].publish(Float64(data=r.object_distance_m()))

    def destroy_node(self):
        if self._viewer is not None:
            self._viewer.close()
        return super().destroy_node()


def main(args=None):
    """Console script ``sim_node``."""
    end_process(run_node(SimNode, args))


if __name__ == '__main__':
    main()
