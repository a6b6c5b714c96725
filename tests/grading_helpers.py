"""Helpers for the tests that run the grader's command line on notebooks."""

import json
import os
import subprocess
import sys
from pathlib import Path

import nbformat
from nbformat.v4 import new_code_cell, new_notebook

ROOT = Path(__file__).resolve().parents[1]


def grade(notebooks, tmp_path, timeout=300, args=(), cwd=ROOT, env=None):
    """Run ``python -m course_lib.grading grade`` and return (exit status, rows of its JSON, printed table)."""
    out = tmp_path / "grades.json"
    command = [sys.executable, "-m", "course_lib.grading", "grade", *map(str, notebooks), "--json", str(out),
               "--timeout", str(timeout), *args]
    done = subprocess.run(command, capture_output=True, text=True, cwd=cwd, env={**os.environ, **(env or {})},
                          timeout=60 * len(notebooks) + 4 * timeout)
    rows = json.loads(out.read_text()) if out.exists() else []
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
