"""Physics layer tests: the MuJoCo infant humanoid, its gait, reach, falls and determinism.

Plain pytest, no rclpy. Every claim is checked by running the real physics.
"""

import math

import numpy as np
import pytest

from neony_ros.joints import HIP_PITCH_JOINT_NAMES
from neony_ros.model.reaching import reach_motion, ReachingConfig
from neony_ros.physics import gait
from neony_ros.physics.robot import ARM_JOINT_NAMES, LEG_JOINT_NAMES, Robot

ARMS_ONLY = ReachingConfig(lean_deg=0.0)  # the predefined reach without the lean
CHEST_HEIGHT_M = 0.375


@pytest.fixture(scope='module')
def robot():
    """Share one robot across tests (loading is cheap, but keep the suite small)."""
    return Robot()


@pytest.fixture
def fresh(robot):
    """Give each test the shared robot reset to ``stand``, mature, with its ball out of reach."""
    robot.mature = True
    robot.reset()
    robot.place_object(0.6, 0.0, CHEST_HEIGHT_M)
    return robot


def _place_ahead(robot, distance_m, z=CHEST_HEIGHT_M):
    """Put the ball straight ahead of the torso centre, ``distance_m`` away horizontally."""
    p = robot.torso_position()
    robot.place_object(p[0] + distance_m, p[1], z)


def _run_cycles(robot, order, n_cycles):
    """Walk ``n_cycles`` of ``order`` in 50 ms chunks, as the sim node would, tracking falls."""
    joints, times, positions = gait.cycle(n_cycles, order)
    x0 = robot.forward_position_m()
    robot.start_motion(joints, times, positions)
    fell, max_tilt = robot.fallen(), robot.torso_tilt_rad()
    while robot.motion_active:
        robot.advance(0.05)
        fell = fell or robot.fallen()
        max_tilt = max(max_tilt, robot.torso_tilt_rad())
    return robot.forward_position_m() - x0, fell, max_tilt


# ---------------------------------------------------------------- the model
def test_model_is_a_newborn_sized_humanoid(fresh):
    """The paper used a 3.5 kg newborn-sized robot, 4 joints per leg; the postures must fit."""
    assert fresh.robot_mass_kg() == pytest.approx(3.5, abs=0.2)
    assert fresh.leg_joint_names == LEG_JOINT_NAMES and len(LEG_JOINT_NAMES) == 8
    assert fresh.arm_joint_names == ARM_JOINT_NAMES and len(ARM_JOINT_NAMES) == 6
    assert fresh.joint_names == LEG_JOINT_NAMES + ARM_JOINT_NAMES
    assert all(len(p) == len(LEG_JOINT_NAMES) for p in gait.POSTURES_DEG.values())
    assert fresh.timestep_s == pytest.approx(0.005)
    for name, (lo, hi) in fresh.joint_limits_rad.items():
        assert lo < hi, name
    for name in gait.POSTURES_DEG:  # every reference posture is inside the joint ranges
        for joint, value in gait.posture_targets(name).items():
            lo, hi = fresh.joint_limits_rad[joint]
            assert lo <= value <= hi, (name, joint)


def test_bad_model_path_raises_value_error(tmp_path):
    """A missing or broken model file must fail with one clear sentence, not a traceback."""
    with pytest.raises(ValueError, match='does not exist'):
        Robot(tmp_path / 'missing.xml')
    broken = tmp_path / 'broken.xml'
    broken.write_text('<mujoco><worldbody><body></mujoco>')
    with pytest.raises(ValueError, match='could not load') as info:
        Robot(broken)
    assert '\n' not in str(info.value)  # MuJoCo's multi-line XML error, as one sentence


def test_model_without_required_names_raises_value_error(tmp_path):
    """Names are resolved at start-up, so a model lacking a joint fails loudly there."""
    model = tmp_path / 'tiny.xml'
    model.write_text('<mujoco><worldbody><geom type="plane" size="1 1 1"/></worldbody></mujoco>')
    with pytest.raises(ValueError, match="no joint named 'left_hip_pitch'"):
        Robot(model)


def test_bad_joint_name_raises_value_error(fresh):
    """A typo in a joint or keyframe name must be refused, not ignored."""
    with pytest.raises(ValueError, match='Unknown joint'):
        fresh.set_targets({'left_hip_yaw': 0.1})
    with pytest.raises(ValueError, match='keyframe'):
        fresh.reset('sit')


@pytest.mark.parametrize(
    ('names', 'times', 'positions', 'message'),
    [
        (['left_knee', 'nose'], [0.1], [[0.5, 0.0]], 'Unknown joint'),
        (['left_knee', 'left_knee'], [0.1], [[0.5, 0.5]], 'must not repeat'),
        ([], [0.1], np.zeros((1, 0)), 'at least one joint'),
        (['left_knee'], [], np.zeros((0, 1)), 'at least one point'),
        (['left_knee'], [0.2, 0.2], [[0.5], [0.6]], 'strictly increasing'),
        (['left_knee'], [0.2, 0.1], [[0.5], [0.6]], 'strictly increasing'),
        (['left_knee'], [0.0], [[0.5]], 'positive'),
        (['left_knee'], [-0.1], [[0.5]], 'positive'),
        (['left_knee'], [math.nan], [[0.5]], 'finite'),
        (['left_knee'], [0.1], [[math.nan]], 'finite'),
        (['left_knee'], [0.1], [[math.inf]], 'finite'),
        (['left_knee'], [0.1], [[-0.5]], 'outside its range'),
        (['left_knee'], [0.1], [[5.0]], 'outside its range'),
        (['left_knee', 'left_elbow'], [0.1, 0.2], [[0.5, 0.5], [0.5, -1.0]], "'left_elbow'"),
        (['left_knee', 'right_knee'], [0.1, 0.2], [[0.5, 0.5]], 'shape'),
        (['left_knee'], [0.1, 0.2], [[0.5, 0.5], [0.5, 0.5]], 'shape'),
    ],
)
def test_bad_trajectory_raises_value_error(fresh, names, times, positions, message):
    """Every malformed trajectory is refused before it touches the state."""
    before = fresh.state_bytes(), fresh.targets()
    with pytest.raises(ValueError, match=message):
        fresh.start_motion(names, times, np.asarray(positions, dtype=float))
    assert (fresh.state_bytes(), fresh.targets()) == before
    assert not fresh.motion_active


def test_out_of_range_target_is_refused_not_clipped(fresh):
    """Targets outside the joint range are errors; silent clipping would hide bugs."""
    with pytest.raises(ValueError, match='outside its range'):
        fresh.set_targets({'left_ankle_roll': math.radians(40)})


# ------------------------------------------------------------- standing/time
def test_stands_for_three_seconds_holding_the_keyframe(fresh):
    """The stand keyframe is a settled posture: holding it must not fall or drift."""
    fresh.step(int(round(3.0 / fresh.timestep_s)))
    assert not fresh.fallen()
    assert fresh.torso_height_m() > 0.33
    assert abs(fresh.forward_position_m()) < 0.02


def test_execute_advances_sim_time_by_exactly_the_trajectory_duration(fresh):
    """Lockstep: sim time advances by the commanded duration and nothing else."""
    t0 = fresh.time_s
    names = ['left_shoulder_pitch', 'right_elbow']
    result = fresh.execute(names, [0.237, 0.5], np.radians([[30.0, 40.0], [10.0, 20.0]]))
    assert result.duration_s == pytest.approx(0.5, abs=1e-12)
    assert fresh.time_s - t0 == pytest.approx(0.5, abs=1e-9)
    assert not fresh.motion_active and fresh.motion_remaining_s == 0.0
    assert fresh.targets()['right_elbow'] == pytest.approx(math.radians(20.0))


def test_chunked_advance_equals_one_execute_and_stops_at_motion_end(robot):
    """Publishing during a motion (chunked advance) must not change the physics."""
    joints, times, positions = gait.cycle(1)
    robot.mature = True
    robot.reset()
    robot.execute(joints, times, positions)
    whole = robot.state_bytes()
    robot.reset()
    t0 = robot.time_s
    duration = robot.start_motion(joints, times, positions)
    assert duration == pytest.approx(3.0) and robot.motion_remaining_s == pytest.approx(3.0)
    robot.advance(1.0)
    assert robot.motion_remaining_s == pytest.approx(2.0)
    robot.advance(5.0)  # more than remains: stops at the end of the motion
    assert not robot.motion_active
    assert robot.time_s - t0 == pytest.approx(3.0, abs=1e-9)
    # Same commands from the same pose: identical joint state, chunked or not.
    assert robot.state_bytes()[:-8] == whole[:-8]


def test_unnamed_joints_keep_their_targets(fresh):
    """A trajectory for some joints leaves the others holding their targets."""
    before = fresh.targets()
    fresh.execute(['left_elbow'], [0.1], [[1.0]])
    after = fresh.targets()
    assert after['left_elbow'] == pytest.approx(1.0)
    assert {k: v for k, v in after.items() if k != 'left_elbow'} == {
        k: v for k, v in before.items() if k != 'left_elbow'
    }


# --------------------------------------------------------------- determinism
def test_two_instances_given_the_same_commands_are_bit_identical():
    """Determinism is a feature: same seed and commands give the same bytes."""
    a, b = Robot(), Robot()
    rng_a, rng_b = np.random.default_rng(7), np.random.default_rng(7)
    for r, rng in ((a, rng_a), (b, rng_b)):
        r.reset(noise_rad=math.radians(0.3), rng=rng)
        r.execute(*gait.cycle(1))
        r.set_targets({'left_shoulder_pitch': 0.5})
        r.step(20)
    assert a.state_bytes() == b.state_bytes()
    c = Robot()  # a different seed gives a different start
    c.reset(noise_rad=math.radians(0.3), rng=np.random.default_rng(8))
    c.execute(*gait.cycle(1))
    assert c.state_bytes()[:8 * c.model.nq] != a.state_bytes()[:8 * a.model.nq]


def test_reset_restores_pose_keeps_object_and_keeps_clock_monotonic(fresh):
    """Reset restarts the robot only: the object stays and the clock never rewinds."""
    pose0, torso0 = fresh.joint_positions(), fresh.torso_position()
    fresh.place_object(0.3, 0.1, 0.4)
    fresh.execute(*gait.cycle(1))
    assert np.abs(fresh.torso_position() - torso0).max() > 0.01
    t_before = fresh.time_s
    fresh.reset()
    np.testing.assert_array_equal(fresh.joint_positions(), pose0)
    np.testing.assert_array_equal(fresh.torso_position(), torso0)
    assert np.all(fresh.joint_velocities() == 0.0)
    assert fresh.time_s == t_before
    np.testing.assert_allclose(fresh.object_position(), [0.3, 0.1, 0.4])
    key_ctrl = fresh.model.key('stand').ctrl
    np.testing.assert_array_equal(list(fresh.targets().values()), key_ctrl)
    legs = list(fresh.targets().values())[:8]
    np.testing.assert_allclose(legs, gait.posture_rad('P6'), atol=1e-6)


def test_reset_noise_is_small_and_needs_a_generator(fresh):
    """Reset noise is bounded and only comes from a seeded generator."""
    pose0 = fresh.joint_positions()
    fresh.reset(noise_rad=math.radians(0.5), rng=np.random.default_rng(1))
    delta = fresh.joint_positions() - pose0
    assert 0 < np.abs(delta).max() <= math.radians(0.5)
    with pytest.raises(ValueError, match='Generator'):
        fresh.reset(noise_rad=0.01)


# ---------------------------------------------------------------- the object
def test_object_placement_and_horizontal_distance(fresh):
    """The decision state is the horizontal torso-to-ball distance."""
    fresh.place_object(0.47, 0.0)
    assert fresh.object_position()[2] == pytest.approx(CHEST_HEIGHT_M)
    p = fresh.torso_position()
    fresh.place_object(p[0] + 0.3, p[1] + 0.4, 0.2)
    np.testing.assert_allclose(fresh.object_position(), [p[0] + 0.3, p[1] + 0.4, 0.2])
    assert fresh.object_distance_m() == pytest.approx(0.5)
    with pytest.raises(ValueError, match='finite'):
        fresh.place_object(math.nan, 0.0)


def test_reach_touches_a_close_ball_and_not_a_far_one(fresh):
    """The predefined reach succeeds on a close ball and fails on a far one by real contact."""
    for distance in (0.16, 0.18):  # 0.12 and 0.14 m ahead of the torso's front face
        fresh.reset()
        _place_ahead(fresh, distance)
        assert not fresh.hand_touches_object()
        result = fresh.execute(*reach_motion(ARMS_ONLY))
        assert result.touched and not result.fell, distance
    fresh.reset()
    _place_ahead(fresh, 0.35)
    result = fresh.execute(*reach_motion(ARMS_ONLY))
    assert not result.touched and not result.fell


def test_reach_limit_is_where_the_arm_ends(fresh):
    """The documented reach limit is measured: at the limit it touches, 2 cm beyond it does not."""
    lo, hi = gait.REACH_RANGE_M
    _place_ahead(fresh, hi)
    assert fresh.execute(*reach_motion(ARMS_ONLY)).touched
    fresh.reset()
    _place_ahead(fresh, hi + 0.02)
    assert not fresh.execute(*reach_motion(ARMS_ONLY)).touched


def test_trunk_lean_extends_the_reach_without_falling(fresh):
    """Leaning the trunk with the hips reaches further than the arms alone."""
    far = gait.REACH_RANGE_LEAN_M[1]
    _place_ahead(fresh, far)
    assert not fresh.execute(*reach_motion(ARMS_ONLY)).touched
    fresh.reset()
    _place_ahead(fresh, far)
    hips = [fresh.targets()[h] for h in HIP_PITCH_JOINT_NAMES]
    result = fresh.execute(*reach_motion(ReachingConfig(lean_deg=gait.REACH_LEAN_DEG), hips))
    assert result.touched and not result.fell


def test_young_robot_can_still_reach(fresh):
    """The maturity tie stops locomotion only; the arms still reach."""
    fresh.mature = False
    _place_ahead(fresh, 0.17)
    result = fresh.execute(*reach_motion(ARMS_ONLY))
    assert result.touched and not result.fell


# --------------------------------------------------------------------- falls
def test_extreme_hip_flexion_falls(fresh):
    """A bad leg posture topples the robot, so falls are detectable (the -30 reward)."""
    hips = ['left_hip_pitch', 'right_hip_pitch']
    result = fresh.execute(hips, [0.2, 1.5], np.radians([[110.0, 110.0], [110.0, 110.0]]))
    assert result.fell and fresh.fallen()


def test_a_known_bad_transition_falls_and_a_good_one_does_not(fresh):
    """Single posture transitions differ in safety: what the walking learner faces."""
    # From settled P6 (the stand keyframe): P6 -> P1 is the gait, P6 -> P3 falls.
    assert not fresh.execute(*gait.posture_sequence(['P1', 'P1'])).fell
    fresh.reset()
    result = fresh.execute(*gait.posture_sequence(['P3', 'P3']))
    assert result.fell


def test_falling_transitions_are_the_documented_ones(robot):
    """The walking learner relies on FALLING_TRANSITIONS; recompute all 30 from the physics."""
    robot.mature = True
    cycle = gait.CORRECT_CYCLE
    falls = []
    for a in cycle:
        for b in cycle:
            if a == b:
                continue
            robot.reset()  # settled P6, then along the correct cycle to a, then settle in a
            assert not robot.execute(*gait.posture_sequence(cycle[: cycle.index(a) + 1])).fell
            robot.execute(*gait.posture_sequence([a], 0.4, 0.5))
            fell = robot.execute(*gait.posture_sequence([b])).fell
            fell = robot.execute(*gait.posture_sequence([b], 0.1, 1.0)).fell or fell
            if fell:
                falls.append((a, b))
    assert tuple(falls) == gait.FALLING_TRANSITIONS
    for a, b in zip(cycle, cycle[1:] + cycle[:1], strict=True):  # the gait itself is safe
        assert (a, b) not in falls


# ---------------------------------------------------------------------- gait
def test_correct_cycle_walks_forward_without_falling(fresh):
    """The hand-written P1..P6 cycle is a real gait: forward progress, no fall."""
    moved, fell, max_tilt = _run_cycles(fresh, gait.CORRECT_CYCLE, 10)
    assert not fell
    assert moved >= 0.3
    assert max_tilt < math.radians(20)
    assert abs(fresh.torso_position()[1]) < 0.1  # walks roughly straight


@pytest.mark.parametrize(
    'order',
    [
        tuple(reversed(gait.CORRECT_CYCLE)),
        ('P1', 'P3', 'P2', 'P4', 'P6', 'P5'),
        ('P2', 'P1', 'P4', 'P3', 'P6', 'P5'),
    ],
)
def test_wrong_order_falls_or_goes_nowhere(fresh, order):
    """The same postures in a wrong order do not walk: the order has to be learned."""
    moved, fell, _ = _run_cycles(fresh, order, 10)
    assert fell or moved < 0.05


def test_young_robot_makes_no_progress_and_does_not_fall(fresh):
    """Before onset walking brings no result and no fall (the paper's young robot)."""
    fresh.mature = False
    moved, fell, _ = _run_cycles(fresh, gait.CORRECT_CYCLE, 10)
    assert not fell
    assert abs(moved) < 0.03


def test_walking_onset_releases_the_tie(fresh):
    """Releasing the tie mid-run neither jolts the robot nor prevents walking."""
    fresh.mature = False
    moved_young, _, _ = _run_cycles(fresh, gait.CORRECT_CYCLE, 2)
    fresh.mature = True  # onset mid-run: no jolt, and walking now works
    assert not fresh.fallen()
    moved_mature, fell, _ = _run_cycles(fresh, gait.CORRECT_CYCLE, 4)
    assert not fell and moved_mature > 0.1 > abs(moved_young)


def test_immature_tie_also_prevents_falls_from_bad_postures(fresh):
    """Even a bad posture cannot topple the tied young robot."""
    fresh.mature = False
    hips = ['left_hip_pitch', 'right_hip_pitch']
    result = fresh.execute(hips, [0.2, 1.5], np.radians([[110.0, 110.0], [110.0, 110.0]]))
    assert not result.fell and abs(result.moved_m) < 0.03


# ----------------------------------------------------------------- accessors
def test_named_accessors_have_documented_shapes_and_units(fresh):
    """The sim node publishes these accessors; their shapes and ranges are part of the API."""
    assert fresh.joint_positions().shape == (14,)
    assert fresh.joint_velocities().shape == (14,)
    assert fresh.joint_efforts().shape == (14,)
    assert np.linalg.norm(fresh.torso_quaternion()) == pytest.approx(1.0)
    assert fresh.torso_linear_velocity().shape == (3,)
    assert fresh.torso_angular_velocity().shape == (3,)
    com = fresh.center_of_mass()
    assert 0.15 < com[2] < 0.35
    fresh.step(100)
    assert np.abs(fresh.joint_efforts()).max() < 5.0  # within the actuator force range
    assert np.abs(fresh.joint_efforts()[:8]).max() > 0.05  # the legs carry the weight


# ----------------------------------------------------------------- rendering
def test_render_png_writes_a_picture_of_the_scene(tmp_path):
    """The docs pictures come from render.py; a headless machine must be able to make them."""
    import mujoco

    from neony_ros.physics import render

    r = Robot()
    try:
        image = render.render_frame(r, 64, 48, camera=render.DEFAULT_CAMERA)
    except (mujoco.FatalError, RuntimeError) as exc:  # no OpenGL backend on this machine
        pytest.skip(f'offscreen rendering unavailable: {exc}')
    assert image.shape == (48, 64, 3) and image.std() > 5  # not a blank frame
    out = tmp_path / 'neony.png'
    assert render.main(['--out', str(out), '--object-distance', '0.3']) == 0
    assert out.read_bytes().startswith(b'\x89PNG')
    with pytest.raises(ValueError, match='no camera'):
        render.render_png(r, tmp_path / 'x.png', camera='nowhere')


@pytest.mark.parametrize('ahead, aside', [(0.13, 0.0), (0.13, 0.04), (0.13, -0.04),
                                          (0.165, 0.04), (0.196, 0.04), (0.20, 0.0)])
def test_the_walking_goal_region_lies_inside_what_the_reach_touches(ahead, aside):
    """The corners of the goal a successful walk ends in: the reach touches at every one."""
    from neony_ros.experiments.reach_region import touches
    from neony_ros.model.walking import WalkingConfig
    goal = WalkingConfig()
    assert goal.goal_near_m <= ahead and abs(aside) <= goal.goal_lateral_m
    assert math.hypot(ahead, aside) <= goal.goal_distance_m + 1e-3
    assert touches(Robot(), ReachingConfig(), ahead, aside)
