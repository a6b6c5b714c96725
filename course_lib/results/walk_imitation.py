"""Lesson 07b's grid: the thesis' 11 nets learn the engine's walk, several initial weights each, each played back
10 times on the robot.

``python -m course_lib.results make walk_imitation`` runs :data:`EXPERIMENT` (:func:`imitation_grid`): it records
the walking engine's walk (N = 1000 steps, seed 0, :func:`course_lib.envs.humanoid.imitation.record_walk`), then
for every net of :data:`~course_lib.imitation_nets.THESIS_NETS`, the target in :data:`GRID_TARGETS` and every
initial-weight seed 0 .. :data:`INITS` - 1 trains the net (:func:`~course_lib.imitation_nets.train_imitation`,
Table A.1's settings) and plays it back :data:`PLAYBACKS` times in closed loop with the engine's noise seeded
1 .. 10 (:func:`~course_lib.envs.humanoid.imitation.play_back`). It writes ``walk_imitation.json``: per run the
loss curve, the teacher-forced error and every playback's steps, fall and distance. :data:`REPORT` is its
README's lab report.

The thesis (Stanko, *Neural networks for humanoid robot control*, CTU Prague 2016, section 3.5) trains on the
recorded joint positions shifted by one step (target ``"positions"``, the grid's :data:`GRID_TARGETS`);
:func:`run_one` also takes the engine's joint commands shifted the same way (target ``"commands"``), what its
motors were actually told to do.

A trained net **walked** when its 10 playbacks went at least :data:`WALKED_METRES` forward on average.
"""

from __future__ import annotations

import functools
from pathlib import Path

import numpy as np

from course_lib.compare import Claim, compare_findings, compare_value
from course_lib.envs.humanoid.imitation import N_STEPS, RECORDING_SEED, Recording, play_back, record_walk
from course_lib.envs.humanoid.walking import WalkingParams
from course_lib.imitation_nets import EPOCHS, THESIS_NETS, NetController, train_imitation
from course_lib.results import grid
from course_lib.results.grid import Grid
from course_lib.results.protocol import Experiment, one_torch_thread

INITS = 3
"""Initial-weight seeds per net and target (the thesis: "retrained them repeatedly with different initial
weights")."""
PLAYBACKS = 10
"""Closed-loop runs per trained net (the thesis' "several (10) runs"), engine-noise seeds 1 .. 10."""
TARGETS = ("positions", "commands")
"""What a net can learn to predict one step ahead: the measured joint positions (the thesis) or the engine's
joint commands (the course's variant)."""
GRID_TARGETS = ("positions",)
"""The grid's target: the thesis' protocol (lesson 07b tries the commands on one net live)."""
WALKED_METRES = 1.0
"""A trained net walked when its playbacks went at least this far forward (m) on average."""
THESIS_WALKED_SHARE = 0.25
"""Section 3.6: "About a quarter of the networks were capable of walking"."""
MOST_STABLE = "{rnn, 10}"
"""Section 3.6: "Perhaps the most stable net still capable of walking was {rnn, 10}"."""


@functools.lru_cache(maxsize=2)
def recording(n_steps: int = N_STEPS) -> Recording:
    """The recorded walk every run learns (deterministic: seed :data:`RECORDING_SEED`)."""
    return record_walk(n_steps, seed=RECORDING_SEED)


def run_one(layers: str, target: str, seed: int, epochs: int = EPOCHS, playbacks: int = PLAYBACKS,
            n_steps: int = N_STEPS) -> dict:
    """One trained net (the grid's task): its loss every 10 epochs, its teacher-forced RMS error on the
    recording (rad) and its playbacks (steps until falling, fell, metres forward)."""
    if target not in TARGETS:
        raise ValueError(f"target must be one of {TARGETS}, got {target!r}")
    with one_torch_thread():
        rec = recording(n_steps)
        wanted = getattr(rec, target)
        trained = train_imitation(layers, rec.features, wanted, seed, epochs)
        window = trained.net.window
        error = trained.predict(rec.features[:-1]) - wanted[window:]
        walks = [play_back(NetController(trained), noise, n_steps) for noise in range(1, playbacks + 1)]
    return {
        "losses": [round(float(x), 7) for x in trained.losses[9::10]],
        "rmse": round(float(np.sqrt(np.mean(error ** 2))), 6),
        "steps": [w.steps for w in walks],
        "fell": [w.fell for w in walks],
        "distance": [round(w.distance, 4) for w in walks],
    }


def cells(nets=THESIS_NETS, targets=GRID_TARGETS) -> dict[str, dict]:
    """The grid's cells, ``"net rnn, 10 positions"`` -> its net and target (run keys hold no braces)."""
    return {f"net {net.strip('{}')} {target}": {"layers": net, "target": target} for target in targets for net in nets}


def imitation_grid(cell_map: dict[str, dict], seeds, epochs: int = EPOCHS, playbacks: int = PLAYBACKS,
                   n_steps: int = N_STEPS) -> Grid:
    """Run ``"NAME seed=S"`` is :func:`run_one` of cell NAME from initial-weight seed S, seed by seed (every net
    of seed 0 first, so that a grid stopped early has whole seeds)."""
    return Grid(run_one, cell_map, list(seeds),
                lambda name, cell, seed: dict(cell, seed=seed, epochs=epochs, playbacks=playbacks, n_steps=n_steps),
                by_seed=True)


def contents(cell_map: dict[str, dict], runs: dict[str, list], seeds, epochs: int = EPOCHS,
             playbacks: int = PLAYBACKS, n_steps: int = N_STEPS) -> dict:
    """The results file: the settings, and each cell of ``cell_map`` that has runs with its runs (``runs``: cell
    name -> its seeds' results)."""
    return {"epochs": epochs, "playbacks": playbacks, "n_steps": n_steps, "dt": WalkingParams().dt,
            "seeds": list(seeds), "recording_seed": RECORDING_SEED,
            "cells": {key: cell for key, cell in cell_map.items() if key in runs}, "runs": runs}


def run_grid(cell_map: dict[str, dict], seeds: list[int], epochs: int = EPOCHS, playbacks: int = PLAYBACKS,
             n_steps: int = N_STEPS, cache_dir: str | Path | None = None, **options) -> dict:
    """Every cell for every seed (:func:`imitation_grid`, cached in ``cache_dir`` if given; ``options`` go to
    :func:`course_lib.results.grid.run_grid`); returns the results file's contents."""
    runs = imitation_grid(cell_map, seeds, epochs, playbacks, n_steps).run(cache_dir, **options)
    return contents(cell_map, runs, seeds, epochs, playbacks, n_steps)


def finished(cache_dir: str | Path | None = None) -> dict:
    """The results file's contents for what ``cache_dir`` (default: the committed ``runs/``) holds of the full
    grid, without running anything: each cell with the seeds that have finished (a cell with none is left out),
    as a grid still in progress has them."""
    full = imitation_grid(cells(), range(INITS))
    got = grid.cached(full.runs(), cache_dir or EXPERIMENT.folder / "runs")
    runs = {name: [got[key] for seed in full.seeds if (key := full.run_key(name, seed)) in got]
            for name in full.cells}
    return contents(full.cells, {name: r for name, r in runs.items() if r}, full.seeds)


REPORT = f"""\
The thesis (Stanko, *Neural networks for humanoid robot control*, CTU Prague 2016, section 3.5) trains its 11 nets
on the recorded joint positions shifted by one step (target "positions", the grid's); "retrained them repeatedly
with different initial weights" ({INITS} seeds here) and ran each trained net "several (10) runs" on the robot
({PLAYBACKS} closed-loop playbacks, engine-noise seeds 1..{PLAYBACKS}). A trained net walked when its playbacks
went at least {WALKED_METRES} m forward on average."""

EXPERIMENT = Experiment(
    "walk_imitation",
    grids=lambda: [imitation_grid(cells(), range(INITS))],
    summarize=lambda runs: {"walk_imitation.json": contents(cells(), runs, range(INITS))},
    records=lambda: {
        "nets": ", ".join(THESIS_NETS),
        "targets": ", ".join(GRID_TARGETS),
        "initial-weight seeds": f"0..{INITS - 1}",
        "playbacks per net": f"{PLAYBACKS} (engine-noise seeds 1..{PLAYBACKS})",
        "recording": f"N = {N_STEPS} steps, engine seed {RECORDING_SEED}",
        "epochs": EPOCHS,
        "torch": "1 thread",
    },
    report=REPORT,
)


def results_file() -> Path:
    return EXPERIMENT.file("walk_imitation.json")


def load(path: Path | None = None) -> dict:
    return EXPERIMENT.load("walk_imitation.json", path)


def per_net(results: dict, target: str) -> dict[str, dict[str, np.ndarray]]:
    """For each net, one value per initial-weight seed: the mean ``time`` until falling over its playbacks (s),
    the mean ``distance`` forward (m), the share of playbacks that ``stood`` to the end, whether it ``walked``
    and its teacher-forced ``rmse`` (rad)."""
    dt = results["dt"]
    out = {}
    for key, cell in results["cells"].items():
        if cell["target"] != target:
            continue
        runs = results["runs"][key]
        time = np.array([np.mean(r["steps"]) * dt for r in runs])
        distance = np.array([np.mean(r["distance"]) for r in runs])
        out[cell["layers"]] = {"time": time, "distance": distance,
                               "stood": np.array([1 - np.mean(r["fell"]) for r in runs]),
                               "walked": distance >= WALKED_METRES, "rmse": np.array([r["rmse"] for r in runs])}
    return out


def findings(results: dict, target: str = "positions") -> list[dict]:
    """The thesis' two findings of section 3.6 judged on our runs by the course's rule:

    - the share of trained nets that walked, against "about a quarter" (a numeric match, :func:`compare_value`);
    - {rnn, 10} as the most stable net that walked: its per-seed time until falling against that of the steadiest
      other net that walked (the one with the longest mean time up; Welch, and the thesis gives a direction
      without a test). Where fewer than two seeds of the other nets walked, against the steadiest other net of
      all. While fewer than two seeds of either have finished, the row's verdict is None and its ``note`` says
      so."""
    nets = per_net(results, target)
    walked = np.concatenate([v["walked"] for v in nets.values()])
    share = float(walked.mean())
    rows = [{"finding": "about a quarter of the nets walked", "thesis": "about a quarter (section 3.6)",
             "verdict": compare_value(share, THESIS_WALKED_SHARE)}]
    thesis = f"{MOST_STABLE} 'perhaps the most stable net still capable of walking'"
    stable = nets.get(MOST_STABLE, {"time": np.array([])})["time"]
    rivals = {k: v["time"][v["walked"]] for k, v in nets.items() if k != MOST_STABLE}
    among = "the other nets that walked"
    if sum(len(t) for t in rivals.values()) < 2:
        rivals = {k: v["time"] for k, v in nets.items() if k != MOST_STABLE}
        among = "all the other nets (fewer than 2 of their seeds walked)"
    rivals = {k: t for k, t in rivals.items() if len(t) >= 2}
    steadiest = max(rivals, key=lambda k: rivals[k].mean(), default=None)
    others = rivals.get(steadiest, np.array([]))
    finding = f"{MOST_STABLE} stays up longer than the steadiest of {among}, {steadiest}"
    if len(stable) < 2 or len(others) < 2:
        return rows + [{"finding": finding, "thesis": thesis, "verdict": None,
                        "note": f"not judged yet: {len(stable)} seed(s) of {MOST_STABLE} and {len(others)} of the "
                                f"steadiest other net finished (Welch's test needs 2 of each)"}]
    rows += compare_findings([(finding, thesis, (Claim("higher", significant=False), stable, others))])
    return rows


__all__ = ["EXPERIMENT", "GRID_TARGETS", "INITS", "MOST_STABLE", "PLAYBACKS", "REPORT", "TARGETS",
           "THESIS_WALKED_SHARE", "WALKED_METRES", "cells", "contents", "findings", "finished", "imitation_grid",
           "load", "per_net", "recording", "results_file", "run_grid", "run_one"]
