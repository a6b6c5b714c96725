"""Quick and full run sizes, and how a long run shows its progress.

Every experiment in the course has two sizes. The full size is what a lesson's text talks about; the quick size
lets the test-suite (and an impatient learner) run every cell in seconds. Set the environment variable
``COURSE_QUICK=1`` to select quick sizes.

:func:`progress` is the course's progress bar: it moves while a loop runs and, once done, makes way for a one-line
summary (``sarsa: 50 runs in 41 s (0.8 s each)``), in a terminal, a live notebook and a notebook saved after a headless
run alike (where a widget bar would show only its first frame and a tqdm bar its finished state).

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


def duration(seconds: float) -> str:
    """A wall time for a reader: ``8.4 s``, ``41 s``, ``5 min 41 s``, ``1 h 02 min``."""
    if seconds < 0:
        raise ValueError(f"a duration must be non-negative, got {seconds}")
    if seconds < 9.95:
        return f"{seconds:.1f} s"
    whole = round(seconds)
    if whole < 60:
        return f"{whole} s"
    if whole < 3600:
        return f"{whole // 60} min {whole % 60:02d} s"
    return f"{whole // 3600} h {whole % 3600 // 60:02d} min"


def summary_line(done: int, seconds: float, *, desc: str = "", unit: str = "it", total: int | None = None,
                 initial: int = 0) -> str:
    """The line a finished loop leaves: ``sarsa: 50 runs in 41 s (0.8 s each)``.

    ``done`` counts every item, the ``initial`` ones that were already done before the loop included (they are
    named, not timed); a loop stopped before ``total`` says so. The default unit ``it`` is written ``done``.
    """
    units = "done" if unit == "it" else (unit if unit.endswith("s") else unit + "s")
    timed = done - initial
    if total is not None and done < total:
        text = f"stopped after {done:,} of {total:,} {units.replace('done', 'items')}, {duration(seconds)}"
    else:
        text = f"{done:,} {units} in {duration(seconds)}"
    if timed > 0 and seconds >= 0.1:  # a rate over a blink of time says nothing
        each = seconds / timed
        text += f" ({duration(each)} each)" if each >= 0.1 else f" ({1 / each:,.0f} per second)"
    if initial:
        text += f"; {initial:,} were done before"
    return f"{desc}: {text}" if desc else text


class _NotebookLine:
    """A file for tqdm that shows the bar as one notebook output, rewritten in place as the bar moves.

    The output is a plain ``display_data`` with a display id, made at the first non-empty write (a bar that never
    draws leaves nothing): a live notebook redraws it, and a headless run (nbconvert, nbclient, nbval) applies
    every update to the stored output too, so the saved notebook keeps the last line written, the summary.
    """

    encoding = "utf-8"

    def __init__(self) -> None:
        self.line = ""
        self.handle = None

    def write(self, text: str) -> int:
        last = text.split("\r")[-1].strip("\n")
        if last.strip():
            self.line = last.rstrip()
        return len(text)

    def flush(self) -> None:
        from IPython.display import display

        if not self.line:
            return
        if self.handle is None:
            self.handle = display({"text/plain": self.line}, raw=True, display_id=True)
        else:
            self.handle.update({"text/plain": self.line}, raw=True)


def _in_notebook_kernel() -> bool:
    try:
        from IPython import get_ipython
    except ImportError:
        return False
    shell = get_ipython()
    return shell is not None and hasattr(shell, "kernel")


def _summarising_bar_class():
    """tqdm's class with a ``close`` that clears the bar and writes :func:`summary_line` in its place."""
    from tqdm import tqdm

    class SummarisingBar(tqdm):
        def close(self) -> None:
            if getattr(self, "disable", True):  # disabled, or closed already
                return super().close()
            line = summary_line(self.n, self.format_dict["elapsed"], desc=self.desc.rstrip(": "), unit=self.unit,
                                total=self.total, initial=self.initial)
            super().close()
            self.fp.write(line + "\n")
            self.fp.flush()

    return SummarisingBar


def progress(iterable: Iterable[T] | None = None, **options):
    """A tqdm progress bar over ``iterable`` that, once finished, is replaced by a one-line summary.

    While the loop runs the bar moves; when it ends (or stops early) only a line like
    ``episodes: 10,000 episodes in 8.4 s (1,178 per second)`` is left (:func:`summary_line`), on stderr in a
    terminal and, in a notebook kernel, as one text output that was rewritten in place, so a notebook executed
    headless (``jupyter nbconvert --execute``) stores the summary, not a finished bar or a widget's first frame.
    A disabled bar (``disable=True``) leaves nothing. ``options`` go to ``tqdm`` (``desc=``, ``total=``,
    ``unit=``, ...), except ``leave``: the bar always makes way for its summary.
    """
    if "leave" in options:
        raise TypeError("progress(...) always replaces a finished bar by its summary line; leave= is not an option")
    if _in_notebook_kernel() and "file" not in options:
        options["file"] = _NotebookLine()
        options.setdefault("mininterval", 0.5)
    return _summarising_bar_class()(iterable, leave=False, **options)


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
