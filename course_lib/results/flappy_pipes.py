"""The Flappy thesis' first research question (chapter 4): does DQN learn better with fixed or random pipes?

``python -m course_lib.results make flappy_pipes`` trains the thesis' DQN
(:data:`course_lib.results.flappy_dqn.THESIS_DQN`) on the thesis' easy game (flap force 5) with
``pipes="fixed"`` and with ``pipes="random"``, :data:`SESSIONS` sessions each of :data:`FRAMES` frames on
:data:`BIRDS` games at once, then tests each final greedy policy on :data:`TEST_GAMES` random-pipe games. It
writes ``flappy_pipes.json``: every session's training durations (in the order the games ended) and test
durations, and a summary per configuration (:func:`summarize`): mean training duration, LVI_X (plain and
normalised) and DSP_X for X = 0.1, 0.2, ..., 0.9 (window :data:`WINDOW`), solved games, test duration; and the
tests between the two: one-way ANOVA on the sessions' mean training durations (the thesis: p = 0.118) and
Welch's t-test on their mean test durations.

The thesis' protocol is 10 sessions of 1000 games on one game at a time, testing the best epoch's
parameters; ours (sized for about two hours on two cores) is smaller and tests the final parameters:
see :data:`SESSIONS`, :data:`FRAMES`, :data:`BIRDS`.
"""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np

from course_lib.metrics import MAX_DURATION, anova, dsp, lvi, mean_ci, welch_t_test
from course_lib.results import RESULTS_DIR, grid
from course_lib.results.flappy_dqn import THESIS_DQN, run_one

CONFIGS = {"fixed": {"pipes": "fixed"}, "random": {"pipes": "random"}}
SESSIONS = 5  # the thesis: 10
FRAMES = 200_000  # per session; about 200-300 games once the bird survives (the thesis: 1000 games)
BIRDS = 1  # games at once, as the thesis trains
TEST_GAMES = 100
WINDOW = 50
FRACTIONS = [round(0.1 * k, 1) for k in range(1, 10)]
FILENAME = "flappy_pipes.json"


def grid_runs(sessions: int, frames: int, birds: int, test_games: int) -> dict[str, dict]:
    """``"CONFIG/session=S"`` -> :func:`~course_lib.results.flappy_dqn.run_one`'s arguments."""
    return {
        f"{name}/session={seed}": {
            "env_kwargs": env_kwargs,
            "frames": frames,
            "birds": birds,
            "seed": seed,
            "test_games": test_games,
        }
        for seed in range(sessions)
        for name, env_kwargs in CONFIGS.items()
    }


def summarize(runs: dict[str, list[dict]], window: int = WINDOW) -> dict:
    """Per configuration, each measure's mean over sessions with its 95% CI half-width (LVI and DSP: the mean
    over the sessions that reach each threshold, None where none does, and how many do); then the tests."""
    summary: dict = {"window": window, "fractions": FRACTIONS, "configs": {}}
    means = {}
    for name, sessions in runs.items():
        durations = [np.array(s["durations"], dtype=float) for s in sessions]
        tests = np.array([np.mean(s["test_durations"]) for s in sessions])
        means[name] = np.array([d.mean() for d in durations])
        rows = {
            "mean_duration": means[name],
            "solved_share": np.array([np.mean(d >= MAX_DURATION) for d in durations]),
            "games": np.array([len(d) for d in durations], dtype=float),
            "test_duration": tests,
        }
        measures = {key: _mean_ci(values) for key, values in rows.items()}
        for label, fn in (
            ("lvi", lambda d, x: lvi(d, x, window)),
            ("lvi_normalized", lambda d, x: lvi(d, x, window, normalized=True)),
            ("dsp", lambda d, x: dsp(d, x, window)),
        ):
            table = np.array([[fn(d, x) for x in FRACTIONS] for d in durations])
            reached = np.isfinite(table)
            sums = np.where(reached, table, 0.0).sum(axis=0)
            measures[label] = {
                "mean": [float(s / r) if r else None for s, r in zip(sums, reached.sum(axis=0))],
                "reached": reached.sum(axis=0).tolist(),
            }
        summary["configs"][name] = measures
    groups = [means[name] for name in runs]
    tests = [np.array([np.mean(s["test_durations"]) for s in runs[name]]) for name in runs]
    if min(len(g) for g in groups) >= 2:
        summary["anova_mean_duration"] = dict(zip(("F", "p"), anova(*groups)))
        summary["welch_test_duration"] = dict(zip(("t", "p"), welch_t_test(*tests)))
    return summary


def _mean_ci(values: np.ndarray) -> dict:
    mean, half = mean_ci(np.asarray(values, dtype=float))
    return {"mean": float(mean), "ci": float(half), "sessions": np.asarray(values, dtype=float).tolist()}


def make(
    out_dir: Path,
    sessions: int = SESSIONS,
    frames: int = FRAMES,
    birds: int = BIRDS,
    test_games: int = TEST_GAMES,
    window: int = WINDOW,
    **options,
) -> dict:
    """Run (or resume) the grid, caching each session under ``out_dir/runs/`` (or ``options["cache_dir"]``),
    and write :data:`FILENAME`; ``options`` go to :func:`course_lib.results.grid.run_grid`. Returns the
    README's lines."""
    Path(out_dir).mkdir(parents=True, exist_ok=True)
    cache_dir = options.pop("cache_dir", None) or Path(out_dir) / "runs"
    runs = grid.run_grid(run_one, grid_runs(sessions, frames, birds, test_games), cache_dir, **options)
    by_config = {name: [runs[f"{name}/session={s}"] for s in range(sessions)] for name in CONFIGS}
    result = {
        "sessions": sessions,
        "frames": frames,
        "birds": birds,
        "test_games": test_games,
        "agent": {
            key: list(value) if isinstance(value, tuple) else value for key, value in THESIS_DQN.items()
        },
        "configs": CONFIGS,
        "runs": by_config,
        "summary": summarize(by_config, window),
    }
    Path(out_dir, FILENAME).write_text(json.dumps(result, indent=1), encoding="utf-8")
    return {
        "sessions per configuration": sessions,
        "frames per session": f"{frames} on {birds} game(s) at once",
        "test games": test_games,
        "torch": "1 thread, denormals flushed to zero",
        "runs": grid.timing_summary(cache_dir),
    }


def load(path: Path | None = None) -> dict:
    """The committed result (``course_lib/results/flappy_pipes/flappy_pipes.json``)."""
    return json.loads((path or RESULTS_DIR / "flappy_pipes" / FILENAME).read_text(encoding="utf-8"))


__all__ = ["CONFIGS", "FRACTIONS", "grid_runs", "load", "make", "summarize"]
