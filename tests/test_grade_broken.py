"""Broken submissions are reported cleanly while the other notebooks of the same call are still graded."""

import shutil

import nbformat
from grading_helpers import ROOT, by_notebook, grade
from nbformat.v4 import new_code_cell, new_notebook


def _notebook(path, *sources):
    nbformat.write(new_notebook(cells=[new_code_cell(s) for s in sources]), path)
    return path


def test_broken_notebooks_are_reported_and_the_rest_graded(tmp_path):
    good = shutil.copy(ROOT / "solutions" / "00_welcome.ipynb", tmp_path / "00_good.ipynb")
    invalid = tmp_path / "00_invalid.ipynb"
    invalid.write_text("{ this is not json")
    looping = _notebook(tmp_path / "00_loop.ipynb", "from course_lib.grading import check",
                        "from course_lib.returns import discounted_return\n"
                        "check('00.discounted_return', discounted_return)", "while True:\n    pass")
    exits = _notebook(tmp_path / "00_sysexit.ipynb", "import sys\nsys.exit()", "print('still running')")
    dies = _notebook(tmp_path / "00_dies.ipynb", "import os\nos._exit(1)")
    missing = tmp_path / "00_missing.ipynb"
    status, rows, table = grade([invalid, looping, exits, dies, missing, good], tmp_path, timeout=8)
    assert status == 1, table
    graded = by_notebook(rows)
    errors = {name: [r["message"] for r in results if r.get("error")] for name, results in graded.items()}
    assert "invalid notebook" in errors["00_invalid.ipynb"][0]
    assert "timed out" in errors["00_loop.ipynb"][0]
    assert [r["passed"] for r in graded["00_loop.ipynb"] if not r.get("error")] == [True]  # kept what it did
    assert "kernel died" in errors["00_dies.ipynb"][0]
    assert "missing file" in errors["00_missing.ipynb"][0]
    assert graded["00_sysexit.ipynb"][0]["exercise"] == "00.discounted_return"  # IPython survives sys.exit()
    assert not graded["00_sysexit.ipynb"][0]["passed"]
    assert [r["passed"] for r in graded["00_good.ipynb"]] == [True]
    assert "NOT GRADED" in table and "00_good.ipynb" in table


def test_bad_arguments_exit_2(tmp_path):
    import subprocess
    import sys

    for args in ([], ["grade"], ["grade", "x.ipynb", "--timeout", "-1"]):
        done = subprocess.run([sys.executable, "-m", "course_lib.grading", *args], capture_output=True)
        assert done.returncode == 2, args
