"""DQN runs on CartPole-v1 that lessons 04 and 05 plot: the task, the grid and the summaries their result
makers (``dqn_ablation``, ``dqn_rainbow``) share.

Each run (:func:`run_one`) trains ``DQN(**config)`` for one seed, evaluates its greedy policy every
``eval_every`` environment steps (``eval_episodes`` episodes), and at the end compares its value estimates
with the returns it actually obtains (:func:`value_check`). A grid is every configuration for every seed
(:func:`course_lib.results.protocol.config_grid`), and :func:`experiment` is what each maker declares.
"""

from __future__ import annotations

import json
from pathlib import Path

import gymnasium as gym
import numpy as np

from course_lib.agents.dqn import DQN
from course_lib.results.grid import curves, eval_returns
from course_lib.results.protocol import (Experiment, config_grid, config_results, history_lists, one_torch_thread,
                                        summary_rows)
from course_lib.returns import discounted_cumsum
from course_lib.training import rollout, train

ENV_ID = "CartPole-v1"

# The DQN settings the CartPole result makers share (lesson 04's values); each maker overrides what differs.
CARTPOLE_BASE = dict(
    hidden=(64, 64),
    learning_rate=1e-3,
    batch_size=64,
    buffer_size=50_000,
    learning_starts=1000,
    train_freq=1,
    gradient_steps=1,
    target_update_interval=500,
    epsilon_start=1.0,
    epsilon_end=0.05,
    epsilon_steps=10_000,
    gamma=0.99,
)


def torch_settings():
    """One torch thread and denormals flushed to zero while a run trains (restored afterwards;
    :func:`~course_lib.results.protocol.one_torch_thread`): small networks are fastest on one thread, and
    flushing avoids the slow arithmetic of the denormal numbers that Adam's tiny second moments become."""
    return one_torch_thread(flush_denormal=True)


def value_check(agent: DQN, env: gym.Env, episodes: int = 5, first_steps: int = 100, seed: int = 0) -> dict:
    """Mean predicted value ``Q(s_t, a_t)`` against the mean discounted return actually obtained from ``s_t``,
    over the first ``first_steps`` steps of ``episodes`` greedy episodes (van Hasselt, Guez & Silver 2016,
    Fig. 3).

    The realised return is cut where the episode ends.
    For a time-limited task that slightly underestimates the true value (by at most
    ``gamma ** (limit - first_steps)`` times the value), so a predicted value far above it is overestimation.
    """
    predicted, realised = [], []
    for episode in range(episodes):
        played = rollout(agent, env, seed + episode, record=("observations", "actions"))
        states = zip(played.observations[:first_steps], played.actions[:first_steps])
        predicted += [float(agent.q_values(obs)[0][action]) for obs, action in states]
        realised += list(discounted_cumsum(played.rewards.tolist(), agent.config.gamma)[:first_steps])
    return {"predicted": float(np.mean(predicted)), "actual": float(np.mean(realised))}


def run_one(config: dict, seed: int, steps: int, env_id: str, eval_every: int, eval_episodes: int) -> dict:
    """One training run of ``DQN(**config)``: its evaluation curve and value check (the grid's task)."""
    with torch_settings():
        env = gym.make(env_id)
        agent = DQN(env.observation_space.shape[0], env.action_space.n, seed=seed, **config)
        evaluation = gym.vector.SyncVectorEnv(
            [lambda: gym.make(env_id) for _ in range(min(eval_episodes, 10))]
        )
        history = train(
            agent,
            env,
            steps,
            seed=seed,
            eval_env=evaluation,
            eval_every=eval_every,
            eval_episodes=eval_episodes,
        )
        return {
            **history_lists(history, "eval_steps", "eval_returns"),
            **value_check(agent, gym.make(env_id), seed=10_000 + seed),
        }


def run_grid(
    configs: dict[str, dict],
    seeds: list[int],
    steps: int,
    cache_dir: str | Path | None = None,
    env_id: str = ENV_ID,
    eval_every: int = 2500,
    eval_episodes: int = 10,
    **options,
) -> dict:
    """Every configuration (a dict of :class:`~course_lib.agents.dqn.DQNConfig` fields) for every seed of
    :func:`run_one`, cached in ``cache_dir`` if given; ``options`` go to
    :func:`course_lib.results.grid.run_grid` (backend, cpus, address, progress). Returns the results file's
    contents (:func:`course_lib.results.protocol.config_results`)."""
    sizes = dict(steps=steps, env_id=env_id, eval_every=eval_every, eval_episodes=eval_episodes)
    runs = config_grid(run_one, configs, seeds, **sizes).run(cache_dir, **options)
    return config_results(runs, configs, seeds, **sizes)


def experiment(
    name: str, filename: str, configs: dict[str, dict], seeds: int, steps: int, eval_every: int, report: str
) -> Experiment:
    """A CartPole DQN maker's experiment: ``configs`` x seeds ``0 .. seeds - 1`` of :func:`run_one` (10
    evaluation episodes every ``eval_every`` steps), written to ``filename``
    (:func:`course_lib.results.protocol.config_results`)."""
    sizes = dict(steps=steps, env_id=ENV_ID, eval_every=eval_every, eval_episodes=10)
    return Experiment(
        name,
        grids=lambda: [config_grid(run_one, configs, range(seeds), **sizes)],
        summarize=lambda runs: {filename: config_results(runs, configs, range(seeds), **sizes)},
        records=lambda: {
            "seeds": f"0..{seeds - 1}",
            "steps per run": steps,
            "environment": ENV_ID,
            "torch": "1 thread, denormals flushed to zero",
        },
        report=report,
    )


def summary(results: dict, last: int = 4) -> list[dict]:
    """Per configuration: mean and 95% CI half-width over seeds of the best evaluation return (the Nature
    table's measure), of the mean of the last ``last`` evaluations, and the mean value check."""
    return summary_rows(
        results["runs"],
        {"best": lambda runs: eval_returns(runs).max(axis=1),
         "final": lambda runs: eval_returns(runs)[:, -last:].mean(axis=1)},
        means=("predicted", "actual"),
    )


def load(path: Path) -> dict:
    return json.loads(Path(path).read_text(encoding="utf-8"))


__all__ = [
    "CARTPOLE_BASE",
    "ENV_ID",
    "curves",
    "experiment",
    "load",
    "run_grid",
    "run_one",
    "summary",
]
