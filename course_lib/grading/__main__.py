"""Command line: ``python -m course_lib.grading build [--check]`` and ``... grade NB [NB ...] [--json OUT]``."""

from __future__ import annotations

import argparse
import signal
import sys
from pathlib import Path

from course_lib.grading.batch import Limits, exit_status, format_table, grade_batch, sandbox_protection
from course_lib.grading.build import MarkerError, build

ROOT = Path(__file__).resolve().parents[2]


def _positive(text: str) -> float:
    value = float(text)
    if value <= 0:
        raise argparse.ArgumentTypeError(f"must be a positive number of seconds, got {text}")
    return value


def _count(text: str) -> int:
    value = int(text)
    if value < 0:
        raise argparse.ArgumentTypeError(f"must be 0 (no limit) or a positive whole number, got {text}")
    return value


def _gigabytes(text: str) -> int:
    value = float(text)
    if value < 0:
        raise argparse.ArgumentTypeError(f"must be 0 (no limit) or a positive number of GB, got {text}")
    return int(value * 2**30)


def parser() -> argparse.ArgumentParser:
    top = argparse.ArgumentParser(prog="python -m course_lib.grading", description=__doc__)
    commands = top.add_subparsers(dest="command", required=True)
    b = commands.add_parser("build", help="write exercises/ from solutions/")
    b.add_argument("--check", action="store_true", help="only report stale exercise notebooks (exit 1 if any)")
    b.add_argument("--solutions", type=Path, default=ROOT / "solutions")
    b.add_argument("--exercises", type=Path, default=ROOT / "exercises")
    g = commands.add_parser("grade", help="run notebooks headless and grade their checks")
    g.add_argument("notebooks", nargs="+", type=Path)
    g.add_argument("--json", type=Path, help="write the results as JSON to this file (rewritten after each notebook)")
    g.add_argument("--timeout", type=_positive, default=600.0,
                   help="CPU seconds allowed per notebook's kernel (default 600)")
    g.add_argument("--wall-timeout", type=_positive, default=None,
                   help="wall-clock backstop per notebook in seconds (default: 4 x --timeout + 60)")
    g.add_argument("--memory", type=_gigabytes, default=4 * 2**30, help="address space per kernel in GB (default 4)")
    g.add_argument("--max-processes", type=_count, default=256,
                   help="processes and threads a kernel may add to your user's (default 256)")
    g.add_argument("--max-output", type=_count, default=1_000_000,
                   help="characters of output kept per notebook before it is stopped (default 1,000,000)")
    g.add_argument("--seed", type=_count, default=None,
                   help="seed of the test cases (default: a fresh secret one per run; printed to reproduce it)")
    g.add_argument("--max-notebook-mb", type=_positive, default=50.0,
                   help="largest submission read, in MB (default 50); a larger one is reported, not parsed")
    g.add_argument("--disk", type=_gigabytes, default=2**30,
                   help="GB a notebook may write in its private folder (default 1)")
    g.add_argument("--require-sandbox", action="store_true",
                   help="refuse to grade (exit 4) unless every protection of the sandbox is on")
    g.add_argument("--full", action="store_true", help="run experiments at full size (default: quick mode)")
    return top


def main(argv: list[str] | None = None) -> int:
    """Exit status of ``grade``: 0 all graded, 1 some notebook not gradable, 2 bad arguments, 3 a grader error,
    4 ``--require-sandbox`` and some protection of the sandbox is off."""
    args = parser().parse_args(argv)
    if args.command == "grade":
        try:
            return _grade(args)
        except Exception as err:  # the grader's own failure, outside any one notebook
            print(f"internal error of the grader: {type(err).__name__}: {err}".splitlines()[0], file=sys.stderr)
            return 3
    if args.command == "build":
        if not args.solutions.is_dir():
            print(f"no solutions folder at {args.solutions}", file=sys.stderr)
            return 2
        try:
            stale = build(args.solutions, args.exercises, check_only=args.check)
        except MarkerError as err:
            print(f"cannot build: {err}", file=sys.stderr)
            return 1
        if args.check:
            if stale:
                print("exercises/ is out of date; run `python -m course_lib.grading build`. Stale: " + ", ".join(stale))
                return 1
            print("exercises/ is up to date.")
        else:
            print(f"wrote {len(stale)} exercise notebook(s)" + (": " + ", ".join(stale) if stale else ""))
    return 0


def _stop(signum, frame):
    """SIGTERM or SIGHUP: stop as on an error, so that the sandboxes, folders and cgroups are removed first."""
    raise SystemExit(128 + signum)


def _grade(args) -> int:
    signal.signal(signal.SIGTERM, _stop)
    signal.signal(signal.SIGHUP, _stop)
    if args.json is not None and any(args.json.resolve() == nb.resolve() for nb in args.notebooks):
        print(f"--json {args.json} is one of the notebooks to grade (write `grade -- FILES` to pass file names "
              "that start with --)", file=sys.stderr)
        return 2
    protection = sandbox_protection()
    print(protection.line(), file=sys.stderr, flush=True)
    if args.require_sandbox and protection.off:
        print("not grading: --require-sandbox and the protections above are off", file=sys.stderr)
        return 4
    limits = Limits(cpu_timeout=args.timeout, wall_timeout=args.wall_timeout or 0.0, memory_bytes=args.memory,
                    max_processes=args.max_processes, output_limit=args.max_output, disk_bytes=args.disk,
                    notebook_bytes=int(args.max_notebook_mb * 2**20))
    rows, seed = grade_batch(args.notebooks, limits, seed=args.seed, full=args.full, json_path=args.json,
                             progress=lambda path: print(f"grading {path} ...", file=sys.stderr, flush=True),
                             protection=protection)
    print(format_table(rows))
    print(f"test cases drawn with --seed {seed}", file=sys.stderr)
    return exit_status(rows)


if __name__ == "__main__":
    sys.exit(main())
