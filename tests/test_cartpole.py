"""The pybullet cart-pole: gymnasium's checker, determinism, the reward (upright at rest earns more than hanging),
the early end with its -0.1, truncation after 2000 steps, the swing-up start, rendering and bad input."""

import math

import gymnasium as gym
import numpy as np
import pytest
from gymnasium.utils.env_checker import check_env

import course_lib  # noqa: F401  (registers the environments)
from course_lib.envs.cartpole import CartPoleEnv


def test_check_env_and_determinism():
    env = CartPoleEnv(task="balance")
    check_env(env, skip_render_check=True)
    first = [env.reset(seed=3)[0]] + [env.step(np.array([0.3], np.float32))[0] for _ in range(20)]
    second = [env.reset(seed=3)[0]] + [env.step(np.array([0.3], np.float32))[0] for _ in range(20)]
    np.testing.assert_array_equal(first, second)


def test_upright_at_rest_earns_more_than_hanging():
    env = CartPoleEnv(task="balance")
    env.reset(seed=0)
    env.client.resetJointState(env.body, 0, 0.0, 0.0)
    env.client.resetJointState(env.body, 1, 0.0, 0.0)  # exactly upright, at rest: it stays for a step
    _, upright, *_ = env.step(np.zeros(1, np.float32))
    hanging_env = CartPoleEnv(task="swing_up")
    hanging_env.reset(seed=0)
    hanging_env.client.resetJointState(hanging_env.body, 0, 0.0, 0.0)
    hanging_env.client.resetJointState(hanging_env.body, 1, math.pi, 0.0)
    _, hanging, *_ = hanging_env.step(np.zeros(1, np.float32))
    assert upright == pytest.approx(0.01 * math.pi, abs=1e-4) and hanging == pytest.approx(0.0, abs=1e-4)
    _, pushing, *_ = hanging_env.step(np.ones(1, np.float32))
    assert pushing < hanging  # the action costs 0.1 |a| dt


def test_balance_ends_early_with_the_penalty_and_swing_up_truncates():
    env = gym.make("course/CartPoleBalance-v0")
    obs, _ = env.reset(seed=0)
    assert abs(obs[2]) < 0.06
    for steps in range(1, 500):
        obs, reward, terminated, truncated, _ = env.step(np.zeros(1, np.float32))
        if terminated:
            break
    assert terminated and not truncated and abs(obs[2]) > 0.21 and steps < 200
    assert reward == pytest.approx(0.01 * (math.pi - abs(obs[2]) - 0.1 * abs(obs[0])) - 0.1, abs=1e-6)
    swing = gym.make("course/CartPoleSwingUp-v0", horizon=50)
    obs, _ = swing.reset(seed=0)
    assert abs(abs(obs[2]) - math.pi) < 0.06  # hanging; theta wrapped to [-pi, pi]
    for steps in range(1, 51):
        obs, reward, terminated, truncated, _ = swing.step(np.zeros(1, np.float32))
    assert truncated and not terminated and reward > 0


def test_render_and_bad_input():
    env = CartPoleEnv(render_mode="rgb_array")
    env.reset(seed=0)
    frame = env.render()
    assert frame.shape == (200, 400, 3) and frame.dtype == np.uint8 and (frame != 245).any()
    with pytest.raises(ValueError, match="in \\[-1, 1\\]"):
        env.step(np.array([1.5], np.float32))
    with pytest.raises(ValueError, match="shape"):
        env.step(np.zeros(2, np.float32))
    with pytest.raises(ValueError, match="task"):
        CartPoleEnv(task="walk")
    with pytest.raises(ValueError, match="dt"):
        CartPoleEnv(dt=0.0)
    with pytest.raises(ValueError, match="early_end_penalty"):
        CartPoleEnv(early_end_penalty=-1.0)


def test_the_early_end_penalty_is_an_argument():
    rewards = {}
    for penalty in (0.1, 3.0):
        env = CartPoleEnv(task="swing_up", early_end_penalty=penalty)
        env.reset(seed=0)
        terminated = False
        while not terminated:  # a full push runs the cart off its track
            _, rewards[penalty], terminated, truncated, _ = env.step(np.ones(1, np.float32))
            assert not truncated
    assert rewards[0.1] - rewards[3.0] == pytest.approx(2.9)


def test_hidden_velocities_observe_position_and_angle_only():
    full, partial = CartPoleEnv(task="swing_up"), CartPoleEnv(task="swing_up", observe_velocities=False)
    check_env(partial, skip_render_check=True)
    assert partial.observation_space.shape == (2,)
    obs_full, obs_partial = full.reset(seed=5)[0], partial.reset(seed=5)[0]
    np.testing.assert_array_equal(obs_partial, obs_full[[0, 2]])
    push = np.array([0.7], np.float32)
    np.testing.assert_array_equal(partial.step(push)[0], full.step(push)[0][[0, 2]])


def test_angle_spread_widens_the_start_angle_only():
    hanging, anywhere = CartPoleEnv(task="swing_up"), CartPoleEnv(task="swing_up", angle_spread=math.pi)
    starts = np.array([anywhere.reset(seed=s)[0] for s in range(200)])
    # drawn over the whole circle: some starts near upright, some near hanging, every angle wrapped to [-pi, pi]
    assert np.abs(starts[:, 2]).min() < 0.2 and np.abs(starts[:, 2]).max() > math.pi - 0.2
    assert np.abs(starts[:, [0, 1, 3]]).max() <= 0.05  # cart and velocities as before
    default = np.array([hanging.reset(seed=s)[0] for s in range(20)])
    assert (np.abs(default[:, 2]) > math.pi - 0.05 - 1e-6).all()
    with pytest.raises(ValueError, match="angle_spread"):
        CartPoleEnv(angle_spread=4.0)
