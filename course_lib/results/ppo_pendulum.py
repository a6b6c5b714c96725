"""Lesson 09's ablation: GAE's lambda (0, 0.95, 1) for PPO on ``Pendulum-v1``, five seeds per value.

``python -m course_lib.results make ppo_pendulum`` trains PPO with the shared settings :data:`BASE` and each
value of :data:`CELLS` for :data:`SEEDS` seeds of :data:`STEPS` steps, on Ray, and writes ``pendulum.json``:
every episode's return, a greedy evaluation of :data:`EVAL_EPISODES` episodes every :data:`EVAL_EVERY` steps,
and the per-update approximate KL, clip fraction and explained variance of the value function.

The shared settings are PPOConfig's defaults (the thesis' Table A.3) except three, close to the tuning that
the RL Baselines3 Zoo publishes for this task: the discount 0.9 (a swing-up pays off within a few dozen
steps), the Adam step 1e-3 and 1024 steps per rollout. lambda = 0 makes the advantage the one-step TD error
``r + gamma V(s') - V(s)``; lambda = 1 makes it the discounted return minus ``V(s)``, bootstrapped only where
a rollout or a time limit cuts the episode.
"""

from __future__ import annotations

import json
from pathlib import Path

import gymnasium as gym
import numpy as np
import torch

from course_lib.agents.ppo import PPO
from course_lib.metrics import mean_ci
from course_lib.results import RESULTS_DIR, grid
from course_lib.results.grid import curves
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
    threads = torch.get_num_threads()
    torch.set_num_threads(1)
    try:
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
    finally:
        torch.set_num_threads(threads)
    return {
        "episode_returns": [round(r, 3) for r in history.episode_returns.tolist()],
        "episode_end_steps": history.episode_end_steps.tolist(),
        "eval_steps": history.eval_steps.tolist(),
        "eval_returns": [round(r, 3) for r in history.eval_returns.tolist()],
        "update_steps": history.update_steps.tolist(),
        **{name: [round(v, 5) for v in history.metrics[name].tolist()] for name in METRICS},
    }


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
    runs = grid.run_cells(
        run_one, cells, seeds,
        lambda name, config, seed: dict(
            config=config, seed=seed, steps=steps, eval_every=eval_every, eval_episodes=eval_episodes
        ),
        cache_dir, **options,
    )
    return {
        "env_id": ENV_ID,
        "steps": steps,
        "seeds": list(seeds),
        "eval_every": eval_every,
        "eval_episodes": eval_episodes,
        "configs": cells,
        "runs": runs,
    }


def make(out_dir: Path, **options) -> dict:
    """Run (or resume) the grid, caching each run under ``out_dir/runs/``, and write ``pendulum.json``."""
    cache_dir = options.pop("cache_dir", None) or Path(out_dir) / "runs"
    results = run_grid(configs(), list(range(SEEDS)), STEPS, cache_dir, **options)
    (Path(out_dir) / "pendulum.json").write_text(json.dumps(results, indent=1), encoding="utf-8")
    return {
        "seeds": f"0..{SEEDS - 1}",
        "steps per run": STEPS,
        "environment": ENV_ID,
        "torch": "1 thread",
        "runs": grid.timing_summary(cache_dir),
    }


def summary(results: dict, last: int = 4) -> list[dict]:
    """Per cell, the mean over seeds and the 95% CI half-width of: the mean of the last ``last`` evaluations
    (``final``), the mean of all evaluations (``area``: the area under the curve, a measure of speed), and the
    mean explained variance of the value function over the run."""
    rows = []
    for name, runs in results["runs"].items():
        _, returns = curves(results, name)
        row = {"name": name, "seeds": len(runs)}
        per_seed = {
            "final": returns[:, -last:].mean(axis=1),
            "area": returns.mean(axis=1),
            "explained_variance": np.array([np.mean(run["explained_variance"]) for run in runs]),
        }
        for measure, values in per_seed.items():
            mean, half = mean_ci(values)
            row[measure], row[f"{measure}_ci"] = float(mean), float(half)
        rows.append(row)
    return rows


def results_file() -> Path:
    return RESULTS_DIR / "ppo_pendulum" / "pendulum.json"


def load(path: Path | None = None) -> dict:
    return json.loads(Path(path or results_file()).read_text(encoding="utf-8"))


__all__ = [
    "BASE",
    "CELLS",
    "ENV_ID",
    "SEEDS",
    "STEPS",
    "configs",
    "curves",
    "load",
    "make",
    "results_file",
    "run_grid",
    "run_one",
    "summary",
]
