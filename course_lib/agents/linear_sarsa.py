"""Episodic semi-gradient Sarsa with tile coding, on Mountain Car.

After Sutton & Barto, *Reinforcement Learning: An Introduction* (2nd ed., 2018), section 10.1, Example 10.1.
The action values are linear in the features of a tile coder (:mod:`course_lib.agents.tile_coding`).
With q(s, a, w) = w_a . phi(s), each transition (S, A, R, S', A') moves the row of the action taken:

    delta = R + gamma q(S', A', w) (1 - terminated) - q(S, A, w),        w_A <- w_A + alpha delta phi(S)

:func:`sarsa_mountain_car` runs it on gymnasium's ``MountainCar-v0`` (Figure 10.2).
:func:`cost_to_go` draws the learned -max_a q(s, a, w) (Figure 10.1).
"""

from __future__ import annotations

from dataclasses import dataclass, field

import gymnasium as gym
import numpy as np

from course_lib.agents.tabular import epsilon_greedy
from course_lib.agents.tile_coding import TileCoder
from course_lib.envs import mountain_car


def sarsa_update(
    w: np.ndarray,
    phi: np.ndarray,
    action: int,
    reward: float,
    next_phi: np.ndarray,
    next_action: int,
    terminated: bool,
    alpha: float,
    gamma: float = 1.0,
) -> float:
    """One semi-gradient Sarsa step for linear action values q(s, a, w) = w_a . phi(s), in place.

        delta = r + gamma q(s', a', w) (1 - terminated) - q(s, a, w)
        w_a  <- w_a + alpha delta phi(s)            (grad_w q(s, a, w) is phi(s) in row a, zero elsewhere)

    Args:
        w: float array (n_actions, n_features), the weights, updated in place.
        phi, next_phi: feature vectors of S_t and S_{t+1}, shape (n_features,).
        action, next_action: A_t and A_{t+1} (A_{t+1} is ignored when ``terminated``).
        reward: R_{t+1}.
        terminated: True when S_{t+1} is terminal (its value is 0, nothing to bootstrap from).
        alpha: step size (Sutton & Barto write it as 0.5/8 etc.: 0.5 split over 8 tilings).
        gamma: discount. Default 1 (Mountain Car is undiscounted).

    Returns:
        The TD error delta.
    """
    bootstrap = 0.0 if terminated else gamma * float(w[next_action] @ next_phi)
    delta = reward + bootstrap - float(w[action] @ phi)
    w[action] += alpha * delta * phi
    return delta


@dataclass
class SarsaResult:
    """What :func:`sarsa_mountain_car` returns.

    Attributes:
        steps: int array (episodes,), steps taken in each episode (the y-axis of S & B's Figure 10.2).
        truncated: bool array (episodes,), True where an episode hit ``max_episode_steps`` short of the goal.
        weights: final weights, shape (3, table_size).
        coder: the tile coder the weights belong to.
        snapshots: {episode number: copy of the weights after that episode} for the requested episodes.
    """

    steps: np.ndarray
    truncated: np.ndarray
    weights: np.ndarray
    coder: TileCoder
    snapshots: dict[int, np.ndarray] = field(default_factory=dict)


def sarsa_mountain_car(
    episodes: int = 500,
    alpha: float = 0.5 / 8,
    n_tilings: int = 8,
    tiles_per_dim: int = 8,
    table_size: int = 4096,
    epsilon: float = 0.0,
    gamma: float = 1.0,
    max_episode_steps: int = 100_000,
    snapshot_episodes: tuple[int, ...] = (),
    seed: int = 0,
) -> SarsaResult:
    """Episodic semi-gradient Sarsa with tile coding on gymnasium's ``MountainCar-v0`` (S & B, Example 10.1).

    The environment's usual 200-step limit is lifted: as in the book, an episode lasts until the car reaches
    the goal (``max_episode_steps`` is a safety net far above the first episodes' length).
    The weights start at zero, which is optimistic (every return is negative).
    So even the greedy policy (epsilon = 0, the book's setting) explores systematically.

    Args:
        episodes: number of episodes.
        alpha: step size of :func:`sarsa_update`. Default 0.5/8 (Figure 10.2 compares 0.1/8, 0.2/8 and 0.5/8).
        n_tilings, tiles_per_dim, table_size: the tile coder (:class:`TileCoder`) over position x velocity.
        epsilon: exploration rate of ``tabular.epsilon_greedy`` (ties broken at random). Default 0.
        gamma: discount. Default 1.
        max_episode_steps: step limit per episode (the replacement of the 200-step limit).
        snapshot_episodes: episode numbers (1-based) after which to keep a copy of the weights (Figure 10.1).
        seed: seeds the environment's start states and the tie-breaking.

    Returns:
        A :class:`SarsaResult`.
    """
    if episodes < 1 or alpha <= 0 or not 0 <= epsilon <= 1:
        raise ValueError(
            f"need episodes >= 1, alpha > 0, 0 <= epsilon <= 1; got {episodes}, {alpha}, {epsilon}"
        )
    env = gym.make("MountainCar-v0", max_episode_steps=max_episode_steps)
    coder = TileCoder(mountain_car.LOW, mountain_car.HIGH, n_tilings, tiles_per_dim, table_size)
    rng = np.random.default_rng(seed)
    w = np.zeros((env.action_space.n, table_size))
    steps = np.zeros(episodes, dtype=np.int64)
    truncated_flags = np.zeros(episodes, dtype=bool)
    snapshots: dict[int, np.ndarray] = {}
    for episode in range(episodes):
        observation, _ = env.reset(seed=seed if episode == 0 else None)
        phi = coder.features(observation)
        action = epsilon_greedy(w @ phi, epsilon, rng)
        terminated = truncated = False
        while not (terminated or truncated):
            observation, reward, terminated, truncated, _ = env.step(action)
            next_phi = coder.features(observation)
            next_action = epsilon_greedy(w @ next_phi, epsilon, rng)
            sarsa_update(w, phi, action, reward, next_phi, next_action, terminated, alpha, gamma)
            phi, action = next_phi, next_action
            steps[episode] += 1
        truncated_flags[episode] = truncated and not terminated
        if episode + 1 in snapshot_episodes:
            snapshots[episode + 1] = w.copy()
    env.close()
    return SarsaResult(steps, truncated_flags, w, coder, snapshots)


def cost_to_go(
    weights: np.ndarray, coder: TileCoder, positions: np.ndarray, velocities: np.ndarray
) -> np.ndarray:
    """The cost-to-go surface -max_a q(s, a, w) of Figure 10.1 on the grid ``positions`` x ``velocities``.

    Returns:
        float array (len(positions), len(velocities)).
    """
    grid = np.stack(np.meshgrid(positions, velocities, indexing="ij"), axis=-1).reshape(-1, 2)
    active = coder(grid)
    q = weights[:, active].sum(axis=-1)
    return -q.max(axis=0).reshape(len(positions), len(velocities))
