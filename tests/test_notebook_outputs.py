"""The committed outputs of lessons 00-10 and their solutions read right when a notebook is opened
without running it.

Readers see the stored outputs first: on a course website, on GitHub, in JupyterLab before they press Run. So a
stored output must not be a widget's text repr (``interactive(children=...)``), the first frame of a progress
bar, environment noise (``XDG_RUNTIME_DIR``), a traceback or a warning, and a lesson's outputs must come from a
full-mode run (the sizes its text talks about). The helpers that make this so are tested here too:
``course_lib.budget.progress`` (a bar that leaves its final line in a saved notebook), ``plotting.slider_panel``
(a stored text that says what the panel is), and the private ``XDG_RUNTIME_DIR`` that ``course_lib.budget`` sets.

These rules hold for every lesson, 00-10 (``COVERED``); a later lesson joins once its outputs follow them.
"""

from __future__ import annotations

import os
import re
import subprocess
import sys
from pathlib import Path

import matplotlib
import nbformat
import numpy as np
import pytest

ROOT = Path(__file__).resolve().parents[1]
COVERED = re.compile(r"^(0[0-9]|10)_")
NOTEBOOKS = sorted(p for folder in ("lessons", "solutions") for p in (ROOT / folder).glob("*.ipynb")
                   if COVERED.match(p.name))
FIX = {
    "widget": "show sliders with course_lib.plotting.slider_panel and draw a static figure under them",
    "bar": "loop with course_lib.budget.progress (its saved line is the finished bar)",
    "noise": "silence it at its source (course_lib.budget gives SDL a private XDG_RUNTIME_DIR)",
    "stderr": "print to stdout, or silence the library that writes to stderr",
    "error": "fix the cell and re-run the notebook in full mode",
    "quick": "re-run it with COURSE_QUICK=0 jupyter nbconvert --to notebook --execute --inplace ...",
}
TQDM_COUNT = re.compile(r"\|\s*(\d+)/(\d+)\s*\[")
TQDM_PERCENT = re.compile(r"(\d+)%\|")
WARNING = re.compile(r"\b[A-Z]\w*Warning\b|^WARNING\b|\bwarnings\.warn\b", re.MULTILINE)


def _texts(output) -> list[str]:
    """Every text a viewer could show for one output."""
    if output.output_type == "stream":
        return [output.text]
    if output.output_type == "error":
        return [f"{output.ename}: {output.evalue}", "\n".join(output.traceback)]
    data = output.get("data", {})
    return [str(value) for key, value in data.items() if key.startswith("text/")]


def _problems(path: Path) -> list[str]:
    notebook = nbformat.read(path, as_version=4)
    found = []
    for index, cell in enumerate(notebook.cells):
        if cell.cell_type != "code":
            continue
        where = f"{path.parent.name}/{path.name} cell {index}"
        if cell.execution_count is None and cell.source.strip():
            found.append(f"{where}: never executed; {FIX['error']}")
        for output in cell.outputs:
            if output.output_type == "error":
                found.append(f"{where}: an error output ({output.ename}); {FIX['error']}")
            if output.output_type == "stream" and output.name == "stderr":
                found.append(f"{where}: output on stderr {output.text[:80]!r}; {FIX['stderr']}")
            for text in _texts(output):
                if "interactive(children=" in text:
                    found.append(f"{where}: a widget's text repr is stored; {FIX['widget']}")
                for done, total in TQDM_COUNT.findall(text):
                    if int(done) < int(total):
                        found.append(f"{where}: an unfinished progress bar {done}/{total}; {FIX['bar']}")
                for percent in TQDM_PERCENT.findall(text):
                    if int(percent) < 100:
                        found.append(f"{where}: a progress bar at {percent}%; {FIX['bar']}")
                if "XDG_RUNTIME_DIR" in text:
                    found.append(f"{where}: environment noise about XDG_RUNTIME_DIR; {FIX['noise']}")
                if "Traceback (most recent call last)" in text:
                    found.append(f"{where}: a traceback; {FIX['error']}")
                if WARNING.search(text):
                    found.append(f"{where}: a warning {WARNING.search(text).group(0)!r}; {FIX['stderr']}")
                if path.parent.name == "lessons" and "Quick mode (COURSE_QUICK=1)" in text:
                    found.append(f"{where}: quick-mode outputs are committed; {FIX['quick']}")
    return found


def test_the_covered_notebooks_exist():
    names = {p.name for p in NOTEBOOKS if p.parent.name == "lessons"}
    assert {f"{n:02d}" for n in range(6)} <= {name[:2] for name in names}, names


@pytest.mark.parametrize("path", NOTEBOOKS, ids=lambda p: f"{p.parent.name}/{p.name}")
def test_committed_outputs_read_right_without_a_kernel(path):
    problems = _problems(path)
    assert not problems, "\n".join(problems)


@pytest.mark.parametrize("path", [p for p in NOTEBOOKS if p.parent.name == "lessons"], ids=lambda p: p.name)
def test_lessons_are_committed_from_a_full_mode_run(path):
    notebook = nbformat.read(path, as_version=4)
    announced = [text for cell in notebook.cells if cell.cell_type == "code" for output in cell.outputs
                 for text in _texts(output) if "mode" in text and "COURSE_QUICK" in text]
    assert announced and all(text.startswith("Full mode") for text in announced), announced


def test_the_checker_finds_each_kind_of_problem(tmp_path):
    cell = nbformat.v4.new_code_cell("x = 1", execution_count=1)
    cell.outputs = [
        nbformat.v4.new_output("display_data", data={"text/plain": "interactive(children=(FloatSlider(),))"}),
        nbformat.v4.new_output("display_data", data={"text/plain": "runs:   0%|          | 0/50 [00:00<?, ?it/s]"}),
        nbformat.v4.new_output("stream", name="stderr", text="error: XDG_RUNTIME_DIR is invalid or not set\n"),
        nbformat.v4.new_output("stream", name="stdout", text="/x.py:3: UserWarning: careful\n"),
        nbformat.v4.new_output("error", ename="ValueError", evalue="bad", traceback=["Traceback (most recent call last)"]),
    ]
    path = tmp_path / "lessons" / "00_probe.ipynb"
    path.parent.mkdir()
    nbformat.write(nbformat.v4.new_notebook(cells=[cell]), path)
    problems = "\n".join(_problems(path))
    for phrase in ("text repr", "at 0%", "0/50", "XDG_RUNTIME_DIR", "stderr", "UserWarning", "error output",
                   "traceback"):
        assert phrase in problems, phrase


def test_a_finished_bar_is_fine():
    cell = nbformat.v4.new_code_cell("x = 1", execution_count=1)
    cell.outputs = [nbformat.v4.new_output(
        "display_data", data={"text/plain": "runs: 100%|##########| 50/50 [00:12<00:00,  4.01it/s]"})]
    text = _texts(cell.outputs[0])[0]
    assert not TQDM_COUNT.findall(text) or all(int(a) == int(b) for a, b in TQDM_COUNT.findall(text))


def test_progress_leaves_its_final_line_in_a_headless_run(tmp_path):
    from nbclient import NotebookClient

    source = "from course_lib.budget import progress\nfor _ in progress(range(40), desc='episodes'):\n    pass"
    notebook = nbformat.v4.new_notebook(cells=[nbformat.v4.new_code_cell(source)])
    notebook.metadata["kernelspec"] = {"name": "python3", "display_name": "Python 3", "language": "python"}
    NotebookClient(notebook, timeout=120, resources={"metadata": {"path": str(tmp_path)}}).execute()
    texts = [text for output in notebook.cells[0].outputs for text in _texts(output)]
    assert texts and all("100%" in text and "40/40" in text for text in texts), texts
    assert all(output.output_type == "display_data" and "application/vnd.jupyter.widget-view+json" not in output.data
               for output in notebook.cells[0].outputs)


def test_progress_outside_a_notebook_is_plain_tqdm(capsys):
    from course_lib.budget import progress

    assert sum(progress(range(5), desc="steps")) == 10
    assert "5/5" in capsys.readouterr().err


def test_slider_panel_stores_a_sentence_not_the_widget_repr():
    import ipywidgets as widgets

    from course_lib.plotting import slider_panel

    panel = slider_panel(lambda gamma=0.5: None, gamma=widgets.FloatSlider(value=0.5))
    text = panel._repr_mimebundle_()["text/plain"]
    assert "interactive(" not in text and "gamma" in text and len(text) <= 110


def test_bands_are_clipped_to_the_quantity_range():
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from course_lib.plotting import curves_with_bands

    runs = np.array([[1.0, 2.0, 30.0], [2.0, 1.0, 0.0]])  # so few runs that the t band dips far below zero
    fig, ax = plt.subplots()
    curves_with_bands(ax, {"length": runs}, bounds=(0, None))
    band = ax.collections[0].get_paths()[0].vertices
    plt.close(fig)
    assert band[:, 1].min() >= 0.0


def test_budget_gives_a_headless_machine_a_runtime_dir():
    if os.name != "posix":
        pytest.skip("XDG_RUNTIME_DIR is a POSIX convention")
    env = {key: value for key, value in os.environ.items() if key != "XDG_RUNTIME_DIR"}
    script = "import os, course_lib.budget; d = os.environ['XDG_RUNTIME_DIR']; print(d, oct(os.stat(d).st_mode & 0o777))"
    done = subprocess.run([sys.executable, "-c", script], env=env, capture_output=True, text=True, check=True)
    folder, mode = done.stdout.split()
    assert Path(folder).is_dir() and mode == "0o700"
