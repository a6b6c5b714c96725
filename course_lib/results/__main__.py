"""``python -m course_lib.results make NAME [--out DIR] [--cache DIR] [--local | --cpus N | --address ADDR]``:
run a result maker through the grid runner (:mod:`course_lib.results.grid`) and record how it was made."""

from __future__ import annotations

import argparse
import datetime
import importlib
import os
import pkgutil
import platform
import shlex
import sys
import time
from pathlib import Path

from course_lib.results import RESULTS_DIR


def makers() -> list[str]:
    """The result makers: the modules of this package that define ``make(out_dir, **grid_options)``."""
    names = []
    for info in pkgutil.iter_modules([str(RESULTS_DIR)]):
        if not info.name.startswith("_") and callable(getattr(_module(info.name), "make", None)):
            names.append(info.name)
    return sorted(names)


def machine() -> str:
    return (
        f"{platform.node() or 'unknown host'}: {platform.system()} {platform.machine()}, {os.cpu_count()} CPUs, "
        f"Python {platform.python_version()}"
    )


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
    args = parser.parse_args(argv)
    if args.name not in makers():
        print(f"unknown result {args.name!r}; expected one of: {', '.join(makers()) or '(none yet)'}", file=sys.stderr)
        return 2
    if args.cpus is not None and args.cpus < 1:
        parser.error(f"--cpus must be at least 1, got {args.cpus}")
    out = args.out or RESULTS_DIR / args.name
    out.mkdir(parents=True, exist_ok=True)
    options = dict(backend="local" if args.local else "ray", cpus=args.cpus, address=args.address, cache_dir=args.cache)
    start = time.perf_counter()
    recorded = _module(args.name).make(out, **options) or {}
    text = write_readme(out, f"python -m course_lib.results {shlex.join(argv)}", time.perf_counter() - start, recorded)
    print(text, end="")
    return 0


def write_readme(out: Path, command: str, wall: float, recorded: dict) -> str:
    """Write ``out/README.md``: the result's name, the command that made it, the date, the machine, the wall
    time and what the maker ``recorded``; returns the text."""
    lines = [
        f"# Results: {out.name}",
        "",
        f"- command: `{command}`",
        f"- date: {datetime.datetime.now(datetime.timezone.utc):%Y-%m-%d %H:%M UTC}",
        f"- machine: {machine()}",
        f"- wall time of this command: {wall:.0f} s (runs found in the cache are not re-run)",
    ]
    lines += [f"- {key}: {value}" for key, value in recorded.items()]
    text = "\n".join(lines) + "\n"
    (out / "README.md").write_text(text, encoding="utf-8")
    return text


def _module(name: str):
    return importlib.import_module(f"course_lib.results.{name}")


if __name__ == "__main__":
    sys.exit(main())
