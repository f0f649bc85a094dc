"""The Gymnasium env neony/Walk-v0: the walking module's task on the real physics."""

import subprocess
import sys

import numpy as np
import pytest

gym = pytest.importorskip('gymnasium')

from gymnasium.utils.env_checker import check_env  # noqa: E402

import neony_ros.gym  # noqa: E402, F401 (registers neony/Walk-v0)
from neony_ros.gym.walk import NeonyWalkEnv, OBSERVATION_FIELDS  # noqa: E402
from neony_ros.model.walking import POSTURE_NAMES, REWARD_TERMS, WalkingConfig  # noqa: E402
from neony_ros.physics.gait import CORRECT_CYCLE, FALLING_TRANSITIONS  # noqa: E402

P = {name: i for i, name in enumerate(POSTURE_NAMES)}


def run(env, actions, seed):
    """Reset with ``seed`` and take ``actions`` until the episode ends; return the records."""
    obs, info = env.reset(seed=seed)
    records = [(obs, 0.0, False, False, info)]
    for a in actions:
        records.append(env.step(a))
        if records[-1][2] or records[-1][3]:
            break
    return records


def test_registered_with_the_walking_nodes_step_budget():
    """gymnasium.make finds the env; its TimeLimit is the walking node's step budget."""
    env = gym.make('neony/Walk-v0')
    assert env.spec.max_episode_steps == WalkingConfig().step_budget == 60
    assert isinstance(env.unwrapped, NeonyWalkEnv)
    assert env.action_space == gym.spaces.Discrete(6)
    assert env.observation_space.shape == (len(OBSERVATION_FIELDS),)
    env.close()


def test_check_env_passes():
    """Gymnasium's own checker: spaces, seeding, determinism of reset and step, rendering."""
    env = gym.make('neony/Walk-v0', render_mode='rgb_array', width=64, height=48)
    check_env(env.unwrapped)
    env.close()


def test_the_designed_cycle_reaches_the_goal_with_the_modules_rewards():
    """P1..P6 from the start posture P6 walks to the ball: +10s, -3s, then +10 +60, no fall.

    Executed exactly (no execution error): the gait's own facts.
    """
    env = gym.make('neony/Walk-v0', walking={'execution_noise_deg': 0.0})
    cycle = [P[n] for n in CORRECT_CYCLE] * 10
    records = run(env, cycle, seed=0)
    _, reward, terminated, truncated, info = records[-1]
    assert terminated and not truncated
    assert info['is_success'] and not info['fell'] and info['end'] == 'goal reached'
    assert info['reward_goal'] == 60.0 and info['reward_progress'] == 10.0
    assert reward == 70.0
    rewards = [r for _, r, _, _, _ in records[1:]]
    assert set(rewards[:-1]) <= {10.0, -3.0, 0.0} and rewards.count(10.0) >= 3
    assert info['episode_return'] == pytest.approx(sum(rewards))
    for _, r, _, _, i in records[1:]:  # the terms are the reward, split
        assert r == sum(i[f'reward_{k}'] for k in REWARD_TERMS)
    env.close()


def cycle_goals(env, episodes, practice=None):
    """Walk the designed cycle in ``episodes`` episodes (seed 0, then resets); their goals.

    ``practice``: the mature walks the legs have done when the first episode starts.
    """
    goals = []
    for e in range(episodes):
        env.reset(seed=0) if e == 0 else env.reset()
        if e == 0 and practice is not None:
            env.execution.practice = practice
        info = {}
        for a in [P[n] for n in CORRECT_CYCLE] * 10:
            _, _, terminated, truncated, info = env.step(a)
            if terminated or truncated:
                break
        goals.append(info['is_success'])
    return goals


def test_the_designed_cycle_succeeds_more_often_as_mature_practice_shrinks_the_error():
    """The skill improves with practice, in the physics: the same gait, novice and practised.

    A novice's execution error (1.5 deg at the first mature walk) topples the designed cycle
    in most episodes; after 2,000 mature walks (0.14 deg) it reaches the ball every time.
    Young legs are executed exactly and gain no practice.
    """
    env = gym.make('neony/Walk-v0').unwrapped
    novice = cycle_goals(env, 12)
    assert env.execution.practice == 11  # every walked episode but the one under way
    practised = cycle_goals(env, 12, practice=2000)
    assert sum(novice) <= 6 and sum(practised) == 12
    young = gym.make('neony/Walk-v0', mature=False).unwrapped
    cycle_goals(young, 3)
    assert young.execution.practice == 0
    env.close()
    young.close()


def test_a_falling_transition_terminates_with_the_fall_reward():
    """From the start posture P6, going to P2 topples the robot (docs/physics.md): -30, end."""
    assert ('P6', 'P2') in FALLING_TRANSITIONS
    env = gym.make('neony/Walk-v0')
    env.reset(seed=3)
    obs, reward, terminated, truncated, info = env.step(P['P2'])
    assert (reward, terminated, truncated) == (-30.0, True, False)
    assert info['fell'] and info['reward_fall'] == -30.0 and info['end'] == 'fell'
    assert info['reward_progress'] == info['reward_backwards'] == info['reward_goal'] == 0.0
    env.close()


def test_same_seed_same_rollout_and_seeds_differ():
    """reset(seed=...) repeats a rollout exactly, in a fresh env and after other episodes."""
    rng = np.random.default_rng(7)
    actions = rng.integers(0, 6, size=15).tolist()
    a, b = gym.make('neony/Walk-v0'), gym.make('neony/Walk-v0')
    first = run(a, actions, seed=11)
    run(a, [P['P1'], P['P2']], seed=5)  # another episode in between
    again, fresh = run(a, actions, seed=11), run(b, actions, seed=11)
    assert len(first) == len(again) == len(fresh) >= 2
    for x, y, z in zip(first, again, fresh):
        for u, v in ((x, y), (x, z)):
            np.testing.assert_array_equal(u[0], v[0])
            assert u[1:4] == v[1:4]
    other = a.reset(seed=12)[0]
    assert not np.array_equal(other, first[0][0])  # the seed draws the noise and the jitter
    a.close()
    b.close()


def test_resets_continue_the_sim_nodes_noise_and_walking_curves_placement_streams():
    """reset(seed=s), then reset(): the draws of the sim node's /sim/reset and walking_curve.

    The joint noise is default_rng(s)'s (the sim node's ``seed``), one draw per reset and two
    after a fall (the walking node resets the sim after it); the ball's jitter is
    default_rng(PLACEMENT_SEED_BASE + s)'s, one per episode.
    """
    import math

    from neony_ros.model.walking_physics import ball_offset, PLACEMENT_SEED_BASE
    from neony_ros.physics.config import SimConfig
    from neony_ros.physics.robot import Robot
    env = NeonyWalkEnv()
    robot, sim = Robot(), SimConfig()
    noise, place = np.random.default_rng(7), np.random.default_rng(PLACEMENT_SEED_BASE + 7)

    def node_reset(resets):
        for _ in range(resets):
            robot.reset(noise_rad=math.radians(env.reset_noise_deg), rng=noise)
        dx, _ = ball_offset(place, sim.object_distance_m, env.object_jitter_m)
        robot.place_object(robot.torso_position()[0] + dx, robot.torso_position()[1],
                           sim.object_height_m)
        np.testing.assert_array_equal(env.robot.joint_positions(), robot.joint_positions())
        np.testing.assert_array_equal(env.robot.object_position(), robot.object_position())
    env.reset(seed=7)
    node_reset(1)
    assert env.step(P['P1'])[2:4] == (False, False)
    env.reset()
    node_reset(1)
    assert env.step(P['P2'])[4]['fell']  # P6 -> P2 falls
    env.reset()
    node_reset(2)


def test_the_env_and_the_walking_node_learn_the_same_curve_for_the_same_seed():
    """gym_baselines' q policy and walking_curve through the nodes: the same episodes.

    The walking module's learner seeded s through neony/Walk-v0 (reset(seed=s), then reset())
    and the walking node seeded s with the sim node seeded s (in-process graph, the env's
    defaults): per episode the same success, fall, transitions and advance, bit for bit.
    """
    from neony_ros.experiments import gym_baselines
    # Seed 1, not the default 0: a side that left its seed at the default would differ.
    env = gym_baselines.run_policy('q', 1, 30)
    nodes = gym_baselines.node_episodes(1, 30)
    assert [(e[0], e[1], e[2], e[4]) for e in env] == nodes
    # Falls, and advances that differ from episode to episode: the execution error is
    # applied alike (the first goal comes after 30-70 mature walks, docs/physics.md).
    assert any(e[1] for e in env) and len({e[4] for e in env}) > 10
    assert gym_baselines.same_episodes(env, nodes) == 30


def test_observation_is_a_fresh_array_of_the_documented_fields():
    """Start posture P6 one-hot, ball about 0.40 m ahead, torso standing; never a view."""
    env = NeonyWalkEnv(reset_noise_deg=0.0, object_jitter_m=0.0)
    obs, info = env.reset(seed=0)
    fields = dict(zip(OBSERVATION_FIELDS, obs.tolist()))
    assert obs.flags.owndata and obs.dtype == np.float64
    assert [fields[f'posture_{n}'] for n in POSTURE_NAMES] == [0, 0, 0, 0, 0, 1]
    assert fields['distance_m'] == pytest.approx(0.40, abs=1e-6)
    assert fields['ahead_m'] == pytest.approx(0.40, abs=2e-3)
    assert fields['torso_height_m'] == pytest.approx(0.346, abs=2e-3)
    assert fields['advance_m'] == fields['record_m'] == fields['stall_fraction'] == 0.0
    assert info['posture'] == 'P6' and info['action_mask'].tolist() == [1, 1, 1, 1, 1, 0]


def test_the_current_posture_holds_or_is_refused():
    """'hold' (default) holds it for a transition, paid by the module's rules; 'refuse' raises.

    The young robot (mature=False) makes no progress: holding truncates by the stall rule.
    """
    env = NeonyWalkEnv(mature=False)
    env.reset(seed=0)
    for k in range(WalkingConfig().stall_transitions):
        obs, reward, terminated, truncated, info = env.step(P['P6'])
        assert reward == 0.0 and not terminated
    assert truncated and info['end'] == 'no progress'
    with pytest.raises(RuntimeError, match='call reset'):
        env.step(P['P1'])
    strict = NeonyWalkEnv(same_posture='refuse')
    strict.reset(seed=0)
    with pytest.raises(ValueError, match='staying put is not an action'):
        strict.step(P['P6'])
    with pytest.raises(ValueError, match='posture index 0-5'):
        strict.step(6)


def test_render_returns_an_rgb_frame():
    """render_mode='rgb_array': an HxWx3 uint8 picture of the scene (offscreen, EGL)."""
    env = gym.make('neony/Walk-v0', render_mode='rgb_array', width=96, height=64)
    env.reset(seed=0)
    frame = env.render()
    assert frame.shape == (64, 96, 3) and frame.dtype == np.uint8
    assert frame.std() > 5  # a scene, not a blank image
    env.step(P['P1'])
    assert env.render().shape == (64, 96, 3)
    env.close()


@pytest.mark.parametrize('kwargs, sentence', [
    ({'render_mode': 'depth_array'}, "render_mode must be None or 'rgb_array'"),
    ({'object_distance_m': 0.0}, r'object_distance_m must be a number in \(0, 5\]'),
    ({'object_distance_m': float('nan')}, 'object_distance_m must be a number'),
    ({'object_jitter_m': -0.1}, r'object_jitter_m must be a number in \[0, 0.1\]'),
    ({'object_distance_m': 0.05, 'object_jitter_m': 0.05}, 'must be smaller than'),
    ({'reset_noise_deg': 2.0}, r'reset_noise_deg must be a number in \[0, 0.99\]'),
    ({'mature': 'yes'}, 'mature must be True or False'),
    ({'same_posture': 'stay'}, "same_posture must be 'hold' or 'refuse'"),
    ({'width': 8}, r'width must be a whole number of pixels in \[16, 4096\]'),
    ({'camera': 'nope'}, "The model has no camera named 'nope'"),
    ({'walking': {'reward_goal': 'lots'}}, 'walking: .*reward_goal'),
    ({'walking': {'learning_rate': 0.1}}, 'learning_rate is not a parameter of the walking '
                                          'task'),
    ({'walking': [1]}, 'walking must be a mapping'),
])
def test_bad_arguments_are_refused_with_one_sentence(kwargs, sentence):
    """Every constructor argument is checked before the physics loads."""
    with pytest.raises(ValueError, match=sentence) as info:
        gym.make('neony/Walk-v0', **kwargs)
    assert '\n' not in str(info.value)


def test_task_parameters_come_from_the_walking_module():
    """walking={...} overrides the module's task parameters (here the goal bonus)."""
    env = NeonyWalkEnv(walking={'reward_goal': 100.0, 'stall_transitions': 3})
    assert env.config.reward_goal == 100.0 and env.config.stall_transitions == 3
    assert env.config.reward_fall == WalkingConfig().reward_fall


def test_vector_envs_sync_and_async():
    """gymnasium.make_vec runs it in one process and in subprocesses alike."""
    for mode in ('sync', 'async'):
        envs = gym.make_vec('neony/Walk-v0', num_envs=2, vectorization_mode=mode)
        obs, _ = envs.reset(seed=0)
        assert obs.shape == (2, len(OBSERVATION_FIELDS))
        obs, reward, terminated, truncated, _ = envs.step(np.array([P['P1'], P['P2']]))
        assert reward.tolist() == [10.0, -30.0] and terminated.tolist() == [False, True]
        envs.close()


def test_the_package_imports_without_gymnasium():
    """Only neony_ros.gym needs the extra; the model and physics import without it."""
    code = ('import sys; sys.modules["gymnasium"] = None\n'
            'import neony_ros.model.walking, neony_ros.model.walking_physics, '
            'neony_ros.physics.robot\n'
            'try:\n    import neony_ros.gym\nexcept ImportError:\n    print("no gym")\n')
    out = subprocess.run([sys.executable, '-c', code], capture_output=True, text=True,
                         timeout=60)
    assert out.returncode == 0, out.stderr
    assert out.stdout.strip() == 'no gym'


def test_gym_baselines_prints_success_per_block(capsys):
    """The docs' example runs: the module's Q-learner and random, success per 20 episodes."""
    from neony_ros.experiments import gym_baselines
    assert gym_baselines.main(['--seeds', '1', '--episodes', '20']) == 0
    lines = capsys.readouterr().out.splitlines()
    rows = {line.split()[0]: line.split()[1:] for line in lines[2:4]}
    assert set(rows) == {'q', 'random'}
    assert all(0.0 <= float(r[0]) <= 1.0 for r in rows.values())
