"""Lesson 04's full-size experiment: the replay / target-network ablation of Mnih et al. (2015, "Human-level
control through deep reinforcement learning", Extended Data Table 3), in miniature on CartPole-v1.

``python -m course_lib.results make dqn_ablation`` runs :data:`EXPERIMENT` (:data:`CELLS` x :data:`SEEDS`
seeds of :func:`~course_lib.results.dqn_cartpole.run_one`) and writes ``ablation.json``; :data:`REPORT` is
its README's lab report.
"""

from __future__ import annotations

from pathlib import Path

from course_lib import compare
from course_lib.compare import Claim
from course_lib.results.dqn_cartpole import CARTPOLE_BASE, curves, experiment, load, run_grid, summary

SEEDS = 5
STEPS = 50_000
BASE = dict(CARTPOLE_BASE)
CELLS = {
    "replay + target": dict(replay=True, target_update="hard"),
    "replay, no target": dict(replay=True, target_update="none"),
    "no replay, target": dict(replay=False, batch_size=1, target_update="hard"),
    "neither": dict(replay=False, batch_size=1, target_update="none"),
}

# Extended Data Table 3 of Mnih et al. (2015), as quoted in the lecture slides "Introduction to Deep
# Reinforcement Learning" (ATR Computational Neuroscience Labs): highest average score over 10 M frames.
NATURE_TABLE = {
    "Breakout": (316.8, 240.7, 10.2, 3.2),
    "Enduro": (1006.3, 831.4, 141.9, 29.1),
    "River Raid": (7446.6, 4102.8, 2867.7, 1453.0),
    "Seaquest": (2894.4, 822.6, 1003.0, 275.8),
    "Space Invaders": (1088.9, 826.3, 373.2, 302.0),
}


# the table's columns in the order of CELLS; each finding compares neighbouring columns, a over b
FINDINGS = [("replay + target", "replay, no target"), ("replay, no target", "no replay, target"),
            ("no replay, target", "neither")]


def paper_claim(a: str, b: str) -> tuple[Claim, int]:
    """The table's claim about cell a against cell b: the direction most of its games show (the paper reports
    no test, so a direction only) and in how many games a scored higher."""
    i, j = list(CELLS).index(a), list(CELLS).index(b)
    higher = sum(scores[i] > scores[j] for scores in NATURE_TABLE.values())
    return Claim("higher" if 2 * higher > len(NATURE_TABLE) else "lower", significant=False), higher


def comparison(results: dict) -> list[dict]:
    """Each finding of :data:`FINDINGS` judged by :mod:`course_lib.compare` on the paper's measure, each run's best
    evaluation, with Holm over the table: ``finding``, ``paper`` (in how many games a scored higher) and the
    ``verdict``."""
    best = {name: curves(results, name)[1].max(axis=1) for name in CELLS}
    claims = [paper_claim(a, b) for a, b in FINDINGS]
    verdicts = compare.compare_table([(claim, best[a], best[b]) for (a, b), (claim, _) in zip(FINDINGS, claims)])
    return [{"finding": f"{a} {'>' if claim.direction == 'higher' else '<'} {b}",
             "paper": f"in {higher} of {len(NATURE_TABLE)} games", "verdict": verdict}
            for (a, b), (claim, higher), verdict in zip(FINDINGS, claims, verdicts)]


def configs(**overrides) -> dict[str, dict]:
    """The four cells' DQNConfig fields; ``overrides`` change the shared ones (e.g. a quick run's sizes)."""
    return {name: {**BASE, **overrides, **cell} for name, cell in CELLS.items()}


REPORT = f"""\
The four cells {{replay on, off}} x {{target network on, off}}, {SEEDS} seeds of {STEPS} environment steps each,
a greedy evaluation of 10 episodes every 2500 steps. Every cell uses the same hyper-parameters (`BASE`); "no
replay" learns from each transition once, as it arrives (batch of one), and "no target" bootstraps from the
online network itself.
The runs were made again on 24 Dec 2026, because those of 12 Dec no longer gave their own bytes under the library
versions installed since (torch, numpy, gymnasium); each cache file records its own date, host and CPU time."""

EXPERIMENT = experiment("dqn_ablation", "ablation.json", configs(), SEEDS, STEPS, eval_every=2500, report=REPORT)


def results_file() -> Path:
    return EXPERIMENT.file("ablation.json")


__all__ = [
    "BASE",
    "CELLS",
    "FINDINGS",
    "NATURE_TABLE",
    "comparison",
    "EXPERIMENT",
    "REPORT",
    "configs",
    "curves",
    "load",
    "paper_claim",
    "results_file",
    "run_grid",
    "summary",
]
