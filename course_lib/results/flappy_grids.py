"""What the Flappy result grids share (:mod:`~course_lib.results.flappy_pipes`,
:mod:`~course_lib.results.flappy_actions`, :mod:`~course_lib.results.flappy_jump`): the thesis' measures of a
configuration's training sessions, the tests between configurations, running a grid of configurations x
sessions into its results file, and reading what a grid still in progress has finished.

Every session is :func:`~course_lib.results.flappy_dqn.session_record`'s dict: ``durations`` (training games,
in the order they ended) and ``test_durations`` (greedy test games). For one configuration,
:func:`config_measures` gives each measure's mean over sessions with the half-width of its 95% Student-t
interval, ``mean +- t_{0.975, n-1} s / sqrt(n)``; LVI_X and DSP_X (:func:`course_lib.metrics.lvi`,
:func:`course_lib.metrics.dsp`) are averaged over the sessions whose running mean reaches the threshold X,
with the count of those sessions. :func:`session_lvi` instead counts every session, the censored ones (never
reaching X) at one game more than they played, for a test over sessions. Each grid's ``findings`` are judged
by :func:`course_lib.compare.compare_findings` (Holm over the grid's table).
"""

from __future__ import annotations

import json
import math
import warnings
from collections.abc import Callable
from pathlib import Path

import numpy as np

from course_lib.metrics import MAX_DURATION, anova, dsp, lvi, mean_ci, welch_t_test
from course_lib.results import grid
from course_lib.results.flappy_dqn import THESIS_DQN

WINDOW = 50  # games in the running mean (the thesis uses 50 or 100)
FRACTIONS = [round(0.1 * k, 1) for k in range(1, 10)]  # the thresholds X of LVI_X and DSP_X


def mean_ci_record(values: np.ndarray) -> dict:
    """``{"mean", "ci", "sessions"}``: the mean over sessions, its 95% half-width and the sessions' values."""
    values = np.asarray(values, dtype=float)
    mean, half = mean_ci(values)
    return {"mean": float(mean), "ci": float(half), "sessions": values.tolist()}


def session_means(sessions: list[dict], measure: str) -> np.ndarray:
    """Per session, the mean of ``"durations"`` (training) or ``"test_durations"`` (test)."""
    return np.array([np.mean(s[measure]) for s in sessions], dtype=float)


def session_lvi(sessions: list[dict], x: float, window: int = WINDOW) -> np.ndarray:
    """Per session, LVI_X (:func:`course_lib.metrics.lvi`: the training games until the running mean first
    reaches X * 1517); a session that never reaches it is *censored* and counts as ``len(durations) + 1``
    games, a lower bound of the games it would need, so that a test over sessions counts it among the slow
    instead of leaving it out."""
    values = []
    for s in sessions:
        durations = np.array(s["durations"], dtype=float)
        value = lvi(durations, x, window)
        values.append(float(len(durations) + 1) if np.isnan(value) else float(value))
    return np.array(values)


def config_measures(sessions: list[dict], window: int = WINDOW) -> dict:
    """One configuration's measures over its sessions: mean training duration, share of solved (capped)
    games, games played, test duration (each :func:`mean_ci_record`), and LVI_X (plain and normalised) and
    DSP_X for X in :data:`FRACTIONS`: ``{"mean": [...], "reached": [...]}``, None where no session reaches
    X."""
    durations = [np.array(s["durations"], dtype=float) for s in sessions]
    rows = {
        "mean_duration": session_means(sessions, "durations"),
        "solved_share": np.array([np.mean(d >= MAX_DURATION) for d in durations]),
        "games": np.array([len(d) for d in durations], dtype=float),
        "test_duration": session_means(sessions, "test_durations"),
    }
    measures = {key: mean_ci_record(values) for key, values in rows.items()}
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
    return measures


def summarize(runs: dict[str, list[dict]], window: int = WINDOW) -> dict:
    """:func:`config_measures` of every configuration of ``runs`` (name -> sessions), and the one-way ANOVA
    of the sessions' mean training durations across all of them (``"anova_mean_duration"``, when every
    configuration has two sessions or more)."""
    summary: dict = {"window": window, "fractions": FRACTIONS, "configs": {}}
    for name, sessions in runs.items():
        summary["configs"][name] = config_measures(sessions, window)
    test = anova_of(runs, list(runs), "durations")
    if test is not None:
        summary["anova_mean_duration"] = test
    return summary


def tested(test: Callable, statistic: str, *groups: np.ndarray) -> dict:
    """``{statistic: value, "p": p}`` of ``test(*groups)`` (:func:`~course_lib.metrics.anova` or
    :func:`~course_lib.metrics.welch_t_test`). Where every group is constant (every session at the cap, say)
    the test is undefined; then p is 1 if the groups' means are equal and 0 if not, and the statistic None."""
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", RuntimeWarning)  # scipy's warning on constant groups
        value, p = test(*groups)
    if math.isnan(p):
        p = 1.0 if len({float(np.mean(g)) for g in groups}) == 1 else 0.0
    return {statistic: value if math.isfinite(value) else None, "p": p}


def anova_of(runs: dict[str, list[dict]], names: list[str], measure: str) -> dict | None:
    """``{"F", "p"}`` of the one-way ANOVA of the sessions' mean ``measure`` (``"durations"`` or
    ``"test_durations"``) between the configurations ``names`` (:func:`tested`); None if one has fewer than
    two sessions."""
    groups = [session_means(runs[name], measure) for name in names]
    if len(groups) < 2 or min(len(g) for g in groups) < 2:
        return None
    return tested(anova, "F", *groups)


def welch_of(runs: dict[str, list[dict]], a: list[str], b: list[str], measure: str) -> dict | None:
    """``{"t", "p"}`` of Welch's t-test between the sessions of configurations ``a`` (pooled) and of ``b``
    on their mean ``measure`` (:func:`tested`); None if a side has fewer than two sessions."""
    first, second = (np.concatenate([session_means(runs[n], measure) for n in side]) for side in (a, b))
    if min(len(first), len(second)) < 2:
        return None
    return tested(welch_t_test, "t", first, second)


def header(sessions: int, frames: int, birds: int, test_games: int, configs: dict, **extra) -> dict:
    """The results file's description of a grid: its sizes, the thesis' agent
    (:data:`~course_lib.results.flappy_dqn.THESIS_DQN`, as JSON), the configurations and ``extra``."""
    agent = {key: list(value) if isinstance(value, tuple) else value for key, value in THESIS_DQN.items()}
    return {
        "sessions": sessions,
        "frames": frames,
        "birds": birds,
        "test_games": test_games,
        "agent": agent,
        "configs": configs,
        **extra,
    }


def session_key(name: str, session: int) -> str:
    """The run key of session ``session`` of configuration ``name`` in a Flappy grid."""
    return f"{name}/session={session}"


def session_runs(configs: dict[str, dict], sessions: int, **common) -> dict[str, dict]:
    """A grid's runs: :func:`session_key` ``(name, seed)`` -> ``{**configs[name], **common, "seed": seed}``
    for seed ``0 .. sessions - 1`` (session by session, every configuration in each)."""
    return {
        session_key(name, seed): {**params, **common, "seed": seed}
        for seed in range(sessions)
        for name, params in configs.items()
    }


def run_sessions(
    task: Callable[..., dict],
    runs: dict[str, dict],
    names: list[str],
    sessions: int,
    cache_dir: Path,
    *,
    finished_only: bool = False,
    **options,
) -> dict[str, list[dict]]:
    """Configuration name -> its sessions' results, from ``runs`` (:func:`session_key` -> ``task``'s
    arguments) run by :func:`course_lib.results.grid.run_grid` (cached in ``cache_dir``; ``options`` go to
    it). With ``finished_only`` nothing runs: the answer holds the configurations whose every session the
    cache has finished (a grid in progress), in the order of ``names``."""
    results = (
        grid.cached(runs, cache_dir) if finished_only else grid.run_grid(task, runs, cache_dir, **options)
    )
    keys = {name: [session_key(name, s) for s in range(sessions)] for name in names}
    return {
        name: [results[key] for key in keys[name]]
        for name in names
        if all(key in results for key in keys[name])
    }


def make_grid(
    out_dir: Path,
    filename: str,
    task: Callable[..., dict],
    grid_runs: Callable[..., dict[str, dict]],
    configs: dict,
    summarize: Callable[[dict, int], dict],
    sizes: dict,
    options: dict,
    **extra,
) -> dict:
    """A result maker's ``make``: run (or resume) the grid ``grid_runs(sessions, frames, birds, test_games)``
    of ``task``, caching each session under ``out_dir/runs/`` (or ``options["cache_dir"]``), and write
    ``out_dir/filename``: the :func:`header` (with ``extra``), every configuration's sessions (``"runs"``)
    and ``summarize(runs, window)``. ``options`` may override the default ``sizes`` (``sessions``,
    ``frames``, ``birds``, ``test_games``, ``window``); the others go to
    :func:`course_lib.results.grid.run_grid`. Returns the README's lines."""
    options = dict(options)
    sizes = {key: options.pop(key, value) for key, value in sizes.items()}
    window = sizes.pop("window")
    cache_dir = options.pop("cache_dir", None) or Path(out_dir) / "runs"
    Path(out_dir).mkdir(parents=True, exist_ok=True)
    runs = grid_runs(**sizes)
    by_config = run_sessions(task, runs, list(configs), sizes["sessions"], cache_dir, **options)
    described = header(**sizes, configs=configs, **extra)
    result = {**described, "runs": by_config, "summary": summarize(by_config, window)}
    Path(out_dir, filename).write_text(json.dumps(result, indent=1), encoding="utf-8")
    return {
        "sessions per configuration": sizes["sessions"],
        "frames per session": f"{sizes['frames']} on {sizes['birds']} game(s) at once",
        "test games": sizes["test_games"],
        "torch": "1 thread, denormals flushed to zero",
        "runs": grid.timing_summary(cache_dir),
    }


def finished(
    out_dir: Path,
    filename: str,
    task: Callable[..., dict],
    runs: dict[str, dict],
    names: list[str],
    sessions: int,
) -> dict[str, list[dict]]:
    """The configurations a grid has finished: all of them from ``out_dir/filename`` when it exists, else
    those whose every session is in the cache ``out_dir/runs`` (a grid in progress)."""
    if (Path(out_dir) / filename).exists():
        return json.loads((Path(out_dir) / filename).read_text(encoding="utf-8"))["runs"]
    return run_sessions(task, runs, names, sessions, Path(out_dir) / "runs", finished_only=True)


__all__ = [
    "FRACTIONS",
    "WINDOW",
    "anova_of",
    "config_measures",
    "finished",
    "header",
    "make_grid",
    "mean_ci_record",
    "run_sessions",
    "session_key",
    "session_lvi",
    "session_means",
    "session_runs",
    "summarize",
    "tested",
    "welch_of",
]
