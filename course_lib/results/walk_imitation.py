"""Lesson 07b's grid: the thesis' 11 nets learn the engine's walk, several initial weights each, each played back
10 times on the robot.

``python -m course_lib.results make walk_imitation`` records the walking engine's walk (N = 1000 steps, seed 0,
:func:`course_lib.envs.humanoid.imitation.record_walk`), then for every net of
:data:`~course_lib.imitation_nets.THESIS_NETS`, the target in :data:`GRID_TARGETS` and every initial-weight seed
0 .. :data:`INITS` - 1 trains the net (:func:`~course_lib.imitation_nets.train_imitation`, Table A.1's settings)
and plays it back :data:`PLAYBACKS` times in closed loop with the engine's noise seeded 1 .. 10
(:func:`~course_lib.envs.humanoid.imitation.play_back`). It writes ``walk_imitation.json``: per run the loss curve,
the teacher-forced error and every playback's steps, fall and distance.

The thesis (Stanko, *Neural networks for humanoid robot control*, CTU Prague 2016, section 3.5) trains on the
recorded joint positions shifted by one step (target ``"positions"``, the grid's :data:`GRID_TARGETS`);
:func:`run_one` also takes the engine's joint commands shifted the same way (target ``"commands"``), what its
motors were actually told to do.

A trained net **walked** when its 10 playbacks went at least :data:`WALKED_METRES` forward on average.
"""

from __future__ import annotations

import functools
import json
from pathlib import Path

import numpy as np
import torch

from course_lib.compare import Claim, compare_findings, compare_value
from course_lib.envs.humanoid.imitation import N_STEPS, RECORDING_SEED, Recording, play_back, record_walk
from course_lib.envs.humanoid.walking import WalkingParams
from course_lib.imitation_nets import EPOCHS, THESIS_NETS, NetController, train_imitation
from course_lib.results import RESULTS_DIR, grid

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
    threads = torch.get_num_threads()
    torch.set_num_threads(1)
    try:
        rec = recording(n_steps)
        wanted = getattr(rec, target)
        trained = train_imitation(layers, rec.features, wanted, seed, epochs)
        window = trained.net.window
        error = trained.predict(rec.features[:-1]) - wanted[window:]
        walks = [play_back(NetController(trained), noise, n_steps) for noise in range(1, playbacks + 1)]
    finally:
        torch.set_num_threads(threads)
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


def _params(cell: dict, seed: int, epochs: int, playbacks: int, n_steps: int) -> dict:
    return dict(cell, seed=seed, epochs=epochs, playbacks=playbacks, n_steps=n_steps)


def _contents(cell_map: dict[str, dict], runs: dict[str, list], seeds, epochs: int, playbacks: int,
              n_steps: int) -> dict:
    return {"epochs": epochs, "playbacks": playbacks, "n_steps": n_steps, "dt": WalkingParams().dt,
            "seeds": list(seeds), "recording_seed": RECORDING_SEED,
            "cells": {key: cell for key, cell in cell_map.items() if key in runs}, "runs": runs}


def run_grid(cell_map: dict[str, dict], seeds: list[int], epochs: int = EPOCHS, playbacks: int = PLAYBACKS,
             n_steps: int = N_STEPS, cache_dir: str | Path | None = None, **options) -> dict:
    """Every cell for every seed (cached in ``cache_dir`` if given; ``options`` go to
    :func:`course_lib.results.grid.run_grid`); returns the results file's contents."""
    runs = grid.run_cells(run_one, cell_map, seeds,
                          lambda name, cell, seed: _params(cell, seed, epochs, playbacks, n_steps), cache_dir,
                          **options)
    return _contents(cell_map, runs, seeds, epochs, playbacks, n_steps)


def finished(cache_dir: str | Path | None = None) -> dict:
    """The results file's contents for what ``cache_dir`` (default: the committed ``runs/``) holds of the full
    grid, without running anything: each cell with the seeds that have finished (a cell with none is left out),
    as a grid still in progress has them."""
    cache_dir = cache_dir or results_file().with_name("runs")
    seeds = list(range(INITS))
    wanted = {name: {seed: _params(cell, seed, EPOCHS, PLAYBACKS, N_STEPS) for seed in seeds}
              for name, cell in cells().items()}
    got = grid.cached({f"{name} seed={seed}": params for name, by_seed in wanted.items()
                       for seed, params in by_seed.items()}, cache_dir)
    runs = {name: [got[f"{name} seed={seed}"] for seed in seeds if f"{name} seed={seed}" in got]
            for name in wanted}
    return _contents(cells(), {name: r for name, r in runs.items() if r}, seeds, EPOCHS, PLAYBACKS, N_STEPS)


def make(out_dir: Path, **options) -> dict:
    """Run (or resume) the grid seed by seed (every net of seed 0 first, so that a grid stopped early has whole
    seeds), caching each run under ``out_dir/runs/``, and write ``walk_imitation.json``."""
    cache_dir = options.pop("cache_dir", None) or Path(out_dir) / "runs"
    for seed in range(INITS):
        run_grid(cells(), [seed], cache_dir=cache_dir, **options)
    results = run_grid(cells(), list(range(INITS)), cache_dir=cache_dir, **options)
    (Path(out_dir) / "walk_imitation.json").write_text(json.dumps(results, indent=1), encoding="utf-8")
    return {
        "nets": ", ".join(THESIS_NETS),
        "targets": ", ".join(GRID_TARGETS),
        "initial-weight seeds": f"0..{INITS - 1}",
        "playbacks per net": f"{PLAYBACKS} (engine-noise seeds 1..{PLAYBACKS})",
        "recording": f"N = {N_STEPS} steps, engine seed {RECORDING_SEED}",
        "epochs": EPOCHS,
        "torch": "1 thread",
        "runs": grid.timing_summary(cache_dir),
    }


def results_file() -> Path:
    return RESULTS_DIR / "walk_imitation" / "walk_imitation.json"


def load(path: Path | None = None) -> dict:
    return json.loads(Path(path or results_file()).read_text(encoding="utf-8"))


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


__all__ = ["GRID_TARGETS", "INITS", "MOST_STABLE", "PLAYBACKS", "TARGETS", "THESIS_WALKED_SHARE", "WALKED_METRES", "cells",
           "findings", "finished", "load", "make", "per_net", "recording", "results_file", "run_grid", "run_one"]
