"""Quick and full run sizes, and how a long run shows its progress.

Every experiment in the course has two sizes. The full size is what a lesson's text talks about; the quick size
lets the test-suite (and an impatient learner) run every cell in seconds. Set the environment variable
``COURSE_QUICK=1`` to select quick sizes.

:func:`progress` is the course's progress bar: it moves in a live notebook and, once done, leaves a one-line summary
that still reads right in a notebook saved after a headless run (where a widget bar would show only its first frame).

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


class _NotebookLine:
    """A file for tqdm that shows the bar as one notebook output, rewritten in place as the bar moves.

    The output is a plain ``display_data`` with a display id: a live notebook redraws it, and a headless run
    (nbconvert, nbclient) applies every update to the stored output too, so the saved notebook keeps the bar's
    last state (100 %, with the elapsed time) rather than its first frame.
    """

    encoding = "utf-8"

    def __init__(self) -> None:
        from IPython.display import display

        self.line = ""
        self.handle = display({"text/plain": ""}, raw=True, display_id=True)

    def write(self, text: str) -> int:
        last = text.split("\r")[-1].strip("\n")
        if last.strip():
            self.line = last.rstrip()
        return len(text)

    def flush(self) -> None:
        self.handle.update({"text/plain": self.line}, raw=True)


def _in_notebook_kernel() -> bool:
    try:
        from IPython import get_ipython
    except ImportError:
        return False
    shell = get_ipython()
    return shell is not None and hasattr(shell, "kernel")


def progress(iterable: Iterable[T] | None = None, **options):
    """A tqdm progress bar over ``iterable`` that also reads right in a saved notebook.

    In a notebook kernel the bar is one text output that is rewritten in place; when the loop ends it stays as a
    one-line summary (``desc: 100%|##########| 50/50 [00:12<00:00, 4.0it/s]``), also in a notebook executed
    headless (``jupyter nbconvert --execute``), where a widget bar would be stored as its first, empty frame.
    Elsewhere it is an ordinary tqdm bar on stderr. ``options`` go to ``tqdm`` (``desc=``, ``total=``, ...).
    """
    from tqdm import tqdm

    if _in_notebook_kernel() and "file" not in options:
        options["file"] = _NotebookLine()
        options.setdefault("mininterval", 0.5)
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
