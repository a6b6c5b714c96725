"""The Flappy thesis' DQN agent in :class:`~course_lib.agents.dqn.DQNConfig` terms, and one training run on a
Flappy Bird configuration: what the Flappy result makers and ``python -m course_lib.bench flappy`` share.

Table 1 of the thesis, mapped onto the course's DQN:

=====================  ==================  ===================================================================
thesis (Table 1)       value               ours
=====================  ==================  ===================================================================
Layers_Sizes           [256, 256, 256,     ``hidden``
                       256]
Memory Size            100 000             ``buffer_size``
Batch_size             256                 ``batch_size``; learning starts once 256 transitions are stored
                                           (``learning_starts``), one gradient step per frame
LR                     1e-4                ``learning_rate`` (the text keeps 1e-5 and the fork's experiment
                                           scripts run 1e-5: pass ``learning_rate=1e-5`` to follow them)
Gamma                  0.99                ``gamma``
TAU                    0.01                ``target_update="soft"``, ``tau`` (after every gradient step)
EPS_Start, EPS_End,    0.9, 0.001, 2500    ``epsilon_schedule="exponential"`` (eq. 2.25), ``epsilon_start``,
EPS_Decay                                  ``epsilon_end``, ``epsilon_steps``; the step counter is frames
=====================  ==================  ===================================================================

Differences kept on purpose: the thesis' agent (the PyTorch DQN tutorial) uses AdamW with AMSGrad and clips
gradient values at 100; ours is plain Adam without clipping. It treats reaching the 20th pipe as a terminal
state; here it is a truncation, so the target bootstraps there.
"""

from __future__ import annotations

import numpy as np

from course_lib.agents.dqn import DQN
from course_lib.envs.flappy import FEATURES, FlappyVectorEnv
from course_lib.results.dqn_cartpole import torch_settings
from course_lib.training import History, evaluate, train

THESIS_DQN = {
    "hidden": (256, 256, 256, 256),
    "buffer_size": 100_000,
    "batch_size": 256,
    "learning_starts": 256,
    "train_freq": 1,
    "gradient_steps": 1,
    "learning_rate": 1e-4,
    "gamma": 0.99,
    "target_update": "soft",
    "tau": 0.01,
    "epsilon_schedule": "exponential",
    "epsilon_start": 0.9,
    "epsilon_end": 0.001,
    "epsilon_steps": 2500,
    "loss": "huber",
    "optimizer": "adam",
}

# Test games whose return is their duration in frames: one per frame survived, the crash frame included.
DURATION_REWARDS = {"reward_alive": 1.0, "reward_pipe": 0.0, "reward_crash": 1.0}


def test_durations(agent: DQN, games: int, seed: int, **env_kwargs) -> np.ndarray:
    """Durations (frames) of ``games`` greedy games of ``agent`` on ``FlappyVectorEnv(**env_kwargs)``
    (random pipes unless ``env_kwargs`` say otherwise), seeded from ``seed``."""
    kwargs = {"pipes": "random", **env_kwargs, **DURATION_REWARDS}
    env = FlappyVectorEnv(min(games, 50), **kwargs)
    return evaluate(agent, env, games, seed=seed).astype(np.int64)


def train_agent(
    env_kwargs: dict, frames: int, birds: int, seed: int, agent: dict | None = None
) -> tuple[DQN, History]:
    """The thesis' DQN (with ``agent`` overrides) trained for ``frames`` frames on ``birds`` games of
    ``FlappyVectorEnv(**env_kwargs)`` at once, and its training history. Call it inside
    :func:`~course_lib.results.dqn_cartpole.torch_settings` for the grids' torch settings."""
    config = {**THESIS_DQN, **(agent or {})}
    learner = DQN(len(FEATURES), env_kwargs.get("n_actions", 2), seed=seed, **config)
    history = train(learner, FlappyVectorEnv(birds, **env_kwargs), frames, seed=seed)
    return learner, history


def session_record(history: History, tested: np.ndarray) -> dict:
    """One session's result: its training durations in the order the games ended, its test durations, its
    frames and the CPU seconds of training."""
    return {
        "durations": history.episode_lengths.tolist(),
        "test_durations": np.asarray(tested, dtype=np.int64).tolist(),
        "frames": int(history.total_steps),
        "cpu_time": float(history.cpu_time),
    }


def run_one(
    env_kwargs: dict,
    frames: int,
    birds: int,
    seed: int,
    test_games: int = 0,
    test_kwargs: dict | None = None,
    agent: dict | None = None,
) -> dict:
    """Train the thesis' DQN (with ``agent`` overrides) for ``frames`` frames on ``birds`` games of
    ``FlappyVectorEnv(**env_kwargs)`` at once (:func:`train_agent`); then test the final greedy policy on
    ``test_games`` games with ``test_kwargs`` (default: the training configuration with random pipes).

    Returns :func:`session_record`: the training durations in the order the games ended, the test durations,
    the frames and the CPU seconds of training.
    """
    with torch_settings():
        learner, history = train_agent(env_kwargs, frames, birds, seed, agent)
        tested = np.zeros(0, dtype=np.int64)
        if test_games:
            kwargs = {**env_kwargs, "pipes": "random", **(test_kwargs or {})}
            tested = test_durations(learner, test_games, seed=10_000 + seed, **kwargs)
    return session_record(history, tested)


__all__ = ["DURATION_REWARDS", "THESIS_DQN", "run_one", "session_record", "test_durations", "train_agent"]
