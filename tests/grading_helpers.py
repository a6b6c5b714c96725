"""Helpers for the tests that run the grader's command line on notebooks."""

import json
import os
import subprocess
import sys
from pathlib import Path

import nbformat
from nbformat.v4 import new_code_cell, new_notebook

from course_lib.grading.registry import get
from course_lib.grading.runner import _evaluate, run_check

ROOT = Path(__file__).resolve().parents[1]


def assert_diagnosed(exercise_id, mutant, phrase, *, absent=()):
    """The check fails ``mutant`` with a hint holding ``phrase``, naming no library file (a learner's error points
    at the learner's line) and none of the ``absent`` texts."""
    result = run_check(exercise_id, mutant)
    assert not result.passed and phrase in result.message, result.message
    for text in ("course_lib", *absent):
        assert text not in result.message, result.message


def assert_diagnosed_through_the_wire(call, exercise_id, mutant, phrase):
    """The same diagnosis when the learner's function runs behind the batch grader's wire (``call`` fixture)."""
    result = _evaluate(get(exercise_id), call(mutant), seed=123)
    assert not result.passed and phrase in result.message, result.message


def grade(notebooks, tmp_path, timeout=300, args=(), cwd=ROOT, env=None):
    """Run ``python -m course_lib.grading grade --json OUT ... -- NOTEBOOKS``; returns (exit status, rows of its
    JSON, printed table)."""
    out = tmp_path / "grades.json"
    command = [sys.executable, "-m", "course_lib.grading", "grade", "--json", str(out), "--timeout", str(timeout),
               *args, "--", *map(str, notebooks)]
    done = subprocess.run(command, capture_output=True, text=True, cwd=cwd, env={**os.environ, **(env or {})},
                          timeout=60 * len(notebooks) + 4 * timeout)
    rows = json.loads(out.read_text())["rows"] if out.exists() else []
    return done.returncode, rows, done.stdout + done.stderr


def by_notebook(rows):
    grouped = {}
    for row in rows:
        grouped.setdefault(Path(row["notebook"]).name, []).append(row)
    return grouped


def notebook(path, *sources):
    """Write a notebook of code cells with these sources to ``path``; returns the path."""
    nbformat.write(new_notebook(cells=[new_code_cell(s) for s in sources]), path)
    return path


GOOD_00 = ("import numpy as np\n"
           "def discounted_return(rewards, gamma):\n"
           "    return float(np.sum(np.asarray(rewards) * gamma ** np.arange(len(rewards))))")


def require_the_sandbox():
    """Skip (outside CI only) where bubblewrap's sandbox cannot start; under CI the sandbox tests must run."""
    import pytest

    from course_lib.grading.batch import sandbox_protection

    off = sandbox_protection().off
    if off and not os.environ.get("CI"):
        pytest.skip("the grader's sandbox is off here: " + "; ".join(sorted(set(off.values()))))
