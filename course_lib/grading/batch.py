"""Batch grading: every notebook graded in its own worker process and sandbox; one notebook never breaks the batch.

All submissions are read into memory, and every lesson's checks and references are imported, before any kernel
starts. Each notebook is then graded in a forked worker (:mod:`course_lib.grading.worker`: the kernel computes,
the worker judges), which sends its rows back through a pipe after a secret token. The grader is a child subreaper
and kills every process a notebook left behind before the next one starts. A worker that dies, hangs or reports
garbage gives an error row for its notebook, and the batch goes on. A notebook that changed the grading code on
disk is reported (later kernels import it to answer the grader's calls). The JSON file is rewritten atomically
after each notebook.
"""

from __future__ import annotations

import hashlib
import json
import os
import secrets
import select
import signal
import sys
import tempfile
import time
from dataclasses import asdict, dataclass
from pathlib import Path

from course_lib.grading import sandbox
from course_lib.grading.registry import all_exercises
from course_lib.grading.worker import INTERNAL, KEYS, error_row, lesson_exercises, report, row

LIBRARY = Path(__file__).resolve().parents[1]


@dataclass(frozen=True)
class Limits:
    """Per-notebook limits: CPU seconds of the kernel, a wall-clock backstop, memory, processes, output, files."""

    cpu_timeout: float = 600.0
    wall_timeout: float = 0.0  # 0: four times the CPU limit, plus a minute
    memory_bytes: int = 4 * 2**30
    max_processes: int = 256
    output_limit: int = 1_000_000
    file_bytes: int = 2**30

    def job(self) -> dict:
        fields = asdict(self)
        fields["wall_timeout"] = self.wall_timeout or 4 * self.cpu_timeout + 60
        return fields


def grade_batch(paths: list[Path], limits: Limits = Limits(), seed: int | None = None, full: bool = False,
                json_path: Path | None = None, progress=None) -> tuple[list[dict], int]:
    """Grade ``paths``; returns (rows, the run's seed). ``progress(path)`` is called before each notebook."""
    seed = secrets.randbits(63) if seed is None else seed
    submissions = [(path, _read(path)) for path in paths]
    all_exercises()  # every check and reference in memory now, as they are on disk before any notebook ran
    library = _library_state()
    sandbox.become_subreaper()
    rows: list[dict] = []
    for path, data in submissions:
        if progress:
            progress(path)
        try:
            if isinstance(data, str):
                rows += [row(str(path), ex.id, 0, ex.points, False, "not graded") for ex in lesson_exercises(path.name)]
                rows.append(error_row(str(path), data))
            else:
                rows += _grade_in_worker(path, data, limits, seed, full)
        except Exception as err:  # the grader's own failure on this notebook: reported, and the batch goes on
            rows.append(error_row(str(path), INTERNAL + f"{type(err).__name__}: {err}".splitlines()[0][:300]))
        finally:
            sandbox.kill_descendants()
        changed = sorted(name for name, digest in _library_state().items() if library.get(name) != digest)
        changed += sorted(set(library) - set(_library_state()))
        if changed:
            rows.append(error_row(str(path), "changed the grading code on disk: " + ", ".join(changed[:5]) +
                                  " (restore it, e.g. with git checkout, and regrade the notebooks after this one)"))
            library = _library_state()
        if json_path:
            write_json(json_path, rows)
    return rows, seed


def _read(path: Path) -> bytes | str:
    """The submission's bytes, or why it cannot be read."""
    try:
        return path.read_bytes()
    except FileNotFoundError:
        return f"missing file: {path} does not exist"
    except OSError as err:
        return f"unreadable file: {path} ({err.strerror})"


def _library_state() -> dict[str, str]:
    """A digest of each file a kernel imports to answer the grader (the package's start and the grading code)."""
    files = [LIBRARY / "__init__.py", *sorted((LIBRARY / "grading").rglob("*.py"))]
    return {str(p.relative_to(LIBRARY.parent)): hashlib.sha256(p.read_bytes()).hexdigest() for p in files}


def _grade_in_worker(path: Path, data: bytes, limits: Limits, seed: int, full: bool) -> list[dict]:
    """Grade one notebook in a forked worker; its rows come back through a pipe after a token only it knows."""
    token = secrets.token_hex(16)
    job = {"name": str(path), "notebook": data.decode("utf-8", errors="replace"), "seed": seed, "full": full,
           **limits.job()}
    read_end, write_end = os.pipe()
    sys.stdout.flush()
    sys.stderr.flush()
    pid = os.fork()
    if pid == 0:  # the worker: never return from this branch
        try:
            os.close(read_end)
            devnull = os.open(os.devnull, os.O_WRONLY)
            os.dup2(devnull, 1)  # nothing but the table on the grader's stdout
            line = (token + json.dumps(report(job)) + "\n").encode("utf-8")
            with os.fdopen(write_end, "wb") as pipe:
                pipe.write(line)
        finally:
            os._exit(0)
    os.close(write_end)
    received, limit = _receive(read_end, deadline=time.monotonic() + job["wall_timeout"] + 600)
    if limit:
        os.kill(pid, signal.SIGKILL)
    _, status = os.waitpid(pid, 0)
    lines = [line[len(token):] for line in received.decode("utf-8", errors="replace").splitlines()
             if line.startswith(token)]
    if limit:
        return [error_row(str(path), f"timed out: grading this notebook {limit}")]
    if not lines:
        how = (f"was killed by signal {os.WTERMSIG(status)}" if os.WIFSIGNALED(status)
               else f"exited with status {os.WEXITSTATUS(status)}")
        return [error_row(str(path), f"grading process died: the process grading this notebook {how} without a "
                                     "report (did the notebook kill its parent?)")]
    rows = json.loads(lines[-1])
    if not isinstance(rows, list) or not all(isinstance(r, dict) and set(KEYS) <= set(r) for r in rows):
        raise ValueError("the worker's report is malformed")
    return rows


def _receive(fd: int, deadline: float, cap: int = 16 * 2**20) -> tuple[bytes, str]:
    """What the worker writes to ``fd`` until it closes it; (data, "" or why reading stopped early)."""
    chunks, size = [], 0
    with os.fdopen(fd, "rb", buffering=0) as pipe:
        while True:
            remaining = deadline - time.monotonic()
            if remaining <= 0:
                return b"".join(chunks), "ran past the backstop of the whole notebook's grading"
            ready, _, _ = select.select([pipe], [], [], remaining)
            if not ready:
                continue
            chunk = pipe.read(1 << 16)
            if not chunk:
                return b"".join(chunks), ""
            chunks.append(chunk)
            size += len(chunk)
            if size > cap:
                return b"", "sent more than 16 MB to the grader's pipe (a notebook writing into it?)"


def write_json(path: Path, rows: list[dict]) -> None:
    """Write ``rows`` to ``path`` atomically (a temporary file in the same folder, then a rename)."""
    path = Path(path)
    handle, temporary = tempfile.mkstemp(prefix=f".{path.name}.", dir=path.parent or ".")
    try:
        with os.fdopen(handle, "w", encoding="utf-8") as out:
            out.write(json.dumps(rows, indent=2) + "\n")
        os.replace(temporary, path)
    except BaseException:
        Path(temporary).unlink(missing_ok=True)
        raise


def exit_status(rows: list[dict]) -> int:
    """0: every notebook graded; 1: some notebook could not be graded (to the end); 3: an internal error."""
    if any(r.get("error", "").startswith(INTERNAL) for r in rows):
        return 3
    return 1 if any(r.get("error") for r in rows) else 0


def format_table(rows: list[dict]) -> str:
    """The grading table: notebook, exercise, points, verdict; then a total per notebook."""
    width = max([len("notebook")] + [len(r["notebook"]) for r in rows])
    lines = [f"{'notebook':<{width}}  {'exercise':<30} {'points':>7}  verdict"]
    totals: dict[str, list] = {}
    for r in rows:
        total = totals.setdefault(r["notebook"], [0, 0, ""])
        if r.get("error"):
            lines.append(f"{r['notebook']:<{width}}  {'-':<30} {'-':>7}  NOT GRADED: {r['message']}")
            total[2] = " (not graded to the end: see above)"
            continue
        message = (r["message"] or "(no message)").splitlines()[0][:80]
        verdict = "pass" if r["passed"] else "fail: " + message
        lines.append(f"{r['notebook']:<{width}}  {r['exercise']:<30} {r['points']:>3}/{r['max_points']:<3}  {verdict}")
        total[0] += r["points"]
        total[1] += r["max_points"]
    lines.append("")
    lines += [f"{name:<{width}}  total {got}/{out_of}{note}" for name, (got, out_of, note) in totals.items()]
    return "\n".join(lines)
