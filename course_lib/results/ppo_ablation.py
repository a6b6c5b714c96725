"""Lesson 09's ablation of PPO's four switches on ``Pendulum-v1``: each one flipped from the course's setting.

``python -m course_lib.results make ppo_ablation`` runs :data:`EXPERIMENT`: PPO with the lambda grid's shared
settings (:data:`course_lib.results.ppo_pendulum.BASE`, GAE lambda 0.95) as the ``course default`` cell and, in
one cell each, with one switch of :data:`CELLS` flipped, for :data:`SEEDS` seeds of
:data:`~course_lib.results.ppo_pendulum.STEPS` steps (:func:`ablation_grid`), and writes ``ablation.json`` in the
lambda grid's format (:func:`assemble`), which the same functions read
(:func:`course_lib.results.ppo_pendulum.summary`, :func:`~course_lib.results.grid.curves`). The default cell's
runs have the lambda grid's ``lambda=0.95`` params, so its cache files are copies of that grid's. :data:`REPORT`,
the README's lab report, says what the lesson expected of each switch before the runs (:data:`EXPECTED`).
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from course_lib.compare import Claim, compare_findings
from course_lib.results import grid, ppo_pendulum
from course_lib.results.grid import Grid
from course_lib.results.protocol import Experiment

SEEDS = 5
DEFAULT = "course default"
CELLS = {
    DEFAULT: {},
    "value clipping on": dict(clip_range_vf=0.2),
    "entropy bonus 0.01": dict(entropy_coef=0.01),
    "advantage normalisation off": dict(normalize_advantages=False),
    "observation normalisation on": dict(normalize_obs=True),
}
EXPECTED = {
    "value clipping on": Claim("lower"),
    "entropy bonus 0.01": Claim("none"),
    "advantage normalisation off": Claim("lower"),
    "observation normalisation on": Claim("none"),
}
"""The claim of each flipped cell against the course default (its returns "lower", or "none": no difference)."""
LAST = 4
"""The final return of a run is the mean of its last :data:`LAST` greedy evaluations (as in the lambda grid)."""
MEASURES = {"final": "final return", "area": "mean return over the run"}


def configs(**overrides) -> dict[str, dict]:
    """Each cell's PPOConfig fields: the lambda grid's :data:`~course_lib.results.ppo_pendulum.BASE` with GAE
    lambda 0.95, then ``overrides`` (a quick run's sizes), then the cell's switch."""
    return {name: {**ppo_pendulum.BASE, "gae_lambda": 0.95, **overrides, **cell} for name, cell in CELLS.items()}


def ablation_grid() -> Grid:
    """The grid, run ``"NAME seed=S"`` (:func:`course_lib.results.ppo_pendulum.run_one` of cell NAME's
    :func:`configs`), seed by seed (seed 0 of every cell first): a grid stopped part-way has about as many seeds
    in every cell."""
    return Grid(ppo_pendulum.run_one, configs(), range(SEEDS),
                lambda name, config, seed: dict(config=config, seed=seed, steps=ppo_pendulum.STEPS,
                                                eval_every=ppo_pendulum.EVAL_EVERY,
                                                eval_episodes=ppo_pendulum.EVAL_EPISODES),
                by_seed=True)


def grid_runs() -> dict[str, dict]:
    """Every run of the grid, ``"NAME seed=S"`` -> its arguments, in the order they start (:func:`ablation_grid`)."""
    return ablation_grid().runs()


def assemble(found: dict[str, dict]) -> dict:
    """The results file's contents from the runs ``found`` (key -> result): per cell, its runs in seed order
    and the seeds they are (``seeds``); a cell with no run yet is left out."""
    cells = configs()
    seeds = {name: [s for s in range(SEEDS) if f"{name} seed={s}" in found] for name in cells}
    return {
        "env_id": ppo_pendulum.ENV_ID,
        "steps": ppo_pendulum.STEPS,
        "eval_every": ppo_pendulum.EVAL_EVERY,
        "eval_episodes": ppo_pendulum.EVAL_EPISODES,
        "configs": {name: cells[name] for name in cells if seeds[name]},
        "seeds": {name: seeds[name] for name in cells if seeds[name]},
        "runs": {name: [found[f"{name} seed={s}"] for s in seeds[name]] for name in cells if seeds[name]},
    }


PROVENANCE = (
    "all on 2026-12-24: the flipped cells' seeds 0-1 by grid.run_grid in two local processes (Ray could not start "
    "at load 30-70), seeds 2-4 by `make ppo_ablation --cpus 2` on Ray; the default cell's seeds 0-4 by the same "
    "command later that day, their results equal to ppo_pendulum's lambda=0.95 runs (the same params) made the "
    "same day; each cache file records its own date, host and times"
)


def ablation_files(cells: dict[str, list[dict]]) -> dict:
    """``ablation.json`` (:func:`assemble`) from the grid's finished cells (``cells`` as
    :meth:`Grid.by_cell <course_lib.results.grid.Grid.by_cell>` gives them)."""
    found = {f"{name} seed={seed}": run for name, runs in cells.items() for seed, run in zip(range(SEEDS), runs)}
    return {"ablation.json": assemble(found)}


REPORT = """\
What the lesson expected of each switch before the runs (`EXPECTED`, the claims the lesson's comparison judges):

- value clipping on (`clip_range_vf=0.2`, OpenAI Baselines' `ppo2` clips the value by the policy's epsilon):
  Pendulum's values are of order -100, so a critic allowed to move 0.2 per update learns slowly and the
  advantages stay poor: lower returns;
- an entropy bonus (`entropy_coef=0.01`, Baselines' Atari setting): the policy's log sigma is learned and a small
  bonus barely moves it: no difference;
- advantage normalisation off: the raw advantages are tens (rewards down to -16 per step) and their scale changes
  as the policy improves; Adam rescales each parameter's step, which takes out much of the scale, but not the
  per-minibatch centring (a second baseline) nor the share of the gradient norm clip (0.5) that the policy's term
  takes from the value function's: lower returns, expected with little confidence;
- observation normalisation on: Pendulum's three inputs are bounded and of similar size: no difference."""

EXPERIMENT = Experiment(
    "ppo_ablation",
    grids=lambda: [ablation_grid()],
    summarize=ablation_files,
    records=lambda: {
        "how the runs were made": PROVENANCE,
        "seeds": f"0..{SEEDS - 1}",
        "steps per run": ppo_pendulum.STEPS,
        "environment": ppo_pendulum.ENV_ID,
        "torch": "1 thread",
    },
    report=REPORT,
)


def finished(cache_dir: Path | None = None) -> dict:
    """What the cache holds so far (all of it once the grid is made), in the format of ``ablation.json``,
    without running anything."""
    return assemble(grid.cached(grid_runs(), Path(cache_dir or results_file().with_name("runs"))))


def per_seed(results: dict, name: str) -> dict[str, np.ndarray]:
    """Cell ``name``'s per-seed measures: ``final`` (mean of the last :data:`LAST` evaluations) and ``area``
    (mean of all evaluations, a measure of speed)."""
    _, returns = grid.curves(results, name)
    return {"final": returns[:, -LAST:].mean(axis=1), "area": returns.mean(axis=1)}


def judged(results: dict) -> list[str]:
    """The flipped cells that can be compared: two finished seeds or more, as has the default."""
    if len(results["runs"].get(DEFAULT, [])) < 2:
        return []
    return [name for name in EXPECTED if len(results["runs"].get(name, [])) >= 2]


def findings(results: dict) -> list[dict]:
    """Each flipped cell against the course default on each of :data:`MEASURES`, its :data:`EXPECTED` claim
    judged by the course's comparison rule, Holm-corrected over all the rows
    (:func:`course_lib.compare.compare_findings`); a cell with fewer than two finished seeds is left out (see
    :func:`judged`)."""
    default = per_seed(results, DEFAULT)
    expected = {"lower": "lower than the default", "none": "no difference"}
    rows = []
    for name in judged(results):
        claim = EXPECTED[name]
        flipped = per_seed(results, name)
        for measure, measure_name in MEASURES.items():
            rows.append((f"{name}: {measure_name}", expected[claim.direction],
                         (claim, flipped[measure], default[measure])))
    return compare_findings(rows)


def results_file() -> Path:
    return EXPERIMENT.file("ablation.json")


def load(path: Path | None = None) -> dict:
    return EXPERIMENT.load("ablation.json", path)


__all__ = ["CELLS", "DEFAULT", "EXPECTED", "EXPERIMENT", "LAST", "MEASURES", "REPORT", "SEEDS", "ablation_files",
           "ablation_grid", "assemble", "configs", "findings", "finished", "grid_runs", "judged", "load", "per_seed",
           "results_file"]
