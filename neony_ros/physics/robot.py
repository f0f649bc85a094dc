"""MuJoCo wrapper for the simulated infant humanoid (no ROS here).

The sim node owns one :class:`Robot`. Everything it needs is behind named
accessors so the node never touches raw ``qpos`` indices, and every motion is
executed in lockstep: physics advances only while a commanded trajectory runs,
so sim time depends on the commands alone.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
import dataclasses
import math
from pathlib import Path
import time

import mujoco
import numpy as np

from neony_ros.joints import ARM_JOINT_NAMES, LEG_JOINT_NAMES

#: The model shipped with the package.
DEFAULT_MODEL_PATH: Path = Path(__file__).parent / 'models' / 'neony.xml'

# Joint orders are defined once, in neony_ros.joints (re-exported here for the wrapper's users).

#: Torso height (m) below which the robot counts as fallen; standing is about 0.35 m.
DEFAULT_FALL_HEIGHT_M: float = 0.25
#: Torso tilt (rad) above which the robot counts as fallen (about 40 deg; walking stays < 15).
DEFAULT_FALL_TILT_RAD: float = 0.7

TORSO_BODY = 'torso'
OBJECT_BODY = 'object'
OBJECT_GEOM = 'object_ball'
HAND_GEOMS: tuple[str, ...] = ('left_hand', 'right_hand')
MATURITY_TIE = 'maturity_tie'
STAND_KEYFRAME = 'stand'
OBJECT_TOUCH_SENSOR = 'object_touch'


def arm_length_m(model: mujoco.MjModel, hand_geom: str = HAND_GEOMS[0]) -> float:
    """Return the shoulder-to-hand-tip length of an arm (m), read from the model.

    The links from the shoulder (the arm's body below the torso) to the hand, plus the hand's
    radius (0.08 + 0.07 + 0.015 = 0.165 m in neony.xml): what the infant study's distances
    are scaled by. The one place this length is computed.
    """
    hand = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_GEOM, hand_geom)
    torso = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_BODY, TORSO_BODY)
    if hand < 0 or torso < 0:
        raise ValueError(f'The model has no geom {hand_geom!r} or no body {TORSO_BODY!r}.')
    length = float(np.linalg.norm(model.geom_pos[hand])) + float(model.geom_size[hand][0])
    body = int(model.geom_bodyid[hand])
    while int(model.body_parentid[body]) != torso:
        if body == 0:
            raise ValueError(f'The geom {hand_geom!r} is not on a limb of {TORSO_BODY!r}.')
        length += float(np.linalg.norm(model.body_pos[body]))
        body = int(model.body_parentid[body])
    return length


@dataclasses.dataclass(frozen=True)
class MotionResult:
    """Outcome of one executed motion: what the walking and reaching modules reward."""

    #: True when the robot was fallen at any physics step of the motion.
    fell: bool
    #: Forward (x) progress of the torso from the start to the end of the motion, metres.
    moved_m: float
    #: True when a hand touched the object at any physics step of the motion.
    touched: bool
    #: Sim time the motion took, seconds (an exact number of physics steps).
    duration_s: float


class Robot:
    """The infant humanoid in MuJoCo: named state, position targets and lockstep motions.

    Names are resolved to ids once here, so a typo in a joint name fails at
    start-up with one clear sentence instead of misbehaving mid-experiment.
    """

    def __init__(
        self,
        model_path: str | Path | None = None,
        *,
        timestep_s: float | None = None,
        mature: bool = True,
        fall_height_m: float = DEFAULT_FALL_HEIGHT_M,
        fall_tilt_rad: float = DEFAULT_FALL_TILT_RAD,
    ) -> None:
        """Load the model, resolve names and put the robot in the ``stand`` keyframe."""
        path = Path(model_path) if model_path is not None else DEFAULT_MODEL_PATH
        if not path.is_file():
            raise ValueError(f'MuJoCo model file {str(path)!r} does not exist.')
        try:
            self.model = mujoco.MjModel.from_xml_path(str(path))
        except ValueError as exc:  # mujoco reports XML errors as ValueError
            why = ' '.join(str(exc).split())  # MuJoCo's XML errors span lines: one
            raise ValueError(f'MuJoCo could not load {str(path)!r}: {why}') from exc
        if timestep_s is not None:
            if not (timestep_s > 0 and math.isfinite(timestep_s)):
                raise ValueError('The physics timestep must be a positive number of seconds.')
            self.model.opt.timestep = timestep_s
        self.data = mujoco.MjData(self.model)
        self.fall_height_m = float(fall_height_m)
        self.fall_tilt_rad = float(fall_tilt_rad)

        self.leg_joint_names: tuple[str, ...] = LEG_JOINT_NAMES
        self.arm_joint_names: tuple[str, ...] = ARM_JOINT_NAMES
        self.joint_names: tuple[str, ...] = LEG_JOINT_NAMES + ARM_JOINT_NAMES
        self._index = {name: i for i, name in enumerate(self.joint_names)}
        joint_ids = [self._id(mujoco.mjtObj.mjOBJ_JOINT, n, 'joint') for n in self.joint_names]
        self._act_ids = np.array(
            [self._id(mujoco.mjtObj.mjOBJ_ACTUATOR, n, 'actuator') for n in self.joint_names]
        )
        ids = self._act_ids
        contiguous = bool(np.all(np.diff(ids) == 1)) if len(ids) > 1 else True
        # In target order the actuators are usually one run of d.ctrl: then the stepping loop
        # writes a slice instead of fancy indexing (the index array for other models).
        self._ctrl_index = slice(ids[0], ids[-1] + 1) if contiguous else ids
        self._qpos_adr = self.model.jnt_qposadr[joint_ids].copy()
        self._qvel_adr = self.model.jnt_dofadr[joint_ids].copy()
        self._lower = self.model.jnt_range[joint_ids, 0].copy()
        self._upper = self.model.jnt_range[joint_ids, 1].copy()
        self.joint_limits_rad: dict[str, tuple[float, float]] = {
            n: (float(lo), float(hi))
            for n, lo, hi in zip(self.joint_names, self._lower, self._upper, strict=True)
        }
        self._torso = self._id(mujoco.mjtObj.mjOBJ_BODY, TORSO_BODY, 'body')
        object_body = self._id(mujoco.mjtObj.mjOBJ_BODY, OBJECT_BODY, 'body')
        self._mocap = int(self.model.body_mocapid[object_body])
        if self._mocap < 0:
            raise ValueError(f'Body {OBJECT_BODY!r} must be a mocap body to be placeable.')
        self._ball = self._id(mujoco.mjtObj.mjOBJ_GEOM, OBJECT_GEOM, 'geom')
        touch = self._id(mujoco.mjtObj.mjOBJ_SENSOR, OBJECT_TOUCH_SENSOR, 'sensor')
        self._touch_adr = int(self.model.sensor_adr[touch])
        self._hands = np.array(
            [self._id(mujoco.mjtObj.mjOBJ_GEOM, n, 'geom') for n in HAND_GEOMS]
        )
        self._tie = self._id(mujoco.mjtObj.mjOBJ_EQUALITY, MATURITY_TIE, 'equality')
        root_joint = int(self.model.body_jntadr[self._torso])
        self._root_qpos = int(self.model.jnt_qposadr[root_joint])
        self._root_qvel = int(self.model.jnt_dofadr[root_joint])

        self._targets = np.zeros(len(self.joint_names))
        self._motion: _Motion | None = None
        self._mature = bool(mature)
        self.reset(STAND_KEYFRAME)

    # ------------------------------------------------------------------ set-up
    def _id(self, kind: mujoco.mjtObj, name: str, what: str) -> int:
        """Resolve a name once, failing with a sentence that says which name is missing."""
        i = mujoco.mj_name2id(self.model, kind, name)
        if i < 0:
            raise ValueError(f'The model has no {what} named {name!r}.')
        return int(i)

    def reset(
        self,
        keyframe: str = STAND_KEYFRAME,
        noise_rad: float = 0.0,
        rng: np.random.Generator | None = None,
    ) -> None:
        """Put the robot back in a keyframe, so every episode starts from the same pose.

        The object stays where it is and sim time keeps running forward (the
        sim clock published on /clock must be monotonic). Targets become the
        keyframe's ``ctrl``. ``noise_rad`` adds a seeded uniform offset in
        [-noise, noise] to every actuated joint angle (not to the targets);
        keep it well under 1 deg (docs/physics.md: 2 deg noise makes the
        gait fall).
        """
        key = mujoco.mj_name2id(self.model, mujoco.mjtObj.mjOBJ_KEY, keyframe)
        if key < 0:
            raise ValueError(f'The model has no keyframe named {keyframe!r}.')
        if not (noise_rad >= 0 and math.isfinite(noise_rad)):
            raise ValueError('The reset noise must be a non-negative number of radians.')
        if noise_rad > 0 and rng is None:
            raise ValueError('Reset noise needs a seeded numpy Generator (rng).')
        d, m = self.data, self.model
        d.qpos[:] = m.key_qpos[key]
        d.qvel[:] = 0.0
        d.act[:] = 0.0
        d.qacc_warmstart[:] = 0.0
        d.qacc[:] = 0.0
        d.qfrc_applied[:] = 0.0
        d.xfrc_applied[:] = 0.0
        if noise_rad > 0:
            pose = d.qpos[self._qpos_adr]
            pose += rng.uniform(-noise_rad, noise_rad, size=pose.shape)
            d.qpos[self._qpos_adr] = np.clip(pose, self._lower, self._upper)
        # Targets are the keyframe's commanded posture (e.g. P6 exactly), not the settled
        # angles, so the first motion interpolates from the posture the gait assumes.
        self._targets = m.key_ctrl[key][self._act_ids].copy()
        d.ctrl[self._act_ids] = self._targets
        self._motion = None
        mujoco.mj_forward(m, d)
        self._apply_maturity()

    # -------------------------------------------------------------- maturity
    @property
    def mature(self) -> bool:
        """Whether walking can work: an immature robot is softly tied to where it stands."""
        return self._mature

    @mature.setter
    def mature(self, value: bool) -> None:
        """Apply or release the maturity tie physically ("walking onset")."""
        self._mature = bool(value)
        self._apply_maturity()

    def _apply_maturity(self) -> None:
        """Anchor the soft weld at the current torso pose, or switch it off when mature.

        Anchoring at the current pose (not the model origin) means switching
        maturity never yanks the robot; the weld is soft so the arms and legs
        still move, but the torso cannot travel or topple.
        """
        if self._mature:
            self.data.eq_active[self._tie] = 0
        else:
            eq = self.model.eq_data[self._tie]
            eq[0:3] = 0.0  # anchor at the torso origin
            eq[3:6] = self.data.xpos[self._torso]
            eq[6:10] = self.data.xquat[self._torso]
            self.data.eq_active[self._tie] = 1
        mujoco.mj_forward(self.model, self.data)

    # --------------------------------------------------------------- targets
    @property
    def timestep_s(self) -> float:
        """Physics timestep; every motion lasts a whole number of these."""
        return float(self.model.opt.timestep)

    @property
    def time_s(self) -> float:
        """Sim time (data.time), the stamp of every published state."""
        return float(self.data.time)

    def _check_names(self, names: Sequence[str]) -> np.ndarray:
        """Map joint names to indices, refusing unknown or repeated names."""
        if len(names) == 0:
            raise ValueError('A command must name at least one joint.')
        unknown = [n for n in names if n not in self._index]
        if unknown:
            raise ValueError(
                f'Unknown joint name(s) {unknown}; actuated joints are {list(self.joint_names)}.'
            )
        if len(set(names)) != len(names):
            raise ValueError(f'Joint names must not repeat: {list(names)}.')
        return np.array([self._index[n] for n in names], dtype=int)

    def _check_positions(self, idx: np.ndarray, names: Sequence[str], pos: np.ndarray) -> None:
        """Refuse NaN/inf and targets outside the joint ranges instead of clipping silently."""
        if not np.all(np.isfinite(pos)):
            raise ValueError('Joint targets must be finite numbers (no NaN or inf).')
        lo, hi = self._lower[idx], self._upper[idx]
        rows = pos.reshape(-1, len(idx))
        bad = np.argwhere((rows < lo - 1e-9) | (rows > hi + 1e-9))
        if bad.size:
            i, j = (int(k) for k in bad[0])
            value = float(rows[i, j])
            raise ValueError(
                f'Target {value:.4f} rad for {names[j]!r} is outside its range '
                f'[{lo[j]:.4f}, {hi[j]:.4f}] rad.'
            )

    def set_targets(self, targets: Mapping[str, float]) -> None:
        """Set position targets that the actuators hold until changed (cancels any motion)."""
        names = list(targets)
        idx = self._check_names(names)
        values = np.array([float(targets[n]) for n in names])
        self._check_positions(idx, names, values)
        self._motion = None
        self._targets[idx] = values
        self.data.ctrl[self._act_ids] = self._targets

    def targets(self) -> dict[str, float]:
        """Return the position targets in force, by joint name."""
        return {n: float(v) for n, v in zip(self.joint_names, self._targets, strict=True)}

    # ---------------------------------------------------------------- motion
    def check_trajectory(
        self,
        joint_names: Sequence[str],
        times_s: Sequence[float],
        positions: np.ndarray,
    ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Validate a trajectory without touching the robot; return (indices, times, rows).

        Raises ValueError with one sentence for unknown or repeated names, no points, times
        that are not positive and strictly increasing, NaN/inf, a shape mismatch or targets
        outside the joint ranges.
        """
        names = list(joint_names)
        idx = self._check_names(names)
        times = np.asarray(times_s, dtype=float).reshape(-1)
        if times.size == 0:
            raise ValueError('A trajectory needs at least one point.')
        if not np.all(np.isfinite(times)):
            raise ValueError('Trajectory times must be finite numbers (no NaN or inf).')
        if times[0] <= 0:
            raise ValueError('Trajectory times must be positive (the first point is after now).')
        if np.any(np.diff(times) <= 0):
            raise ValueError('Trajectory times must be strictly increasing.')
        pos = np.asarray(positions, dtype=float)
        if pos.ndim == 1 and times.size == 1:
            pos = pos.reshape(1, -1)
        if pos.shape != (times.size, len(names)):
            raise ValueError(
                f'Trajectory positions have shape {pos.shape}, expected '
                f'({times.size}, {len(names)}) for {times.size} points of {len(names)} joints.'
            )
        self._check_positions(idx, names, pos)
        return idx, times, pos

    def start_motion(
        self,
        joint_names: Sequence[str],
        times_s: Sequence[float],
        positions: np.ndarray,
    ) -> float:
        """Validate a trajectory and arm it (replacing any motion); physics runs in advance.

        Targets are interpolated linearly from those in force now to point 0
        over ``[0, times_s[0]]``, then between points. Joints not named keep
        their targets. Returns the motion duration (the last time), which is
        rounded to a whole number of physics steps when executed.
        """
        idx, times, pos = self.check_trajectory(joint_names, times_s, positions)
        steps = max(1, int(round(times[-1] / self.timestep_s)))
        self._motion = _Motion(
            idx=idx,
            times=np.concatenate([[0.0], times]),
            points=np.vstack([self._targets[idx], pos]),
            n_steps=steps,
            start_x=self.forward_position_m(),
            fell=self.fallen(),
            touched=self.hand_touches_object(),
        )
        return float(times[-1])

    @property
    def motion_active(self) -> bool:
        """Whether a started motion still has physics steps to run."""
        return self._motion is not None and self._motion.done < self._motion.n_steps

    @property
    def motion_remaining_s(self) -> float:
        """Sim time left in the current motion (0 when none is active)."""
        if not self.motion_active:
            return 0.0
        return (self._motion.n_steps - self._motion.done) * self.timestep_s

    def advance(self, duration_s: float) -> None:
        """Run the active motion for ``duration_s`` (whole steps), stopping at its end.

        Chunking lets the sim node publish state during a long motion while
        keeping the total number of steps, and so the result, identical.
        """
        self.advance_steps(self._steps_for(duration_s))

    def _steps_for(self, duration_s: float) -> int:
        """Convert a duration to a whole number of physics steps."""
        if not (duration_s >= 0 and math.isfinite(duration_s)):
            raise ValueError('A duration must be a non-negative number of seconds.')
        return int(round(duration_s / self.timestep_s))

    def advance_steps(self, n: int) -> int:
        """Step the active motion ``n`` physics steps (fewer at its end); return steps taken.

        The targets of the whole slice are interpolated at once (numpy), and whether the
        robot fell or a hand touched the ball is watched at every step with a cheap test
        that the exact accessors confirm: per step this costs little more than mj_step.
        """
        motion = self._motion
        if motion is None:
            return 0
        n = min(int(n), motion.n_steps - motion.done)
        if n <= 0:
            return 0
        if motion.table is None:  # every step's targets, interpolated once for the motion
            motion.table = motion.rows(1, motion.n_steps, self.timestep_s, self._targets)
        rows = motion.table[motion.done:motion.done + n]
        m, d = self.model, self.data
        ctrl, act = d.ctrl, self._ctrl_index
        xpos, xmat, torso = d.xpos, d.xmat, self._torso
        sensordata, touch = d.sensordata, self._touch_adr
        low, upright = self.fall_height_m, math.cos(self.fall_tilt_rad)
        fell, touched = motion.fell, motion.touched
        for row in rows:
            ctrl[act] = row
            mujoco.mj_step(m, d)
            if not touched and sensordata[touch] > 0.0:
                touched = self.hand_touches_object()
            if not fell and (xpos[torso, 2] < low or xmat[torso, 8] < upright + 1e-9):
                fell = self.fallen()
        motion.fell, motion.touched = fell, touched
        motion.done += n
        self._targets[:] = rows[-1]
        return n

    @property
    def motion_result(self) -> MotionResult | None:
        """What the current (or just finished) motion did so far; None without a motion."""
        motion = self._motion
        if motion is None:
            return None
        return MotionResult(fell=motion.fell, moved_m=self.forward_position_m() - motion.start_x,
                            touched=motion.touched, duration_s=motion.done * self.timestep_s)

    def execute(
        self,
        joint_names: Sequence[str],
        times_s: Sequence[float],
        positions: np.ndarray,
    ) -> MotionResult:
        """Run a whole trajectory and report fall, forward progress and touch over it."""
        self.start_motion(joint_names, times_s, positions)
        self.advance_steps(self._motion.n_steps)
        return self.motion_result

    def step(self, n: int = 1) -> None:
        """Step physics ``n`` times holding the current targets (cancels any motion)."""
        if n < 0:
            raise ValueError('The number of steps must not be negative.')
        self._motion = None
        self.data.ctrl[self._act_ids] = self._targets
        for _ in range(int(n)):
            mujoco.mj_step(self.model, self.data)

    # ------------------------------------------------------------- accessors
    def joint_positions(self) -> np.ndarray:
        """Return actuated joint angles (rad) in joint_names order."""
        return self.data.qpos[self._qpos_adr].copy()

    def joint_velocities(self) -> np.ndarray:
        """Return actuated joint velocities (rad/s) in joint_names order."""
        return self.data.qvel[self._qvel_adr].copy()

    def joint_efforts(self) -> np.ndarray:
        """Return actuator torques (N m) in joint_names order, for JointState.effort."""
        return self.data.actuator_force[self._act_ids].copy()

    def torso_position(self) -> np.ndarray:
        """Return the torso origin in the world frame (m)."""
        return self.data.xpos[self._torso].copy()

    def torso_quaternion(self) -> np.ndarray:
        """Return the torso orientation as a unit quaternion (w, x, y, z)."""
        return self.data.xquat[self._torso].copy()

    def torso_linear_velocity(self) -> np.ndarray:
        """Return the torso linear velocity in the world frame (m/s)."""
        return self.data.qvel[self._root_qvel:self._root_qvel + 3].copy()

    def torso_angular_velocity(self) -> np.ndarray:
        """Return the torso angular velocity in the torso frame (rad/s), as nav_msgs/Odometry."""
        return self.data.qvel[self._root_qvel + 3:self._root_qvel + 6].copy()

    def torso_height_m(self) -> float:
        """Return the torso origin height above the floor (m)."""
        return float(self.data.xpos[self._torso][2])

    def torso_tilt_rad(self) -> float:
        """Return the angle between the torso's z axis and world z (0 = upright)."""
        zz = float(self.data.xmat[self._torso][8])
        return math.acos(max(-1.0, min(1.0, zz)))

    def forward_position_m(self) -> float:
        """Return the torso x coordinate: forward progress is measured along world x."""
        return float(self.data.xpos[self._torso][0])

    def center_of_mass(self) -> np.ndarray:
        """Return the whole robot's centre of mass in the world frame (m)."""
        return self.data.subtree_com[self._torso].copy()

    def hand_touches_object(self) -> bool:
        """Return whether either hand is in contact with the ball (the reach success test)."""
        ncon = self.data.ncon
        if ncon == 0:
            return False
        geoms = self.data.contact.geom[:ncon]
        ball = (geoms == self._ball).any(axis=1)
        hand = np.isin(geoms, self._hands).any(axis=1)
        return bool(np.any(ball & hand))

    def fallen(self) -> bool:
        """Return whether the torso is too low or too tilted: the walking module's -30."""
        return self.torso_height_m() < self.fall_height_m or (
            self.torso_tilt_rad() > self.fall_tilt_rad
        )

    def place_object(self, x: float, y: float, z: float | None = None) -> None:
        """Move the ball (its centre) to (x, y[, z]) in the world; z is kept when omitted."""
        values = (x, y) if z is None else (x, y, z)
        if not all(math.isfinite(float(v)) for v in values):
            raise ValueError('The object position must be finite numbers of metres.')
        pos = self.data.mocap_pos[self._mocap]
        pos[0], pos[1] = float(x), float(y)
        if z is not None:
            pos[2] = float(z)
        mujoco.mj_forward(self.model, self.data)

    def object_position(self) -> np.ndarray:
        """Return the ball centre in the world frame (m)."""
        return self.data.mocap_pos[self._mocap].copy()

    def object_distance_m(self) -> float:
        """Return the horizontal torso-to-ball distance: the decision module's state input."""
        d = self.data.mocap_pos[self._mocap][:2] - self.data.xpos[self._torso][:2]
        return float(np.hypot(d[0], d[1]))

    def arm_length_m(self) -> float:
        """Return the shoulder-to-hand-tip length of the left arm (:func:`arm_length_m`)."""
        return arm_length_m(self.model)

    def motion_table(self) -> np.ndarray:
        """Return the armed motion's target rows, one per physics step (all joints, rad).

        These are exactly the targets :meth:`advance_steps` applies, so a benchmark can step
        the bare physics through the same commands.
        """
        motion = self._motion
        if motion is None:
            raise ValueError('No motion is armed: call start_motion first.')
        if motion.table is None:
            motion.table = motion.rows(1, motion.n_steps, self.timestep_s, self._targets)
        return motion.table.copy()

    def robot_mass_kg(self) -> float:
        """Return the robot's total mass (the object excluded)."""
        return float(self.model.body_subtreemass[self._torso])

    def state_bytes(self) -> bytes:
        """Return qpos, qvel, act and time as bytes, for bit-identical determinism checks."""
        d = self.data
        return b''.join(
            np.ascontiguousarray(a, dtype=np.float64).tobytes()
            for a in (d.qpos, d.qvel, d.act, np.array([d.time]))
        )


@dataclasses.dataclass
class _Motion:
    """An armed trajectory (row 0 of ``points`` = targets at its start, time 0) and its watch."""

    idx: np.ndarray
    times: np.ndarray
    points: np.ndarray
    n_steps: int
    start_x: float
    fell: bool
    touched: bool
    done: int = 0
    table: np.ndarray | None = None

    def rows(self, first: int, last: int, dt: float, base: np.ndarray) -> np.ndarray:
        """Return the full target vectors for motion steps ``first..last`` (1-based).

        Linear interpolation between points at t = k*dt; the last step gets the last point
        exactly, so a motion always ends on its commanded targets.
        """
        ks = np.arange(first, last + 1)
        t = ks * dt
        times, points = self.times, self.points
        seg = np.clip(np.searchsorted(times, t, side='right') - 1, 0, len(times) - 2)
        w = (t - times[seg]) / (times[seg + 1] - times[seg])
        interp = points[seg] + w[:, None] * (points[seg + 1] - points[seg])
        interp[(t >= times[-1]) | (ks == self.n_steps)] = points[-1]
        rows = np.repeat(base[None, :], len(ks), axis=0)
        rows[:, self.idx] = interp
        return rows


def raw_steps_s(steps: int) -> float:
    """Wall time of ``steps`` raw mj_step calls on the robot model walking the gait.

    Nothing but physics: the floor a run's physics steps cost (``bench/end_to_end``'s (a),
    ``make paper``'s breakdown).
    """
    from neony_ros.physics import gait
    robot = Robot()
    joint_names, times, positions = gait.cycle(1)
    robot.start_motion(joint_names, times, positions)
    rows = robot.motion_table()
    m, d = robot.model, robot.data
    done, start = 0, time.perf_counter()
    while done < steps:
        if m.nkey:
            mujoco.mj_resetDataKeyframe(m, d, 0)
        else:
            mujoco.mj_resetData(m, d)
        for row in rows[:steps - done]:
            d.ctrl[:] = row
            mujoco.mj_step(m, d)
        done += min(len(rows), steps - done)
    return time.perf_counter() - start
