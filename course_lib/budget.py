"""Quick and full run sizes, and how a long run shows its progress.

Every experiment in the course has two sizes. The full size is what a lesson's text talks about; the quick size
lets the test-suite (and an impatient learner) run every cell in seconds. Set the environment variable
``COURSE_QUICK=1`` to select quick sizes.

A progress bar is for a person watching a live notebook. A notebook executed headless (``jupyter nbconvert
--execute``, the tests, the grader) is read later, where a bar would show only its first frame, so there
:func:`progress` shows none and the cell prints its own one-line summary instead (see :func:`live`).

Importing this module also gives a headless machine a private ``XDG_RUNTIME_DIR`` when none is set, so that
pygame-drawn environments (``render_mode="rgb_array"``) do not print SDL's complaint about it into a notebook.
"""

from __future__ import annotations

import os
import tempfile
from typing import Iterable, TypeVar

T = TypeVar("T")

QUICK_ENV_VAR = "COURSE_QUICK"
_TRUE = {"1", "true", "yes", "on"}
_FALSE = {"", "0", "false", "no", "off"}


def is_quick() -> bool:
    """True when ``COURSE_QUICK`` is set to 1/true/yes/on; False when unset or 0/false/no/off."""
    value = os.environ.get(QUICK_ENV_VAR, "").strip().lower()
    if value in _TRUE:
        return True
    if value in _FALSE:
        return False
    raise ValueError(f"{QUICK_ENV_VAR} must be 1 or 0 (or true/false), got {value!r}")


def pick(full: T, quick: T) -> T:
    """Return ``quick`` in quick mode and ``full`` otherwise, e.g. ``episodes = pick(full=500, quick=20)``."""
    return quick if is_quick() else full


def announce() -> str:
    """One line for the top of a notebook saying which mode it runs in (and printing it)."""
    if is_quick():
        line = "Quick mode (COURSE_QUICK=1): every experiment runs at a tiny size; figures are labelled 'quick run'."
    else:
        line = "Full mode: experiments run at the sizes the text discusses (set COURSE_QUICK=1 for a fast pass)."
    print(line)
    return line


def label(title: str) -> str:
    """A figure title, with ' (quick run)' appended in quick mode."""
    return f"{title} (quick run)" if is_quick() else title


PROGRESS_ENV_VAR = "COURSE_PROGRESS"
_SERVER_SESSION_VAR = "JPY_SESSION_NAME"  # set by jupyter_server for every kernel it starts for a notebook


def live() -> bool:
    """True when a person is probably watching this kernel: progress bars are then worth drawing.

    ``COURSE_PROGRESS=1`` or ``0`` decides outright. Otherwise it is True when a Jupyter server started the kernel
    for a notebook (JupyterLab, Notebook 7: they set ``JPY_SESSION_NAME``), and False in a headless run
    (``jupyter nbconvert --execute``, nbval, the batch grader) and in plain Python.
    """
    value = os.environ.get(PROGRESS_ENV_VAR, "").strip().lower()
    if value in _TRUE:
        return True
    if value in _FALSE - {""}:
        return False
    if value:
        raise ValueError(f"{PROGRESS_ENV_VAR} must be 1 or 0 (or true/false), got {value!r}")
    return bool(os.environ.get(_SERVER_SESSION_VAR))


def progress(iterable: Iterable[T] | None = None, **options):
    """A ``tqdm.auto`` progress bar over ``iterable`` that is drawn only when :func:`live` and removed when done.

    ``options`` go to tqdm (``desc=``, ``total=``, ...). In a headless run the bar is disabled and leaves no
    output, so the cell should print a one-line summary of what ran (as every lesson cell that uses it does).
    """
    from tqdm.auto import tqdm

    options.setdefault("leave", False)
    options.setdefault("disable", not live())
    return tqdm(iterable, **options)


def _give_headless_sdl_a_runtime_dir() -> None:
    """SDL (under pygame's renderers) prints an error when ``XDG_RUNTIME_DIR`` is unset or not a directory.

    On such a machine (a server, a container, CI) point it at a new private folder; a desktop session, which sets
    the variable, is left alone.
    """
    if os.name != "posix" or os.path.isdir(os.environ.get("XDG_RUNTIME_DIR", "")):
        return
    folder = os.path.join(tempfile.gettempdir(), f"course-xdg-{os.getuid()}")
    try:
        os.makedirs(folder, mode=0o700, exist_ok=True)  # private to this user, as the XDG spec asks
        if os.stat(folder).st_uid != os.getuid():
            folder = tempfile.mkdtemp(prefix="course-xdg-")
    except OSError:
        return
    os.environ["XDG_RUNTIME_DIR"] = folder


_give_headless_sdl_a_runtime_dir()
