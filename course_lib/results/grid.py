"""Grids of independent, seeded runs (configurations x seeds), cached run by run and executed through Ray.

A grid is a dict ``{key: params}`` and one task function ``task(**params) -> dict`` (a JSON-serialisable
result, the same for the same params: each run seeds itself); :class:`Grid` makes one of cells x seeds, the
form every result maker declares (:mod:`course_lib.results.protocol`). :func:`run_grid`:

- skips every run whose cache file ``cache_dir/<key>.json`` already holds the same params, so an interrupted
  grid resumes where it stopped (without a ``cache_dir`` nothing is cached: a notebook's live run);
- runs the others in this process (``backend="local"``, the default), on an embedded local Ray instance
  (``backend="ray"``, ``cpus`` workers, default all cores) or on an existing Ray cluster (``address``, e.g.
  ``"ray://head:10001"`` or ``"auto"``; ``RAY_ADDRESS`` works too);
- writes each run's cache file as soon as it finishes, with its timing and host beside the result;
- returns the results in the order of the grid, whatever the order in which runs finished, so the assembled
  output is byte-identical whichever way the grid ran (timings are kept out of it: see :func:`timings`).

Cluster recipe: ``ray start --head`` on one machine, ``ray start --address HEAD_IP:6379`` on the others (each
with the course installed the same way), then ``python -m course_lib.results make NAME --address auto`` on the
head.
"""

from __future__ import annotations

import datetime
import json
import os
import platform
import re
import time
from pathlib import Path
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any, Callable

Task = Callable[..., dict]
BACKENDS = ("local", "ray")


def run_grid(
    task: Task,
    runs: dict[str, dict],
    cache_dir: str | Path | None = None,
    *,
    backend: str = "local",
    cpus: int | None = None,
    address: str | None = None,
    progress: bool = True,
) -> dict[str, dict]:
    """Every run's result ``task(**runs[key])``, keyed and ordered as ``runs``; finished runs are cached.

    Args:
        task: a module-level function returning a JSON-serialisable dict.
        runs: run key (letters, digits, spaces and ``+-_.,=/``; unique once made a file name) -> keyword
            arguments of ``task``.
        cache_dir: folder of the per-run cache files (created if needed), or None for no cache.
        backend: ``"local"`` (default: in this process, one run after the other) or ``"ray"``.
        cpus: Ray workers on the local instance (default: every core); ignored with ``address``.
        address: an existing Ray cluster to submit to (default: ``RAY_ADDRESS`` if set, else a local
            instance).
        progress: a progress bar counting finished runs.
    """
    if backend not in BACKENDS:
        raise ValueError(f"backend must be one of {BACKENDS}, got {backend!r}")
    if cpus is not None and cpus < 1:
        raise ValueError(f"cpus must be at least 1, got {cpus}")
    names = {key: cache_name(key) for key in runs}
    if len(set(names.values())) != len(names):
        raise ValueError(
            "two run keys give the same cache file name; make the keys differ in letters or digits"
        )
    files = {
        key: None if cache_dir is None else Path(cache_dir) / f"{name}.json" for key, name in names.items()
    }
    if cache_dir is not None:
        Path(cache_dir).mkdir(parents=True, exist_ok=True)
    params = {key: _json_round_trip(value) for key, value in runs.items()}
    results = {key: cached for key in runs if (cached := _read_cache(files[key], params[key])) is not None}
    todo = [key for key in runs if key not in results]
    bar = _progress_bar(len(runs), len(results), progress)
    finished = (
        _execute_local(task, todo, params)
        if backend == "local"
        else _execute_ray(task, todo, params, cpus, address)
    )
    for key, result, timing in finished:
        if files[key] is not None:
            _write_cache(files[key], key, params[key], result, timing)
        results[key] = _json_round_trip(result)
        bar.update(1)
    bar.close()
    return {key: results[key] for key in runs}


@dataclass(frozen=True)
class Grid:
    """Cells x seeds of one task: run ``key.format(name=NAME, seed=S)`` is ``task(**params(NAME, cell, S))``.

    Args:
        task: a module-level function returning a JSON-serialisable dict (:func:`run_grid`).
        cells: cell name -> what ``params`` makes a run's arguments from (a config, say).
        seeds: every cell's seeds.
        params: ``(name, cell, seed) -> task's keyword arguments``.
        key: the run key's pattern (default ``"{name} seed={seed}"``; without ``{seed}``, one seed only).
        by_seed: order the runs seed by seed (every cell's first seed first) instead of cell by cell: the order
            they start in.
    """

    task: Task
    cells: dict[str, Any]
    seeds: Sequence[int]
    params: Callable[[str, Any, int], dict]
    key: str = "{name} seed={seed}"
    by_seed: bool = False

    def run_key(self, name: str, seed: int) -> str:
        return self.key.format(name=name, seed=seed)

    def runs(self) -> dict[str, dict]:
        """Run key -> the task's arguments, in the order the runs start."""
        if "{seed}" not in self.key and len(self.seeds) > 1:
            raise ValueError(f"key {self.key!r} has no {{seed}}: give one seed, not {list(self.seeds)}")
        pairs = (
            [(name, seed) for seed in self.seeds for name in self.cells]
            if self.by_seed
            else [(name, seed) for name in self.cells for seed in self.seeds]
        )
        return {self.run_key(name, seed): self.params(name, self.cells[name], seed) for name, seed in pairs}

    def by_cell(self, results: dict[str, dict]) -> dict[str, list[dict]]:
        """Each cell's results in the order of the seeds, for the cells whose every seed is in ``results``
        (run key -> result), in the order of the cells."""
        keys = {name: [self.run_key(name, seed) for seed in self.seeds] for name in self.cells}
        return {name: [results[k] for k in ks] for name, ks in keys.items() if all(k in results for k in ks)}

    def run(
        self, cache_dir: str | Path | None = None, *, finished_only: bool = False, **options
    ) -> dict[str, list[dict]]:
        """Run (or resume) the grid through :func:`run_grid` (``options`` go to it) and return
        :meth:`by_cell`. With ``finished_only`` nothing runs: only the cells whose every seed ``cache_dir``
        has finished (a snapshot of a grid still in progress)."""
        if finished_only and cache_dir is None:
            raise ValueError("finished_only reads the cache: give cache_dir")
        runs = self.runs()
        results = cached(runs, cache_dir) if finished_only else run_grid(self.task, runs, cache_dir, **options)
        return self.by_cell(results)


def cached(runs: dict[str, dict], cache_dir: str | Path) -> dict[str, dict]:
    """The results of the runs of ``runs`` that ``cache_dir`` already holds (same params), without running the
    others: what a grid still in progress has finished."""
    return {
        key: result
        for key, value in runs.items()
        if (result := _read_cache(Path(cache_dir) / f"{cache_name(key)}.json", _json_round_trip(value)))
        is not None
    }


def timings(runs: dict[str, dict], cache_dir: str | Path) -> dict[str, dict]:
    """The recorded ``{"wall": s, "cpu": s, "host": ..., "finished": ...}`` of each cached run of ``runs``."""
    cache_dir = Path(cache_dir)
    out = {}
    for key in runs:
        path = cache_dir / f"{cache_name(key)}.json"
        if path.exists():
            out[key] = json.loads(path.read_text(encoding="utf-8"))["timing"]
    return out


def timing_summary(cache_dir: str | Path) -> str:
    """One line on every cached run in ``cache_dir``: how many, their summed wall and CPU time, their
    hosts."""
    records = [
        json.loads(path.read_text(encoding="utf-8"))["timing"]
        for path in sorted(Path(cache_dir).glob("*.json"))
    ]
    if not records:
        return "no cached runs"
    wall = sum(r["wall"] for r in records)
    cpu = [r["cpu"] for r in records if r.get("cpu") is not None]
    hosts = sorted({r["host"] for r in records})
    cpu_text = f", {sum(cpu):.0f} s CPU over {len(cpu)} of them" if cpu else ""
    return f"{len(records)} runs, {wall:.0f} s wall summed over runs{cpu_text}; hosts: {', '.join(hosts)}"


def finish_span(cache_dir: str | Path) -> str:
    """When the cached runs in ``cache_dir`` finished: ``"FIRST .. LAST"`` (UTC, to the minute)."""
    ends = sorted(
        json.loads(path.read_text(encoding="utf-8"))["timing"]["finished"][:16]
        for path in Path(cache_dir).glob("*.json")
    )
    return f"{ends[0]} .. {ends[-1]} UTC" if ends else "no cached runs"


def curves(results: dict, name: str):
    """Evaluation steps and the ``(seeds, evaluations)`` array of greedy returns of configuration ``name``,
    from a results file that keeps ``results["runs"][name]`` as one dict per seed with ``eval_steps`` and
    ``eval_returns`` (the CartPole DQN and Pendulum PPO results do)."""
    import numpy as np

    runs = results["runs"][name]
    return np.array(runs[0]["eval_steps"]), eval_returns(runs)


def eval_returns(runs: list[dict]):
    """The ``(seeds, evaluations)`` array of a cell's greedy evaluation returns (each run's
    ``"eval_returns"``)."""
    import numpy as np

    return np.array([run["eval_returns"] for run in runs])


def cache_name(key: str) -> str:
    """The file name (without ``.json``) of a run key: runs of anything but letters and digits become
    ``-``."""
    if not re.fullmatch(r"[\w +\-.,=/]+", key):
        raise ValueError(f"run key {key!r} may hold only letters, digits, spaces and +-_.,=/")
    return re.sub(r"[^A-Za-z0-9_]+", "-", key).strip("-")


def timed(task: Task, params: dict) -> tuple[dict, dict]:
    """``task(**params)`` and its timing: wall and process CPU seconds, host and finishing time (UTC)."""
    start, start_cpu = time.perf_counter(), time.process_time()
    result = task(**params)
    timing = {
        "wall": round(time.perf_counter() - start, 3),
        "cpu": round(time.process_time() - start_cpu, 3),
        "host": platform.node() or "unknown",
        "finished": datetime.datetime.now(datetime.timezone.utc).strftime("%Y-%m-%d %H:%M:%S UTC"),
    }
    return result, timing


def _execute_local(task: Task, todo: list[str], params: dict[str, dict]):
    for key in todo:
        yield (key, *timed(task, params[key]))


def _execute_ray(task: Task, todo: list[str], params: dict[str, dict], cpus: int | None, address: str | None):
    if not todo:
        return
    import ray  # imported here: only grids that run through Ray need it

    started_here = not ray.is_initialized()
    if started_here:
        address = address or os.environ.get("RAY_ADDRESS")
        options: dict[str, Any] = dict(include_dashboard=False, log_to_driver=False, configure_logging=False)
        if address:
            ray.init(address=address, **options)
        else:
            ray.init(num_cpus=cpus or os.cpu_count(), **options)
    try:
        remote = ray.remote(num_cpus=1)(timed)
        pending = {remote.remote(task, params[key]): key for key in todo}
        while pending:
            done, _ = ray.wait(list(pending), num_returns=1)
            for ref in done:
                yield (pending.pop(ref), *ray.get(ref))
    finally:
        if started_here:
            ray.shutdown()


def _read_cache(path: Path | None, params: dict) -> dict | None:
    """The cached result if ``path`` holds a finished run with exactly these params (else None: run it)."""
    if path is None or not path.exists():
        return None
    try:
        record = json.loads(path.read_text(encoding="utf-8"))
    except json.JSONDecodeError:
        return None  # a file cut short by an interruption: run it again
    return record["result"] if record.get("params") == params else None


def _write_cache(path: Path, key: str, params: dict, result: dict, timing: dict) -> None:
    record = {"key": key, "params": params, "timing": timing, "result": result}
    partial = path.with_suffix(".part")
    partial.write_text(json.dumps(record, indent=1) + "\n", encoding="utf-8")
    partial.replace(path)  # atomic: a reader never sees half a file


def _json_round_trip(value: Any) -> Any:
    return json.loads(json.dumps(value))


def _progress_bar(total: int, done: int, enabled: bool):
    from course_lib.budget import progress

    return progress(total=total, initial=done, disable=not enabled, unit="run", desc="runs")


__all__ = ["BACKENDS", "Grid", "cache_name", "cached", "curves", "eval_returns", "finish_span", "run_grid", "timed",
           "timing_summary", "timings"]
