"""``course/HumanoidBalance-v0``: gymnasium's checker, determinism, the fall under zero torque (with its -0.1),
a joint PD controller that stands the whole episode and out-earns zero torque, the reward by hand, bad input."""

import gymnasium as gym
import numpy as np
import pytest
from gymnasium.utils.env_checker import check_env

import course_lib  # noqa: F401  (registers the environments)
from course_lib.envs.humanoid.balance import HumanoidBalanceEnv, StandingPD


def episode(env: HumanoidBalanceEnv, policy, seed: int):
    obs, _ = env.reset(seed=seed)
    rewards = []
    while True:
        obs, reward, terminated, truncated, info = env.step(policy(obs))
        rewards.append(reward)
        if terminated or truncated:
            return np.array(rewards), terminated, truncated, info


def test_check_env_and_determinism():
    env = HumanoidBalanceEnv()
    check_env(env, skip_render_check=True)
    action = np.linspace(-0.05, 0.05, 12).astype(np.float32)
    first = [env.reset(seed=3)[0]] + [env.step(action)[0] for _ in range(15)]
    other = HumanoidBalanceEnv()
    second = [other.reset(seed=3)[0]] + [other.step(action)[0] for _ in range(15)]
    np.testing.assert_array_equal(first, second)
    assert not np.array_equal(env.reset(seed=4)[0], first[0])


def test_start_reads_gravity_and_zero_torque_falls_with_the_penalty():
    env = gym.make("course/HumanoidBalance-v0")
    obs, info = env.reset(seed=0)
    assert info["height"] == pytest.approx(0.59, abs=0.01) and info["tilt"] < 0.01
    np.testing.assert_allclose(obs[24:], [0, 0, 9.81], atol=1e-4)  # at rest, upright: only gravity
    rewards, terminated, truncated, info = episode(env.unwrapped, lambda obs: np.zeros(12, np.float32), 0)
    assert terminated and not truncated and len(rewards) < 60  # falls within 0.6 s
    assert info["height"] < 0.45 or info["tilt"] > 0.7
    assert rewards[-1] == pytest.approx(0.01 - 0.1) and np.allclose(rewards[:-1], 0.01)


def test_pd_controller_stands_the_whole_episode_and_beats_zero_torque():
    env = HumanoidBalanceEnv()
    pd = StandingPD()
    np.testing.assert_allclose(pd.act(np.concatenate([env.posture, np.zeros(15)])), 0.0)  # at the posture
    torque = pd.act(np.concatenate([env.posture + 0.01, np.ones(12), np.zeros(3)])) * env.max_torque
    np.testing.assert_allclose(torque, -0.01 * pd.kp - pd.kd)  # tau = kp (q* - q) - kd q_dot, by hand
    rewards, terminated, truncated, info = episode(env, pd.act, 1)
    assert truncated and not terminated and len(rewards) == 1000
    assert info["tilt"] < 0.2 and info["height"] > 0.55
    zero, *_ = episode(env, lambda obs: np.zeros(12, np.float32), 1)
    assert rewards.sum() > 5 * zero.sum() and rewards.sum() > 9.0  # near the most, 1000 dt = 10


def test_pd_controller_in_a_scaled_tasks_units_gives_the_same_torques_and_stands():
    env = HumanoidBalanceEnv(torque_scale=0.2, horizon=300)
    pd, full = StandingPD(torque_scale=0.2), StandingPD()
    obs = np.concatenate([env.posture + 0.005, np.ones(12), np.zeros(3)])
    np.testing.assert_allclose(pd.act(obs) * env.max_torque, full.act(obs) * full.max_torque, rtol=1e-5)
    rewards, terminated, truncated, _ = episode(env, pd.act, 1)
    assert truncated and not terminated and len(rewards) == 300
    with pytest.raises(ValueError, match="torque_scale"):
        StandingPD(torque_scale=0.0)


def test_reward_by_hand_render_and_bad_input():
    env = HumanoidBalanceEnv(render_mode="rgb_array")
    env.reset(seed=0)
    action = np.array([0.2, -0.1, 0.0, 0.05, 0.0, 0.0] * 2, np.float32)
    _, reward, terminated, *_ = env.step(action)
    assert not terminated and reward == pytest.approx(0.01 * (1 - 0.1 * np.abs(action).mean()))
    frame = env.render()
    assert frame.shape == (240, 320, 3) and frame.dtype == np.uint8 and frame.std() > 5
    for bad, match in [(np.full(12, 1.5), "in \\[-1, 1\\]"), (np.zeros(11), "shape"), (np.full(12, np.nan), "finite")]:
        with pytest.raises(ValueError, match=match):
            env.step(bad.astype(np.float32))
    with pytest.raises(ValueError, match="dt"):
        HumanoidBalanceEnv(dt=0.0)
    with pytest.raises(ValueError, match="pelvis_height"):
        HumanoidBalanceEnv(pelvis_height=0.6)
    with pytest.raises(ValueError, match="render_mode"):
        HumanoidBalanceEnv(render_mode="human")


def test_torque_scale_is_the_torque_of_a_full_action():
    half, full = HumanoidBalanceEnv(torque_scale=0.5), HumanoidBalanceEnv()
    action = np.linspace(-0.1, 0.1, 12).astype(np.float32)
    half.reset(seed=2), full.reset(seed=2)
    for _ in range(10):  # the same torques: action a at half scale is a / 2 at full scale
        obs_half, reward_half, *_ = half.step(action)
        obs_full, reward_full, *_ = full.step(action / 2)
    np.testing.assert_array_equal(obs_half, obs_full)
    assert reward_half == pytest.approx(0.01 * (1 - 0.1 * np.abs(action).mean()))  # |a| in the action's units
    for bad in (0.0, 1.5):
        with pytest.raises(ValueError, match="torque_scale"):
            HumanoidBalanceEnv(torque_scale=bad)
