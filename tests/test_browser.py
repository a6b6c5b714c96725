"""The course as a learner sees it: JupyterLab in a real browser (Playwright driving the system's Chromium).

The test starts ``jupyter lab`` on a free port with a token, serving copies of ``lessons/00_welcome.ipynb`` and
``exercises/00_welcome.ipynb`` from a scratch folder (so nothing it runs is saved into the repository), runs every
cell in quick mode, and checks what a learner would see: no error output, the discount slider drawn as a slider that
redraws its figure when moved, the check cells' PASS/FAIL verdicts, a visible figure, and in the exercise notebook
a wrong answer typed into the cell getting its hint.

It needs Chromium and Playwright's Python package (no Playwright browser download):

    apt-get install -y chromium && pip install -r requirements.txt      # Debian/Ubuntu
    python -m pytest -n 0 tests/test_browser.py

Where Chromium is missing the test is skipped with that line; under CI (``CI=true``) it fails instead.
"""

from __future__ import annotations

import os
import shutil
import signal
import socket
import subprocess
import sys
import time
import urllib.request
from pathlib import Path

import nbformat
import pytest

ROOT = Path(__file__).resolve().parents[1]
INSTALL = "apt-get install -y chromium && pip install -r requirements.txt"
CHROMIUM_ARGS = ["--headless", "--no-sandbox", "--disable-gpu", "--disable-background-networking",
                 "--disable-component-update", "--disable-sync", "--no-first-run"]
TIMEOUT_MS = 90_000


def _chromium() -> str | None:
    for name in ("chromium", "chromium-browser", "google-chrome"):
        found = shutil.which(name)
        if found:
            return found
    return None


def _require_browser():
    missing = []
    executable = _chromium()
    if executable is None:
        missing.append("Chromium")
    try:
        import playwright.sync_api  # noqa: F401
    except ImportError:
        missing.append("Playwright for Python")
    if missing:
        message = f"{' and '.join(missing)} not found; install with: {INSTALL}"
        if os.environ.get("CI", "").lower() == "true":
            pytest.fail(message + " (CI must run the browser test)")
        pytest.skip(message)
    return executable


def _free_port() -> int:
    with socket.socket() as probe:
        probe.bind(("127.0.0.1", 0))
        return probe.getsockname()[1]


@pytest.fixture(scope="module")
def lab(tmp_path_factory):
    """A JupyterLab server in quick mode on 127.0.0.1, serving copies of lesson 00 and exercise 00."""
    executable = _require_browser()
    work = tmp_path_factory.mktemp("lab")
    (work / "notebooks").mkdir()
    shutil.copy(ROOT / "lessons" / "00_welcome.ipynb", work / "notebooks" / "lesson_00.ipynb")
    shutil.copy(ROOT / "exercises" / "00_welcome.ipynb", work / "notebooks" / "exercise_00.ipynb")
    settings = work / "config" / "lab" / "user-settings" / "@jupyterlab"
    (settings / "notebook-extension").mkdir(parents=True)
    (settings / "apputils-extension").mkdir(parents=True)
    # every cell rendered (not only those in view), the notebook's own kernel started without asking, no news pop-up
    (settings / "notebook-extension" / "tracker.jupyterlab-settings").write_text(
        '{"windowingMode": "none", "autoStartDefaultKernel": true}')
    (settings / "apputils-extension" / "notification.jupyterlab-settings").write_text('{"fetchNews": "false"}')
    port, token = _free_port(), "course-browser-test"
    env = dict(os.environ, COURSE_QUICK="1", JUPYTER_CONFIG_DIR=str(work / "config"),
               JUPYTER_RUNTIME_DIR=str(work / "runtime"), MPLBACKEND="module://matplotlib_inline.backend_inline")
    command = [sys.executable, "-m", "jupyter", "lab", "--no-browser", "--ip=127.0.0.1", f"--port={port}",
               f"--ServerApp.token={token}", f"--ServerApp.root_dir={work / 'notebooks'}",
               "--ServerApp.port_retries=0", "--LabApp.news_url=None",
               "--LabApp.check_for_updates_class=jupyterlab.NeverCheckForUpdate",
               f"--LabServerApp.workspaces_dir={work / 'workspaces'}"]
    if hasattr(os, "geteuid") and os.geteuid() == 0:
        command.append("--allow-root")  # CI and containers run as root
    log = open(work / "lab.log", "w")
    server = subprocess.Popen(command, cwd=work / "notebooks", env=env, stdout=log, stderr=subprocess.STDOUT,
                              start_new_session=True)
    base = f"http://127.0.0.1:{port}"
    try:
        deadline = time.monotonic() + 60
        while True:
            try:
                urllib.request.urlopen(f"{base}/api/status?token={token}", timeout=2).read()
                break
            except OSError:
                if server.poll() is not None or time.monotonic() > deadline:
                    raise RuntimeError("jupyter lab did not start:\n" + (work / "lab.log").read_text()[-3000:])
                time.sleep(0.5)
        yield {"base": base, "token": token, "chromium": executable, "folder": work / "notebooks"}
    finally:
        _stop(server)
        log.close()


def _stop(server: subprocess.Popen) -> None:
    """End the server and the kernels it started (its own process group, nothing else)."""
    try:
        os.killpg(server.pid, signal.SIGTERM)
        server.wait(timeout=20)
    except ProcessLookupError:
        pass
    except subprocess.TimeoutExpired:
        os.killpg(server.pid, signal.SIGKILL)
        server.wait()


@pytest.fixture(scope="module")
def browser(lab):
    from playwright.sync_api import sync_playwright

    with sync_playwright() as playwright:
        chromium = playwright.chromium.launch(executable_path=lab["chromium"], args=CHROMIUM_ARGS)
        try:
            yield chromium
        finally:
            chromium.close()


def _open(browser, lab, name: str):
    """Open a notebook and wait until every one of its code cells is on the page and the kernel is idle."""
    code_cells = sum(cell.cell_type == "code" for cell in nbformat.read(lab["folder"] / name, as_version=4).cells)
    page = browser.new_page(viewport={"width": 1400, "height": 1000})
    page.set_default_timeout(TIMEOUT_MS)
    workspace = Path(name).stem  # a workspace of its own, so that no other notebook is reopened beside it
    page.goto(f"{lab['base']}/lab/workspaces/{workspace}/tree/{name}?reset&token={lab['token']}")
    page.wait_for_function("n => document.querySelectorAll('.jp-NotebookPanel .jp-CodeCell').length === n",
                           arg=code_cells)
    page.locator(".jp-Notebook-ExecutionIndicator[data-status='idle']").first.wait_for()
    page.wait_for_timeout(1000)
    if page.locator(".jp-Dialog .jp-mod-accept").count():  # a kernel chooser, should JupyterLab ask anyway
        page.locator(".jp-Dialog .jp-mod-accept").first.click()
    page.locator(".jp-NotebookPanel .jp-InputPrompt").first.click()  # the notebook is the current widget
    return page


def _menu(page, menu: str, item: str) -> None:
    page.locator(".lm-MenuBar-itemLabel", has_text=menu).first.click()
    page.locator(".lm-Menu-itemLabel", has_text=item).first.click()


def _run_all(page):
    """Clear the stored outputs (a learner's first run replaces them), run every cell, wait until all have run."""
    _menu(page, "Edit", "Clear Outputs of All Cells")
    page.wait_for_function("() => ![...document.querySelectorAll('.jp-CodeCell .jp-InputPrompt')]"
                           ".some(p => /\\[\\d+\\]/.test(p.textContent))")
    _menu(page, "Run", "Run All Cells")
    page.wait_for_function(
        """() => {
            const prompts = [...document.querySelectorAll('.jp-CodeCell .jp-InputPrompt')];
            return prompts.length > 0 && prompts.every(p => /\\[\\d+\\]/.test(p.textContent));
        }""", timeout=TIMEOUT_MS)


def _error_outputs(page) -> list[str]:
    return page.locator(".jp-OutputArea-output[data-mime-type='application/vnd.jupyter.stderr']").all_inner_texts()


def test_lesson_00_runs_in_the_browser(browser, lab):
    page = _open(browser, lab, "lesson_00.ipynb")
    _run_all(page)
    assert _error_outputs(page) == []
    text = page.locator(".jp-Notebook").inner_text()
    assert "Quick mode (COURSE_QUICK=1)" in text
    assert "[FAIL] 00.discounted_return" in text and "plain sum" in text
    assert "[PASS] 00.discounted_return" in text
    assert "interactive(children=" not in text and "Slider panel" not in text  # the widget, not its stored text
    figures = page.locator(".jp-RenderedImage img")
    assert figures.count() >= 2
    assert figures.first.evaluate("img => img.naturalWidth > 0 && img.getBoundingClientRect().height > 0")

    slider = page.locator(".widget-hslider").first
    slider.scroll_into_view_if_needed()
    assert slider.is_visible()
    assert page.locator(".widget-hslider .widget-readout").first.inner_text().strip() == "0.90"
    panel_image = page.locator(".widget-output img").first
    panel_image.wait_for(state="visible")
    before = panel_image.get_attribute("src")
    handle = page.locator(".widget-hslider .noUi-handle").first
    handle.focus()
    for _ in range(5):
        page.keyboard.press("ArrowLeft")
    page.wait_for_function(
        "before => { const img = document.querySelector('.widget-output img'); return img && img.src !== before; }",
        arg=before, timeout=TIMEOUT_MS)
    assert page.locator(".widget-hslider .widget-readout").first.inner_text().strip() == "0.85"
    page.close()


def test_an_exercise_gets_its_hint_in_the_browser(browser, lab):
    page = _open(browser, lab, "exercise_00.ipynb")
    stub = page.locator(".jp-CodeCell", has_text="NotImplementedError").first
    stub.locator(".cm-content").click()
    page.keyboard.press("Control+A")
    page.keyboard.insert_text("def discounted_return(rewards, gamma):\n    return float(np.sum(rewards))")
    page.keyboard.press("Escape")
    _run_all(page)
    assert _error_outputs(page) == []
    text = page.locator(".jp-Notebook").inner_text()
    assert "[FAIL] 00.discounted_return: 0/1 points" in text
    assert "plain sum of the rewards" in text
    assert "Total: 0/1 points" in text
    page.close()
