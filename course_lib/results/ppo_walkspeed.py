"""Lesson 09's full-size experiment: PPO on the humanoid's constant-speed walker,
``course/HumanoidWalkSpeed-v0``, the warm-up task of the humanoid racing thesis (Muzio, "Deep Reinforcement
Learning Applied to Humanoid Robots", 2017, section 6.1, Figures 6.1 and 6.2: one PPO run of 10^6 steps).

``python -m course_lib.results make ppo_walkspeed`` runs :data:`EXPERIMENT` (:data:`SEEDS` seeds of
:func:`run_one`) and writes ``walkspeed.json`` and each seed's final policy ``policy_seed<S>.pt``
(:func:`walker_experiment`, which :mod:`course_lib.results.trpo_walkspeed` shares); :data:`REPORT` is its
README's lab report.
"""

from __future__ import annotations

from pathlib import Path

import gymnasium as gym
import numpy as np

from course_lib.agents.ppo import PPO, GaussianPolicy, RolloutAgent
from course_lib.checkpoints import pack_weights, read_weights, unpack_weights
from course_lib.results.grid import Grid
from course_lib.results.protocol import Experiment, history_lists, one_torch_thread
from course_lib.training import evaluate, rollout, train

ENV_ID = "course/HumanoidWalkSpeed-v0"
SEEDS = 3
STEPS = 500_000
EVAL_EVERY = 50_000
EVAL_EPISODES = 2
TRACE_STEPS = 600  # the speed trace of the final greedy policy: 600 steps = 9.6 s
CHECK_STEPS = 200  # the short re-evaluation a test repeats on the shipped policies
CONFIG: dict = {}  # the thesis' settings are PPOConfig's defaults


def speed_trace(policy, seed: int, steps: int) -> dict:
    """The greedy policy's commanded speed ``u_x`` and measured speed ``v_x`` over the first ``steps`` steps
    of one episode (from ``reset(seed=seed)``), and the reward collected."""
    env = gym.make(ENV_ID)
    episode = rollout(policy, env, seed, max_steps=steps, record=("observations", "actions"))
    env.close()
    return {"u_x": episode.actions[:, 0].tolist(), "v_x": episode.observations[1:, 0].tolist(),
            "reward": episode.total}


def train_walker(agent_class: type[RolloutAgent], seed: int, steps: int, config: dict) -> dict:
    """One run of ``agent_class`` (:class:`~course_lib.agents.ppo.PPO` or
    :class:`~course_lib.agents.trpo.TRPO`) on the walker: its episode curve, evaluations, speed trace and
    final policy (base64)."""
    with one_torch_thread():
        env = gym.make(ENV_ID)
        agent = agent_class(1, env.action_space.low, env.action_space.high, seed=seed, **config)
        history = train(
            agent,
            env,
            steps,
            seed=seed,
            eval_env=gym.make(ENV_ID),
            eval_every=EVAL_EVERY,
            eval_episodes=EVAL_EPISODES,
        )
        return {
            **history_lists(history, "episode_returns", "episode_lengths", "episode_end_steps", "eval_steps",
                            "eval_returns"),
            "trace": speed_trace(agent.policy, seed=10_000 + seed, steps=TRACE_STEPS),
            "check_reward": speed_trace(agent.policy, seed=20_000 + seed, steps=CHECK_STEPS)["reward"],
            "policy_state": pack_weights(agent.policy),
        }


def run_one(seed: int, steps: int, config: dict) -> dict:
    """One PPO run (the grid's task), see :func:`train_walker`."""
    return train_walker(PPO, seed, steps, config)


def walker_grid(task, config: dict, seeds: int = SEEDS, steps: int = STEPS) -> Grid:
    """Run ``"seed=S"`` is ``task(seed=S, steps=steps, config=config)``, for S in ``0 .. seeds - 1``."""
    return Grid(task, {"walker": config}, range(seeds),
                lambda name, cell, seed: dict(seed=seed, steps=steps, config=cell), key="seed={seed}")


def runs(seeds: int = SEEDS, steps: int = STEPS, **overrides) -> dict[str, dict]:
    """The grid's runs: ``"seed=S"`` -> :func:`run_one`'s arguments."""
    return walker_grid(run_one, {**CONFIG, **overrides}, seeds, steps).runs()


def walker_files(runs: dict[str, list[dict]], config: dict) -> dict:
    """``walkspeed.json`` (the settings and every run, its policy left out) and each run's final policy as
    ``policy_seed<S>.pt``."""
    results = {
        "env_id": ENV_ID,
        "steps": STEPS,
        "seeds": list(range(SEEDS)),
        "eval_every": EVAL_EVERY,
        "eval_episodes": EVAL_EPISODES,
        "config": config,
        "runs": {},
    }
    policies = {}
    for seed, run in enumerate(runs.get("walker", [])):
        run = dict(run)
        policies[f"policy_seed{seed}.pt"] = unpack_weights(run.pop("policy_state"))
        results["runs"][f"seed={seed}"] = run
    return {**policies, "walkspeed.json": results}


def walker_experiment(name: str, task, config: dict, report: str) -> Experiment:
    """The walker grid of ``task`` (a ``run_one``) at ``config``: :data:`SEEDS` seeds of :data:`STEPS` steps,
    written by :func:`walker_files`."""
    return Experiment(
        name,
        grids=lambda: [walker_grid(task, config)],
        summarize=lambda runs: walker_files(runs, config),
        records=lambda: {"seeds": f"0..{SEEDS - 1}", "steps per run": STEPS, "environment": ENV_ID},
        report=report,
    )


REPORT = f"""\
PPO with the thesis' settings (Table A.3: 2048 steps per batch, 10 epochs, minibatch 64, GAE lambda 0.95, Adam
3e-4, gamma 0.99), {SEEDS} seeds of {STEPS} steps each: every episode's return and length, a greedy evaluation of
{EVAL_EPISODES} episodes every {EVAL_EVERY} steps, the final policy's speed trace over {TRACE_STEPS} steps and
the return of a {CHECK_STEPS}-step check episode that a test replays on the shipped policies."""

EXPERIMENT = walker_experiment("ppo_walkspeed", run_one, CONFIG, REPORT)


def results_file() -> Path:
    return EXPERIMENT.file("walkspeed.json")


def load(path: Path | None = None) -> dict:
    return EXPERIMENT.load("walkspeed.json", path)


def load_policy(seed: int) -> GaussianPolicy:
    """The final policy of run ``seed``, ready to act."""
    env = gym.make(ENV_ID)
    policy = GaussianPolicy(1, env.action_space.low, env.action_space.high)
    env.close()
    policy.load_state_dict(read_weights(results_file().with_name(f"policy_seed{seed}.pt")))
    return policy


def greedy_returns(policy, episodes: int, seed: int) -> np.ndarray:
    """Full-episode greedy returns of ``policy`` (the lesson's check of a loaded policy)."""
    return evaluate(policy, gym.make(ENV_ID), episodes, seed=seed)


__all__ = [
    "CONFIG",
    "EXPERIMENT",
    "REPORT",
    "SEEDS",
    "STEPS",
    "load",
    "load_policy",
    "results_file",
    "run_one",
    "runs",
    "speed_trace",
    "train_walker",
    "walker_experiment",
    "walker_files",
    "walker_grid",
]
