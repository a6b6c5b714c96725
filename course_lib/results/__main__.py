"""``python -m course_lib.results make NAME [--out DIR] [--cache DIR] [--local | --cpus N | --address ADDR |
--finished]``: run a result maker's experiment (:mod:`course_lib.results.protocol`) and write its README."""

from __future__ import annotations

import argparse
import importlib
import pkgutil
import shlex
import sys
import time
from pathlib import Path

from course_lib.results import RESULTS_DIR
from course_lib.results.protocol import Experiment, machine, write_readme


def makers() -> list[str]:
    """The result makers: the modules of this package that declare an ``EXPERIMENT``."""
    names = []
    for info in pkgutil.iter_modules([str(RESULTS_DIR)]):
        if not info.name.startswith("_") and isinstance(getattr(_module(info.name), "EXPERIMENT", None), Experiment):
            names.append(info.name)
    return sorted(names)


def main(argv: list[str] | None = None) -> int:
    argv = sys.argv[1:] if argv is None else argv
    parser = argparse.ArgumentParser(prog="python -m course_lib.results")
    commands = parser.add_subparsers(dest="command", required=True)
    make = commands.add_parser("make", help="run (or resume) one result maker")
    make.add_argument("name", help="one of: " + (", ".join(makers()) or "(none yet)"))
    make.add_argument("--out", type=Path, help="output folder (default: course_lib/results/NAME)")
    make.add_argument("--cache", type=Path, help="folder of the per-run cache files (default: OUT/runs)")
    where = make.add_mutually_exclusive_group()
    where.add_argument("--local", action="store_true", help="run in this process, one run after the other")
    where.add_argument("--cpus", type=int, help="workers of the embedded local Ray instance (default: all cores)")
    where.add_argument("--address", help="submit to an existing Ray cluster (default: RAY_ADDRESS if set)")
    where.add_argument("--finished", action="store_true",
                       help="run nothing: write the files from the runs the cache has finished (a grid in progress)")
    args = parser.parse_args(argv)
    if args.name not in makers():
        print(f"unknown result {args.name!r}; expected one of: {', '.join(makers()) or '(none yet)'}", file=sys.stderr)
        return 2
    if args.cpus is not None and args.cpus < 1:
        parser.error(f"--cpus must be at least 1, got {args.cpus}")
    out = args.out or RESULTS_DIR / args.name
    out.mkdir(parents=True, exist_ok=True)
    options = dict(backend="local" if args.local else "ray", cpus=args.cpus, address=args.address, cache_dir=args.cache)
    if args.finished:
        options = dict(cache_dir=args.cache, finished_only=True)
    start, start_cpu = time.perf_counter(), time.process_time()
    experiment = _module(args.name).EXPERIMENT
    recorded = experiment.make(out, **options)
    text = write_readme(out, f"python -m course_lib.results {shlex.join(argv)}", time.perf_counter() - start,
                        recorded, experiment.lab_report(out), cpu=time.process_time() - start_cpu)
    print(text, end="")
    return 0


def _module(name: str):
    return importlib.import_module(f"course_lib.results.{name}")


__all__ = ["machine", "main", "makers", "write_readme"]

if __name__ == "__main__":
    sys.exit(main())
