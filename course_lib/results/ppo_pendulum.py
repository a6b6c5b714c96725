"""Lesson 09's ablation: GAE's lambda (0, 0.95, 1) for PPO on ``Pendulum-v1``, five seeds per value.

``python -m course_lib.results make ppo_pendulum`` runs :data:`EXPERIMENT` (:data:`CELLS` x :data:`SEEDS` seeds of
:func:`run_one`) and writes ``pendulum.json``; :data:`REPORT` is its README's lab report.
"""

from __future__ import annotations

from pathlib import Path

import gymnasium as gym
import numpy as np

from course_lib.agents.ppo import PPO
from course_lib.results.grid import curves, eval_returns
from course_lib.results.protocol import (Experiment, config_grid, config_results, history_lists, one_torch_thread,
                                        summary_rows)
from course_lib.training import train

ENV_ID = "Pendulum-v1"
SEEDS = 5
STEPS = 100_000
EVAL_EVERY = 5000
EVAL_EPISODES = 5
BASE = dict(gamma=0.9, learning_rate=1e-3, n_steps=1024)
CELLS = {
    "lambda=0": dict(gae_lambda=0.0),
    "lambda=0.95": dict(gae_lambda=0.95),
    "lambda=1": dict(gae_lambda=1.0),
}
METRICS = ("approx_kl", "clip_fraction", "explained_variance")


def configs(**overrides) -> dict[str, dict]:
    """Each cell's PPOConfig fields: :data:`BASE`, then ``overrides`` (a quick run's sizes), then the
    cell's."""
    return {name: {**BASE, **overrides, **cell} for name, cell in CELLS.items()}


def run_one(
    config: dict, seed: int, steps: int, eval_every: int = EVAL_EVERY, eval_episodes: int = EVAL_EPISODES
) -> dict:
    """One PPO run on Pendulum (the grid's task): its episode curve, greedy evaluations and update metrics."""
    with one_torch_thread():
        env = gym.make(ENV_ID)
        agent = PPO(
            env.observation_space.shape[0], env.action_space.low, env.action_space.high, seed=seed, **config
        )
        evaluation = gym.vector.SyncVectorEnv([lambda: gym.make(ENV_ID) for _ in range(eval_episodes)])
        history = train(
            agent,
            env,
            steps,
            seed=seed,
            eval_env=evaluation,
            eval_every=eval_every,
            eval_episodes=eval_episodes,
        )
    return history_lists(history, "episode_returns", "episode_end_steps", "eval_steps", "eval_returns",
                         "update_steps", *METRICS, digits={"episode_returns": 3, "eval_returns": 3,
                                                           **{name: 5 for name in METRICS}})


def run_grid(
    cells: dict[str, dict],
    seeds: list[int],
    steps: int,
    cache_dir: str | Path | None = None,
    eval_every: int = EVAL_EVERY,
    eval_episodes: int = EVAL_EPISODES,
    **options,
) -> dict:
    """Every cell for every seed (cached in ``cache_dir`` if given; ``options`` go to
    :func:`course_lib.results.grid.run_grid`); returns the results file's contents."""
    sizes = dict(steps=steps, eval_every=eval_every, eval_episodes=eval_episodes)
    runs = config_grid(run_one, cells, seeds, **sizes).run(cache_dir, **options)
    return config_results(runs, cells, seeds, ENV_ID, **sizes)


SIZES = dict(steps=STEPS, eval_every=EVAL_EVERY, eval_episodes=EVAL_EPISODES)
REPORT = f"""\
PPO with the shared settings `BASE` and each value of GAE's lambda, {SEEDS} seeds of {STEPS} steps each: every
episode's return, a greedy evaluation of {EVAL_EPISODES} episodes every {EVAL_EVERY} steps, and the per-update
approximate KL, clip fraction and explained variance of the value function.

The shared settings are PPOConfig's defaults (the humanoid thesis' Table A.3) except three, close to the tuning
that the RL Baselines3 Zoo publishes for this task: the discount 0.9 (a swing-up pays off within a few dozen
steps), the Adam step 1e-3 and 1024 steps per rollout. lambda = 0 makes the advantage the one-step TD error
r + gamma V(s') - V(s); lambda = 1 makes it the discounted return minus V(s), bootstrapped only where a rollout or
a time limit cuts the episode.

The runs were made again on 24 Dec 2026: those of 15 Dec no longer gave their own bytes under the library versions
installed since (torch, numpy, gymnasium), and only 6 of their 15 cache files had been committed; each cache file
records its own date, host and CPU time."""

EXPERIMENT = Experiment(
    "ppo_pendulum",
    grids=lambda: [config_grid(run_one, configs(), range(SEEDS), **SIZES)],
    summarize=lambda runs: {"pendulum.json": config_results(runs, configs(), range(SEEDS), ENV_ID, **SIZES)},
    records=lambda: {"seeds": f"0..{SEEDS - 1}", "steps per run": STEPS, "environment": ENV_ID, "torch": "1 thread"},
    report=REPORT,
)


def summary(results: dict, last: int = 4) -> list[dict]:
    """Per cell, the mean over seeds and the 95% CI half-width of: the mean of the last ``last`` evaluations
    (``final``), the mean of all evaluations (``area``: the area under the curve, a measure of speed), and the
    mean explained variance of the value function over the run."""
    return summary_rows(results["runs"], {
        "final": lambda runs: eval_returns(runs)[:, -last:].mean(axis=1),
        "area": lambda runs: eval_returns(runs).mean(axis=1),
        "explained_variance": lambda runs: [np.mean(run["explained_variance"]) for run in runs],
    })


def results_file() -> Path:
    return EXPERIMENT.file("pendulum.json")


def load(path: Path | None = None) -> dict:
    return EXPERIMENT.load("pendulum.json", path)


__all__ = [
    "BASE",
    "CELLS",
    "ENV_ID",
    "EXPERIMENT",
    "REPORT",
    "SEEDS",
    "STEPS",
    "configs",
    "curves",
    "load",
    "results_file",
    "run_grid",
    "run_one",
    "summary",
]
