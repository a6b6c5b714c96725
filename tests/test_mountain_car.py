"""Mountain Car's batched dynamics (course_lib.envs.mountain_car) against gymnasium's MountainCar-v0."""

import gymnasium as gym
import numpy as np

from course_lib.envs import mountain_car

LOW, HIGH = mountain_car.LOW, mountain_car.HIGH


def test_batched_dynamics_match_gymnasium():
    env = gym.make("MountainCar-v0").unwrapped
    rng = np.random.default_rng(5)
    states = np.vstack([rng.uniform(LOW, HIGH, size=(300, 2)), [[-1.2, -0.07], [0.49, 0.07], [-1.19, -0.05]]])
    actions = rng.integers(3, size=len(states))
    next_states, terminated = mountain_car.dynamics(states, actions)
    for state, action, next_state, done in zip(states, actions, next_states, terminated):
        env.state = state.copy()
        _, _, env_done, _, _ = env.step(int(action))
        np.testing.assert_allclose(next_state, env.state, rtol=0, atol=1e-15)
        assert done == env_done
