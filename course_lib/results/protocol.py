"""Experiments as one protocol: what a result maker declares, and everything the makers share.

A maker module declares one :class:`Experiment`, ``EXPERIMENT``: its grids (:class:`~course_lib.results.grid.Grid`,
cells x seeds of its ``run_one``), ``summarize`` (the finished runs -> the files it writes), the README's lines on
the grid, and its lab report (the measurement prose: how the runs were sized, what they cost, what was measured
on the way). The protocol supplies the rest:

- ``python -m course_lib.results make NAME`` (:mod:`course_lib.results.__main__`) calls :meth:`Experiment.make`:
  every grid run (or resumed) through :func:`~course_lib.results.grid.run_grid` (in process or on Ray), each run
  cached under ``OUT/runs/`` with its timing, then the files written from the cache;
- the generated ``README.md`` (:func:`write_readme`): command, date, machine, this command's wall and CPU time,
  the maker's lines, the runs' own summed wall and CPU time and when they finished, then the lab report;
- reading back: :meth:`Experiment.finished` (what a grid still in progress has cached), :meth:`Experiment.load`;
- the conversions every maker needs: a training :class:`~course_lib.training.History` as JSON lists
  (:func:`history_lists`) and summary rows of per-seed measures over a cell's seeds (:func:`summary_rows`).

Every file is a pure function of the cached runs, so a committed result regenerates byte for byte from its
committed cache: only the README's command, date and wall-time lines record the regeneration itself.
"""

from __future__ import annotations

import contextlib
import datetime
import json
import os
import platform
from collections.abc import Callable, Iterator, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
import torch

from course_lib.metrics import mean_ci
from course_lib.results import RESULTS_DIR, grid
from course_lib.results.grid import Grid, eval_returns


@dataclass(frozen=True)
class Experiment:
    """A result maker's declaration.

    Args:
        name: the result's folder under ``course_lib/results/`` (the ``NAME`` of ``make NAME``).
        grids: ``(**sizes) -> [Grid, ...]``: the grids, run in this order (read when called, so a test can
            shrink a maker's module constants).
        summarize: ``(cells of the first grid, cells of the second, ..., **sizes) -> {file name: content}``,
            each grid's finished cells as :meth:`Grid.by_cell <course_lib.results.grid.Grid.by_cell>` gives them;
            a dict or list is written as JSON (``indent=1``), bytes as they are.
        records: ``(**sizes) -> {README line name: value}``: what the README says of the grid (seeds, steps,
            environment, torch settings); the protocol adds the runs' timing.
        report: the lab report, Markdown appended to the README; or ``(out_dir) -> Markdown``, written after the
            files (a report of tables computed from them).
        sizes: the sizes :meth:`make` may be given instead of the defaults (a test's tiny grid), passed to
            ``grids``, ``summarize`` and ``records``.
        json_newline: end each JSON file with a newline (kept as each result was first written).
        root: the folder that holds the result's folder (default: this package's, where results are committed).
    """

    name: str
    grids: Callable[..., list[Grid]]
    summarize: Callable[..., dict[str, Any]]
    records: Callable[..., dict[str, Any]]
    report: str | Callable[[Path], str] = ""
    sizes: dict[str, Any] = field(default_factory=dict)
    json_newline: bool = False
    root: Path = RESULTS_DIR

    @property
    def folder(self) -> Path:
        """``ROOT/NAME`` (``course_lib/results/NAME``): where the committed files and the cache (``runs/``)
        are."""
        return Path(self.root) / self.name

    def runs(self, **sizes) -> dict[str, dict]:
        """Every run of every grid: run key -> ``run_one``'s arguments."""
        return {key: params for g in self.grids(**self._sizes(sizes)[0]) for key, params in g.runs().items()}

    def make(self, out_dir: str | Path | None = None, **options) -> dict[str, Any]:
        """Run (or resume) every grid, caching each run under ``out_dir/runs/`` (or ``cache_dir``), and write
        ``summarize``'s files into ``out_dir`` (default :attr:`folder`). ``options`` may hold :attr:`sizes`
        and ``finished_only`` (run nothing: write the files from the cells the cache has finished, a snapshot of
        a grid in progress); the others go to :func:`~course_lib.results.grid.run_grid` (backend, cpus,
        address, progress). Returns the README's lines on the grid."""
        sizes, options = self._sizes(options)
        out_dir = Path(out_dir or self.folder)
        cache_dir = Path(options.pop("cache_dir", None) or out_dir / "runs")
        out_dir.mkdir(parents=True, exist_ok=True)
        finished = [g.run(cache_dir, **options) for g in self.grids(**sizes)]
        self.write(out_dir, self.summarize(*finished, **sizes))
        return {
            **self.records(**sizes),
            "runs": grid.timing_summary(cache_dir),
            "runs finished": grid.finish_span(cache_dir),
        }

    def finished(self, cache_dir: str | Path | None = None, **sizes) -> list[dict[str, list[dict]]]:
        """Each grid's cells whose every seed the cache (default: the committed ``runs/``) holds, running
        nothing: what a grid still in progress has finished."""
        cache_dir = Path(cache_dir or self.folder / "runs")
        return [g.run(cache_dir, finished_only=True) for g in self.grids(**self._sizes(sizes)[0])]

    def files(self, cache_dir: str | Path | None = None, **sizes) -> dict[str, Any]:
        """``summarize``'s files (name -> content) from the cells the cache (default: the committed ``runs/``)
        has finished, running and writing nothing: what a lesson reads of a grid still in progress."""
        return self.summarize(*self.finished(cache_dir, **sizes), **self._sizes(sizes)[0])

    def write(self, out_dir: Path, files: dict[str, Any]) -> None:
        """Write each ``{file name: content}`` into ``out_dir``: JSON for a dict or list, bytes as they are."""
        for filename, content in files.items():
            if isinstance(content, bytes):
                (out_dir / filename).write_bytes(content)
            else:
                text = json.dumps(content, indent=1) + ("\n" if self.json_newline else "")
                (out_dir / filename).write_text(text, encoding="utf-8")

    def lab_report(self, out_dir: str | Path | None = None) -> str:
        """The README's lab report: :attr:`report`, or what it gives for the files written in ``out_dir``
        (default :attr:`folder`)."""
        return self.report(Path(out_dir or self.folder)) if callable(self.report) else self.report

    def file(self, filename: str) -> Path:
        """The committed file ``filename`` of this result (it may not be made yet)."""
        return self.folder / filename

    def load(self, filename: str, path: str | Path | None = None) -> Any:
        """The JSON content of ``path`` (default: the committed ``filename``)."""
        return json.loads(Path(path or self.file(filename)).read_text(encoding="utf-8"))

    def _sizes(self, options: dict) -> tuple[dict, dict]:
        options = dict(options)
        unknown = [key for key in options if key not in self.sizes and key not in GRID_OPTIONS]
        if unknown:
            raise TypeError(f"{self.name} takes sizes {sorted(self.sizes)} and {GRID_OPTIONS}, got {unknown}")
        return {key: options.pop(key, value) for key, value in self.sizes.items()}, options


GRID_OPTIONS = ("backend", "cpus", "address", "progress", "cache_dir", "finished_only")


@contextlib.contextmanager
def one_torch_thread(flush_denormal: bool = False) -> Iterator[None]:
    """One torch thread while a run trains (each grid run has a core of its own; small networks are fastest on
    one thread), and with ``flush_denormal`` denormal numbers flushed to zero (the slow arithmetic of Adam's tiny
    second moments); the thread count is restored afterwards, and flushing switched off."""
    threads = torch.get_num_threads()
    torch.set_num_threads(1)
    if flush_denormal:
        torch.set_flush_denormal(True)
    try:
        yield
    finally:
        torch.set_num_threads(threads)
        if flush_denormal:
            torch.set_flush_denormal(False)


def machine() -> str:
    """This machine in one line: host, system, CPUs and Python."""
    return (
        f"{platform.node() or 'unknown host'}: {platform.system()} {platform.machine()}, {os.cpu_count()} CPUs, "
        f"Python {platform.python_version()}"
    )


def write_readme(
    out: Path, command: str, wall: float, recorded: dict, report: str = "", cpu: float | None = None
) -> str:
    """Write ``out/README.md``: the result's name, the command that made it, the date, the machine, the
    command's wall time (and its process's CPU time), what the maker ``recorded``, then its lab ``report``;
    returns the text."""
    cpu_text = "" if cpu is None else f", {cpu:.0f} s CPU in its process"
    lines = [
        f"# Results: {out.name}",
        "",
        f"- command: `{command}`",
        f"- date: {datetime.datetime.now(datetime.timezone.utc):%Y-%m-%d %H:%M UTC}",
        f"- machine: {machine()}",
        f"- wall time of this command: {wall:.0f} s{cpu_text} (runs found in the cache are not re-run)",
    ]
    lines += [f"- {key}: {value}" for key, value in recorded.items()]
    text = "\n".join(lines) + "\n" + (f"\n{report.strip()}\n" if report.strip() else "")
    (out / "README.md").write_text(text, encoding="utf-8")
    return text


def history_lists(history, *names: str, digits: dict[str, int] | None = None) -> dict[str, list]:
    """``{name: values as a list}`` for each ``name`` of a training History (an array field such as
    ``"episode_returns"`` or ``"eval_steps"``, else one of its ``metrics``), in the order given; the values of a
    name in ``digits`` rounded to that many decimals."""
    digits = digits or {}
    out = {}
    for name in names:
        values = getattr(history, name) if name in HISTORY_ARRAYS else history.metrics[name]
        values = np.asarray(values).tolist()
        out[name] = [round(v, digits[name]) for v in values] if name in digits else values
    return out


HISTORY_ARRAYS = ("episode_returns", "episode_lengths", "episode_end_steps", "update_steps", "eval_steps",
                  "eval_returns")


def config_grid(task: Callable[..., dict], configs: dict[str, dict], seeds: Sequence[int], **common) -> Grid:
    """The grid of agent configurations x seeds: run ``"NAME seed=S"`` is
    ``task(config=configs[NAME], seed=S, **common)``."""
    return Grid(task, configs, seeds, lambda name, config, seed: dict(config=config, seed=seed, **common))


def config_results(
    runs: dict[str, list[dict]], configs: dict[str, dict], seeds: Sequence[int], env_id: str, steps: int,
    eval_every: int, eval_episodes: int,
) -> dict:
    """The results file of a :func:`config_grid` with greedy evaluations: its settings and every
    configuration's runs (``runs``, as :meth:`Grid.by_cell <course_lib.results.grid.Grid.by_cell>` gives
    them)."""
    return {
        "env_id": env_id,
        "steps": steps,
        "seeds": list(seeds),
        "eval_every": eval_every,
        "eval_episodes": eval_episodes,
        "configs": configs,
        "runs": runs,
    }


def summary_rows(
    cells: dict[str, list[dict]],
    measures: dict[str, Callable[[list[dict]], Sequence[float]]],
    means: Sequence[str] = (),
) -> list[dict]:
    """One row per cell (name -> its seeds' results): ``name``; for each measure ``m`` (a cell's runs -> one
    value per seed) the mean over seeds ``m`` and its 95% CI half-width ``m_ci``
    (:func:`course_lib.metrics.mean_ci`); for each field of ``means`` its plain mean over the runs; ``seeds``."""
    rows = []
    for name, runs in cells.items():
        row: dict[str, Any] = {"name": name}
        for measure, of in measures.items():
            mean, half = mean_ci(np.asarray(of(runs), dtype=float))
            row[measure], row[f"{measure}_ci"] = float(mean), float(half)
        row.update({key: float(np.mean([run[key] for run in runs])) for key in means})
        row["seeds"] = len(runs)
        rows.append(row)
    return rows


__all__ = ["Experiment", "Grid", "config_grid", "config_results", "eval_returns", "history_lists", "machine",
           "one_torch_thread", "summary_rows", "write_readme"]
