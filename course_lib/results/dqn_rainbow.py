"""Lesson 05's full-size experiment: a Rainbow-style ablation of four DQN extensions on CartPole-v1 (after
Hessel et al. 2018, "Rainbow: Combining Improvements in Deep Reinforcement Learning").

``python -m course_lib.results make dqn_rainbow`` runs :data:`EXPERIMENT` (:func:`configs` x :data:`SEEDS`
seeds of :func:`~course_lib.results.dqn_cartpole.run_one`) and writes ``rainbow.json``; :data:`REPORT` is its
README's lab report.
"""

from __future__ import annotations

from pathlib import Path

from course_lib import compare
from course_lib.compare import Claim
from course_lib.results.dqn_cartpole import CARTPOLE_BASE, curves, experiment, load, run_grid, summary

SEEDS = 5
STEPS = 30_000
BASE = {**CARTPOLE_BASE, "learning_rate": 5e-4, "buffer_size": 30_000, "per_beta_steps": STEPS}
ALL_FOUR = dict(double=True, dueling=True, prioritized=True, n_step=3)
EXTENSIONS = {
    "Double": dict(double=False),
    "dueling": dict(dueling=False),
    "PER": dict(prioritized=False),
    "n-step": dict(n_step=1),
}


# Hessel et al.'s findings as the Flappy Bird thesis (Section 2, "Rainbow DQN") summarises their Figure 3:
# (finding, configuration a, configuration b, the claim about a against b)
FINDINGS = [
    ("the combination beats plain DQN", "all four", "DQN", Claim("higher")),  # "significantly outperforms"
    ("removing prioritised replay hurts", "all four", "all but PER", Claim("higher", significant=False)),
    ("removing multi-step returns hurts", "all four", "all but n-step", Claim("higher", significant=False)),
    ("removing dueling hurts", "all four", "all but dueling", Claim("higher", significant=False)),
    ("removing Double changes little", "all four", "all but Double", Claim("none")),
]


def area(results: dict, name: str):
    """Each run's mean over all its evaluations: the area under its learning curve (how fast it learns)."""
    return curves(results, name)[1].mean(axis=1)


def comparison(results: dict) -> list[dict]:
    """Each finding of :data:`FINDINGS` judged by :mod:`course_lib.compare` on the area under each run's learning
    curve (Rainbow's ablation compares whole curves), with Holm over the table: ``finding`` and ``verdict``."""
    verdicts = compare.compare_table([(claim, area(results, a), area(results, b)) for _, a, b, claim in FINDINGS])
    return [{"finding": finding, "verdict": verdict} for (finding, *_), verdict in zip(FINDINGS, verdicts)]


def configs(**overrides) -> dict[str, dict]:
    """Plain DQN, all four extensions, and all four minus each one; ``overrides`` change the shared fields."""
    base = {**BASE, **overrides}
    grid = {"DQN": dict(base), "all four": {**base, **ALL_FOUR}}
    for name, removal in EXTENSIONS.items():
        grid[f"all but {name}"] = {**base, **ALL_FOUR, **removal}
    return grid


REPORT = f"""\
Plain DQN, DQN with all four extensions (Double DQN, dueling head, prioritised replay, 3-step returns), and the
combination with each extension removed in turn, {SEEDS} seeds of {STEPS} environment steps each, a greedy
evaluation of 10 episodes every 1500 steps. Rainbow's other two components (distributional values, noisy
networks) are beyond this course. Every run also records its mean predicted value Q(s, a) against the discounted
return it actually obtains from the same states.
The runs were made again on 24 Dec 2026, because those of 12 Dec no longer gave their own bytes under the library
versions installed since (torch, numpy, gymnasium); each cache file records its own date, host and CPU time."""

EXPERIMENT = experiment("dqn_rainbow", "rainbow.json", configs(), SEEDS, STEPS, eval_every=1500, report=REPORT)


def results_file() -> Path:
    return EXPERIMENT.file("rainbow.json")


__all__ = ["ALL_FOUR", "BASE", "EXPERIMENT", "FINDINGS", "REPORT", "area", "comparison", "configs", "curves",
           "load", "results_file", "run_grid", "summary"]
