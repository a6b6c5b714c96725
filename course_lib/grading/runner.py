"""Run one check on a learner's function, safely.

The check runs in a forked child process (where the platform can fork), so that nothing the learner's code does
(an infinite loop, ``sys.exit()``, ``os._exit()``, a crash, a flood of prints, a mutated global) can hurt the
notebook's kernel. The child may use the exercise's time limit in CPU seconds (``RLIMIT_CPU``), so a busy machine
does not fail a correct answer; the parent kills it after a wall-clock backstop of three times that plus 5 s
(for a function that sleeps or waits). Where ``fork`` is
not available (Windows) the check runs in-process, still catching exceptions and capping printed output.
"""

from __future__ import annotations

import io
import math
import os
import pickle
import select
import signal
import sys
import time
import traceback
import zlib
from dataclasses import asdict, dataclass
from pathlib import Path
from typing import Callable

import numpy as np

from course_lib.grading.expect import CheckFailed
from course_lib.grading.registry import Exercise, get

PRINT_LIMIT = 10_000  # characters a learner's function may print during a check before it fails
PRINT_SHOWN = 600  # characters of that output shown under the verdict
PRINT_LINES_SHOWN = 8
_COURSE_DIR = str(Path(__file__).resolve().parents[1])
_LIBRARY_DIRS = tuple({os.path.dirname(os.__file__), os.path.dirname(np.__path__[0])})


@dataclass
class CheckResult:
    """The outcome of one check: what the notebook prints and the grader records."""

    exercise: str
    passed: bool
    points: int
    max_points: int
    message: str
    output: str = ""
    seconds: float = 0.0

    def verdict(self) -> str:
        mark = "PASS" if self.passed else "FAIL"
        text = f"[{mark}] {self.exercise}: {self.points}/{self.max_points} points. {self.message}"
        if self.output:
            lines = self.output.splitlines()
            shown = lines[:PRINT_LINES_SHOWN] + ([f"... ({len(lines) - PRINT_LINES_SHOWN} more lines)"]
                                                 if len(lines) > PRINT_LINES_SHOWN else [])
            text += "\n  your function printed:\n" + "\n".join("    " + line for line in shown)
        return text

    def to_dict(self) -> dict:
        return asdict(self)


class _PrintFlood(BaseException):
    """Raised inside the learner's code when it prints far more than any check needs."""


class _BoundedWriter(io.TextIOBase):
    """A stdout replacement that keeps the first characters written and counts the rest."""

    def __init__(self, hard_limit: int) -> None:
        self.kept: list[str] = []
        self.count = 0
        self.hard_limit = hard_limit

    def write(self, text: str) -> int:
        if self.count < PRINT_SHOWN:
            self.kept.append(text[: PRINT_SHOWN - self.count])
        self.count += len(text)
        if self.count > self.hard_limit:
            raise _PrintFlood()
        return len(text)

    def skip(self, count: int) -> None:
        """Count ``count`` more characters without keeping them (printed elsewhere and cut there)."""
        self.count += count
        if self.count > self.hard_limit:
            raise _PrintFlood()

    def text(self) -> str:
        shown = "".join(self.kept)
        return shown + (f"\n... ({self.count - len(shown)} more characters)" if self.count > len(shown) else "")


def default_seed(exercise_id: str) -> int:
    """The seed of an exercise's randomised cases: fixed per exercise, so grading is reproducible."""
    return zlib.crc32(exercise_id.encode())


def run_check(exercise_id: str, fn: Callable, *, seed: int | None = None,
              time_limit: float | None = None) -> CheckResult:
    """Run the check of ``exercise_id`` on ``fn`` and return a :class:`CheckResult` (never raises for learner errors).

    Args:
        exercise_id: e.g. ``"01.q_learning_update"``. An unknown id raises KeyError (an authoring error).
        fn: the learner's function.
        seed: seed of the check's random cases (default: fixed per exercise).
        time_limit: CPU seconds before the check is stopped (default: the exercise's own limit).
    """
    ex = get(exercise_id)
    if not callable(fn):
        return _failed(ex, f"check expects your function itself (e.g. `{exercise_id.split('.')[1]}`, without "
                           f"parentheses), but got {type(fn).__name__}.")
    seed = default_seed(exercise_id) if seed is None else seed
    limit = ex.time_limit if time_limit is None else time_limit
    start = time.perf_counter()
    if hasattr(os, "fork"):
        result = _run_forked(ex, fn, seed, limit)
    else:
        result = _evaluate(ex, fn, seed)
    result.seconds = round(time.perf_counter() - start, 3)
    return result


def _failed(ex: Exercise, message: str, output: str = "") -> CheckResult:
    return CheckResult(ex.id, False, 0, ex.points, message, output)


def _evaluate(ex: Exercise, fn: Callable, seed: int) -> CheckResult:
    """Run the check in this process, turning every learner-side failure into a failed result."""
    writer = _BoundedWriter(hard_limit=10 * PRINT_LIMIT)  # stop a flood early: a busy machine must not time it out
    saved = sys.stdout, sys.stderr
    sys.stdout = sys.stderr = writer
    try:
        ex.check(fn, np.random.default_rng(seed))
        outcome = None
    except CheckFailed as failure:
        outcome = f"Not yet: {failure}"
    except _PrintFlood:
        outcome = "flood"
    except NotImplementedError:
        outcome = "Not answered yet: replace the `raise NotImplementedError` line with your code."
    except BaseException as err:  # the learner's exception, SystemExit and KeyboardInterrupt included
        outcome = _describe_exception(err)
    finally:
        sys.stdout, sys.stderr = saved
    if outcome == "flood" or writer.count > PRINT_LIMIT:
        return _failed(ex, f"Your function printed {writer.count:,} characters (the limit is {PRINT_LIMIT:,}): "
                           "remove the print statements inside it and run the check again.", writer.text())
    if outcome is not None:
        return _failed(ex, outcome, writer.text())
    return CheckResult(ex.id, True, ex.points, ex.points, "Well done.", writer.text())


def _describe_exception(err: BaseException) -> str:
    """One line for the exception, plus the learner's own frames of the traceback (library frames left out).

    An exception that carries ``learner_description`` was described where it happened (in a learner's kernel).
    """
    if getattr(err, "learner_description", None):
        return err.learner_description
    if isinstance(err, SystemExit):
        return "Your code called sys.exit() (or exit()); a function under test should return a value instead."
    if isinstance(err, KeyboardInterrupt):
        return "The check was interrupted."
    frames = [f for f in traceback.extract_tb(err.__traceback__)
              if not f.filename.startswith(_COURSE_DIR) and not f.filename.startswith(_LIBRARY_DIRS)]
    if not frames:  # raised inside the check or a library while it handled the returned value
        return (f"The check could not use what your function returned ({type(err).__name__}: {err}). "
                "Check the type and shape the exercise asks for.")
    lines = [f"Your code raised {type(err).__name__}: {err}"]
    for frame in frames[-3:]:
        lines.append(f"  in {frame.name}, line {frame.lineno}: {(frame.line or '').strip()}")
    return "\n".join(lines)


def _run_forked(ex: Exercise, fn: Callable, seed: int, limit: float) -> CheckResult:
    """Evaluate in a forked child; the parent reads the pickled result or reports a time-out or a dead child."""
    sys.stdout.flush()
    sys.stderr.flush()
    read_end, write_end = os.pipe()
    pid = os.fork()
    if pid == 0:  # child: never return from this branch
        os.close(read_end)
        try:
            import resource  # POSIX, as fork is

            cpu = max(1, math.ceil(limit))
            resource.setrlimit(resource.RLIMIT_CPU, (cpu, cpu + 1))
            if "torch" in sys.modules:
                sys.modules["torch"].set_num_threads(1)  # OpenMP pools do not survive fork
            payload = pickle.dumps(_evaluate(ex, fn, seed))
        except BaseException as err:  # e.g. an unpicklable result: report it rather than hang
            payload = pickle.dumps(_failed(ex, f"The check itself failed: {type(err).__name__}: {err}"))
        with os.fdopen(write_end, "wb") as pipe:
            pipe.write(payload)
        os._exit(0)
    os.close(write_end)
    chunks, deadline, timed_out = [], time.monotonic() + 3 * limit + 5, False
    with os.fdopen(read_end, "rb") as pipe:
        while True:
            remaining = deadline - time.monotonic()
            if remaining <= 0:
                timed_out = True
                break
            ready, _, _ = select.select([pipe], [], [], remaining)
            if ready:
                chunk = os.read(pipe.fileno(), 1 << 16)
                if not chunk:
                    break
                chunks.append(chunk)
    if timed_out:
        os.kill(pid, signal.SIGKILL)
    _, status = os.waitpid(pid, 0)
    if timed_out:
        return _failed(ex, f"Your function did not finish within {3 * limit + 5:g} s: is it waiting for input or "
                           "sleeping?")
    if not chunks and os.WIFSIGNALED(status) and os.WTERMSIG(status) == signal.SIGXCPU:
        return _failed(ex, f"Your function did not finish within {limit:g} s of CPU time: look for an infinite loop "
                           "(a `while` whose condition never becomes false) or a far too large computation.")
    if not chunks:
        how = (f"was killed by signal {os.WTERMSIG(status)}" if os.WIFSIGNALED(status)
               else f"ended the process with exit status {os.WEXITSTATUS(status)} (os._exit?)")
        return _failed(ex, f"Your code {how} before the check finished.")
    return pickle.loads(b"".join(chunks))
