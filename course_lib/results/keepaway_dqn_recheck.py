"""Does lesson 06's keepaway grid still stand after issue 32's revision of the players' world models (commit
:data:`REVISION`: a ball seen within an opponent's kicking reach gets velocity 0; Always Hold 3.59 -> 3.26 s)?
Every learned run of the committed :mod:`~course_lib.results.keepaway_dqn` grid finished before it, and
re-making the grid costs about 7 CPU hours; one run per cell answers the question for far less.

``python -m course_lib.results make keepaway_dqn_recheck`` runs :data:`EXPERIMENT`: keepaway_dqn's own grids
(:func:`~course_lib.results.keepaway_dqn.grids`, its settings and protocol, the benchmark policies first, then the
champion cells, then the others) with the one seed :data:`SEED` in every cell, cached under
``keepaway_dqn_recheck/runs/`` (the same run keys and parameters as the grid's seed-0 runs). :func:`verdicts`
judges, from the cache and the committed grid:

- each cell's new run against the old cell's n runs: inside or outside the 95 % prediction interval of one new
  run, mean +- t_{n-1, 0.975} s sqrt(1 + 1/n) (:func:`course_lib.compare.compare_new_run`), its p-value
  Holm-corrected over the cells checked (a cell to be re-made when significant after the correction);
- a systematic shift over all checked cells: each new run minus its old cell's mean, a one-sample t-test
  (:func:`course_lib.compare.compare_shift`), which sees a change of perception that moves every team;
- each re-measured benchmark policy against its committed measurement (Welch over episodes).

``verdicts.json`` holds them; :func:`table` prints them (the README's lab report and lesson 06).
"""

from __future__ import annotations

from pathlib import Path

from course_lib import compare
from course_lib.compare import Claim, Sample
from course_lib.results import keepaway_dqn
from course_lib.results.protocol import Experiment

SEED = 0
REVISION = "43803d9 (2026-12-24 05:26 UTC)"


def settings() -> dict:
    """keepaway_dqn's settings (read when called, so a test can shrink them) with the one seed :data:`SEED` in
    every cell."""
    return dict(keepaway_dqn.settings(), seeds=[SEED], champion_seeds=[SEED])


def old_results() -> dict:
    """The committed keepaway_dqn grid, made before :data:`REVISION`."""
    results = keepaway_dqn.load()
    if results is None:
        raise FileNotFoundError("the committed keepaway_dqn grid is missing: nothing to re-check")
    return results


def cell_check(old: dict, new: dict, name: str, p_holm: float | None = None) -> dict:
    """One cell's re-check: the old cell's final hold times (its runs, by seed), their prediction interval, the new
    run's, whether it is inside, its p-value, the verdict of :func:`course_lib.compare.compare_new_run` at
    ``p_holm`` (the p-value corrected over the cells checked together; default the cell's own), and the CPU
    seconds of training (with its evaluations, not the final one) of the new run and of the old run of the same
    seed."""
    values = keepaway_dqn.cell_summary(old, name)["values"]
    run = new["runs"][name][0]
    seeds = old["champion_seeds"] if name in keepaway_dqn.CHAMPION_CELLS else old["seeds"]
    old_run = old["runs"][name][seeds.index(SEED)]
    low, high = compare.prediction_interval(values)
    raw = compare.new_run_p(values, run["final_hold"])
    verdict = compare.compare_new_run(values, run["final_hold"], raw if p_holm is None else p_holm)
    return {"cell": name, "old": [float(v) for v in values], "old_mean": float(values.mean()),
            "old_std": float(values.std(ddof=1)), "low": float(low), "high": float(high), "new": run["final_hold"],
            "old_same_seed": old_run["final_hold"], "inside": bool(low <= run["final_hold"] <= high),
            "p": raw, "p_holm": verdict.p, "verdict": verdict.verdict, "reason": verdict.reason,
            "cpu": round(run["cpu_train"] + run["cpu_eval"], 1),
            "old_cpu": round(old_run["cpu_train"] + old_run["cpu_eval"], 1)}


def benchmark_check(old: dict, new: dict) -> dict:
    """A benchmark policy re-measured (``new``) against its committed measurement (``old``), both ``{"mean",
    "std", "episodes"}``: Welch's test of "no change" over the episodes, and whether the two are identical."""
    samples = [Sample(b["mean"], b["std"], b["episodes"], "episodes") for b in (new, old)]
    verdict = compare.compare_groups(Claim("none"), *samples)
    return {"old": old, "new": new, "identical": new == old, "verdict": verdict.verdict, "p": verdict.p,
            "reason": verdict.reason}


def verdicts(new: dict, old: dict) -> dict:
    """The re-check of every cell that both the new runs (``new``, keepaway_dqn's results file of this
    experiment) and the old grid (``old``) hold, its p-value Holm-corrected over those cells (the course's
    tables' rule: with 16 cells at 5 % about one falls outside its interval by chance alone), the shift over
    them, the re-measured benchmarks, the cells ``missing`` (not re-checked yet) and, for each cell whose change
    is significant after Holm, the CPU seconds re-making it costs (its runs times its new run's CPU of
    training)."""
    cells = [name for name in keepaway_dqn.CELLS if name in new["runs"] and name in old["runs"]]
    raw = [compare.new_run_p(keepaway_dqn.cell_summary(old, name)["values"], new["runs"][name][0]["final_hold"])
           for name in cells]
    rows = [cell_check(old, new, name, p) for name, p in zip(cells, compare.holm(raw) if raw else [])]
    shift = None
    if len(rows) >= 2:
        differences = [row["new"] - row["old_mean"] for row in rows]
        verdict = compare.compare_shift(differences)
        shift = {"mean": float(sum(differences) / len(differences)), "verdict": verdict.verdict, "p": verdict.p,
                 "reason": verdict.reason, "detectable": compare.detectable_shift(differences)}
    return {
        "revision": REVISION, "seed": SEED, "cells": rows, "shift": shift,
        "missing": [name for name in keepaway_dqn.CELLS if name not in cells],
        "outside": [row["cell"] for row in rows if not row["inside"]],
        "remake_cpu": {row["cell"]: round(row["cpu"] * len(row["old"])) for row in rows
                       if row["verdict"] != "agrees"},
        "benchmarks": {name: benchmark_check(old["benchmarks"][name], value)
                       for name, value in new["benchmarks"].items() if name in old["benchmarks"]},
    }


def summarize(benchmarks: dict, champions: dict, others: dict, **sizes) -> dict:
    """The files: ``results.json`` (keepaway_dqn's results file of the new runs) and ``verdicts.json``."""
    new = keepaway_dqn.results_of(benchmarks, champions, others, **sizes)
    return {"results.json": new, "verdicts.json": verdicts(new, old_results())}


def table(checks: dict) -> str:
    """The re-check as Markdown: one row per cell, the shift, the benchmarks, what is missing, and what stands."""
    lines = ["| cell | old runs | old mean +- std (s) | 95 % interval for one run (s) | new run (s) | "
             "old run, same seed (s) | inside? | p | p, Holm over the cells | CPU of training, new / old run (s) |",
             "|---|---|---|---|---|---|---|---|---|---|"]
    for row in checks["cells"]:
        lines.append(f"| {row['cell']} | {len(row['old'])} | {row['old_mean']:.2f} +- {row['old_std']:.2f} | "
                     f"{row['low']:.2f} .. {row['high']:.2f} | {row['new']:.2f} | {row['old_same_seed']:.2f} | "
                     f"{'inside' if row['inside'] else '**outside**'} | {row['p']:.3f} | {row['p_holm']:.3f} | "
                     f"{row['cpu']:.0f} / {row['old_cpu']:.0f} |")
    shift = checks["shift"]
    lines += ["", f"Shift over the {len(checks['cells'])} checked cells (new run minus the old cell's mean): "
              + (f"'no shift' {shift['verdict']}: {shift['reason']}." if shift else "needs two checked cells."), ""]
    lines += ["| benchmark | committed, mean +- 95 % CI (s) | re-measured (s) | verdict (Welch over episodes) |", "|---|---|---|---|"]
    for name, b in checks["benchmarks"].items():
        same = "identical" if b["identical"] else f"'no change' {b['verdict']}, p = {b['p']:.3f}"
        lines.append(f"| {name} | {b['old']['mean']:.2f} +- {b['old']['ci']:.2f} | {b['new']['mean']:.2f} +- "
                     f"{b['new']['ci']:.2f} | {same} |")
    lines += ["", reading(checks)]
    return "\n".join(lines)


def reading(checks: dict) -> str:
    """What the re-check says of the grid, from its numbers: which cells are checked, which must be re-made and
    at what CPU cost, or that the grid stands."""
    done, total = len(checks["cells"]), len(checks["cells"]) + len(checks["missing"])
    text = f"{done} of {total} cells re-checked."
    if checks["missing"]:
        text += f" Not yet re-checked: {', '.join(checks['missing'])}."
    if checks["outside"]:
        text += (f" Outside their 95 % interval: {', '.join(checks['outside'])} (about {total * compare.ALPHA:.1f} "
                 f"of {total} cells would be by chance alone).")
    outside = checks["remake_cpu"]
    if outside:
        text += (f" Significant after Holm over the {done} checked cells, to be re-made: {', '.join(outside)} (at "
                 f"least {sum(outside.values())} s of CPU: their runs at the new runs' CPU of training).")
    shifted = checks["shift"] is not None and checks["shift"]["p"] < compare.ALPHA
    if shifted:
        text += " The shift over the cells is significant: every cell is to be re-made."
    if done and not outside and not shifted:
        text += f" No cell's change is significant after Holm over the {done} checked cells"
        text += "." if checks["shift"] is None else (
            ", nor is the shift: " + ("the grid stands and is not re-made." if not checks["missing"]
                                      else "so far the grid stands."))
    return text


def report(out_dir: Path) -> str:
    """The README's lab report: the method and :func:`table` of the ``verdicts.json`` just written."""
    checks = EXPERIMENT.load("verdicts.json", Path(out_dir) / "verdicts.json")
    return REPORT + "\n\n" + table(checks)


REPORT = f"""\
**Why.** The world models were revised at {REVISION}; every learned run of the committed `keepaway_dqn` grid
finished before that. One run per cell (seed {SEED}, champion cells too) of the grid's own protocol under today's
code, and the benchmark policies re-measured. A single new run cannot go through Welch's test: it is judged against
the 95 % prediction interval of one more run from the old cell's n runs, mean +- t_(n-1, 0.975) s sqrt(1 + 1/n)
(`compare.compare_new_run`). With 16 cells, about {16 * compare.ALPHA:.1f} would fall outside by chance alone, so
the cells' p-values are Holm-corrected over the cells checked (`compare.holm`, as the course's tables are), and a
cell is to be re-made when its change is significant after the correction. Over all checked cells, the new run
minus the old cell's mean goes through a one-sample t-test (`compare.compare_shift`),
which sees a change that moves every team; the smallest shift it could detect (power {compare.POWER:.0%}) is
printed with it. A run inside its interval is not proof of no change: a shift smaller than the interval's
half-width moves one run inside it."""

EXPERIMENT = Experiment(
    "keepaway_dqn_recheck",
    grids=lambda: keepaway_dqn.grids(**settings()),
    summarize=lambda *parts: summarize(*parts, **settings()),
    records=lambda: {"episodes per run": keepaway_dqn.EPISODES, "seed": f"{SEED} in every cell",
                     "environment": f"KeepawayEnv(**{keepaway_dqn.ENV_KWARGS})", "torch": "1 thread",
                     "old grid": "course_lib/results/keepaway_dqn (its runs finished before the revision)"},
    report=report,
    json_newline=True,
)


def checks(cache_dir: str | Path | None = None) -> dict:
    """The re-check as far as the cache (default: the committed ``runs/``) has run: :func:`verdicts` of the
    finished runs, running nothing."""
    return EXPERIMENT.files(cache_dir)["verdicts.json"]


__all__ = ["EXPERIMENT", "REPORT", "REVISION", "SEED", "benchmark_check", "cell_check", "checks", "old_results",
           "reading", "report", "settings", "summarize", "table", "verdicts"]
