"""Lesson 04's full-size experiment: the replay / target-network ablation of Mnih et al. (2015, "Human-level
control through deep reinforcement learning", Extended Data Table 3), in miniature on CartPole-v1.

``python -m course_lib.results make dqn_ablation`` trains the four cells {replay on, off} x {target network
on, off} for :data:`SEEDS` seeds of :data:`STEPS` environment steps each and writes ``ablation.json``. Every
cell uses the same hyper-parameters (:data:`BASE`); "no replay" learns from each transition once, as it
arrives (batch of one), and "no target" bootstraps from the online network itself.
"""

from __future__ import annotations

from pathlib import Path

from course_lib.results import RESULTS_DIR
from course_lib.results.dqn_cartpole import CARTPOLE_BASE, curves, load, make_result, run_grid, summary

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


def configs(**overrides) -> dict[str, dict]:
    """The four cells' DQNConfig fields; ``overrides`` change the shared ones (e.g. a quick run's sizes)."""
    return {name: {**BASE, **overrides, **cell} for name, cell in CELLS.items()}


def make(out_dir: Path, **options) -> dict:
    """Run (or resume) the grid and write ``ablation.json`` (see
    :func:`~course_lib.results.dqn_cartpole.make_result`)."""
    return make_result(out_dir, "ablation.json", configs(), SEEDS, STEPS, eval_every=2500, **options)


def results_file() -> Path:
    return RESULTS_DIR / "dqn_ablation" / "ablation.json"


__all__ = [
    "BASE",
    "CELLS",
    "NATURE_TABLE",
    "configs",
    "curves",
    "load",
    "make",
    "results_file",
    "run_grid",
    "summary",
]
