"""Batch grading: every notebook graded in its own worker process and sandbox; one notebook never breaks the batch.

All submissions are read into memory (regular files only, links not followed, size capped before parsing), every
lesson's checks and references and everything the judge imports are loaded, and the answer-free library of each
lesson in the batch is built (:mod:`.answer_free`), before any kernel starts. Each notebook is then graded in a
forked worker (:mod:`.worker`: the kernel computes in its sandbox, :mod:`.jail`, the worker judges), which sends
its rows back through a pipe after a secret token; the rows are checked to be that notebook's. This process is
the supervisor: it makes and removes the notebook's private folder and cgroup, so a worker that dies, hangs or
reports garbage costs an error row for its own notebook only, and nothing of the notebook outlives it. The JSON
file (the sandbox's protections, the seed, every row) is rewritten atomically after each notebook.
"""

from __future__ import annotations

import errno
import hashlib
import json
import os
import secrets
import select
import shutil
import signal
import stat
import sys
import tempfile
import time
from dataclasses import asdict, dataclass, replace
from pathlib import Path

from course_lib.grading import answer_free, cgroups, jail, sandbox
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
    disk_bytes: int = 2**30
    notebook_bytes: int = 50 * 2**20

    def job(self) -> dict:
        fields = asdict(self)
        fields["wall_timeout"] = self.wall_timeout or 4 * self.cpu_timeout + 60
        return fields


def grade_batch(paths: list[Path], limits: Limits = Limits(), seed: int | None = None, full: bool = False,
                json_path: Path | None = None, progress=None,
                protection: jail.Jail | None = None) -> tuple[list[dict], int]:
    """Grade ``paths``; returns (rows, the run's seed). ``progress(path)`` is called before each notebook;
    ``protection`` is the sandbox (default: what :func:`sandbox_protection` finds on this machine)."""
    seed = secrets.randbits(63) if seed is None else seed
    protection = sandbox_protection() if protection is None else protection
    submissions = [(path, read_submission(path, limits.notebook_bytes)) for path in paths]
    all_exercises()  # every check and reference in memory now, as they are on disk before any notebook ran
    _import_the_judge()
    library = _library_state()
    sandbox.become_subreaper()
    rows: list[dict] = []
    with tempfile.TemporaryDirectory(prefix=f"course-grading-{os.getpid()}-") as scratch:
        os.chmod(scratch, 0o755)
        builds = {}
        for lesson in sorted({ex.lesson for path, _ in submissions for ex in lesson_exercises(path.name)}):
            builds[lesson] = answer_free.build(lesson_exercises(f"{lesson}_.ipynb"), Path(scratch) / f"lib{lesson}")
        for path, data in submissions:
            if progress:
                progress(path)
            try:
                if isinstance(data, str):
                    rows += [row(str(path), ex.id, 0, ex.points, False, "not graded")
                             for ex in lesson_exercises(path.name)]
                    rows.append(error_row(str(path), data))
                else:
                    exercises = lesson_exercises(path.name)
                    build = builds[exercises[0].lesson].parent if exercises else LIBRARY.parent
                    rows += _supervise(path, data, limits, seed, full, protection, build, Path(scratch))
            except Exception as err:  # the grader's own failure on this notebook: reported, and the batch goes on
                rows.append(error_row(str(path), INTERNAL + f"{type(err).__name__}: {err}".splitlines()[0][:300]))
            finally:
                sandbox.kill_descendants()
            changed = sorted(name for name, digest in _library_state().items() if library.get(name) != digest)
            changed += sorted(set(library) - set(_library_state()))
            if changed:
                rows.append(error_row(str(path), "changed the grading code on disk: " + ", ".join(changed[:5]) +
                                      " (restore it, e.g. with git checkout, and regrade the notebooks after this "
                                      "one)"))
                library = _library_state()
            if json_path:
                write_json(json_path, rows, protection, seed)
    return rows, seed


def sandbox_protection() -> jail.Jail:
    """The sandbox of this machine (:func:`jail.probe`), with the whole-sandbox limits off where no cgroup works."""
    found = jail.probe()
    group = cgroups.create(0, 0)
    if group is not None:
        group.remove()
        return found
    return replace(found, off={**found.off, "limits on the whole sandbox": "no writable cgroup (not root, or "
                               "hidden by a container): per-process rlimits only"})


def _import_the_judge() -> None:
    """Import now what grading a notebook imports lazily (kernel specs, provisioners, the client's modules)."""
    from jupyter_client.kernelspec import KernelSpecManager
    from jupyter_client.provisioning import KernelProvisionerFactory

    spec = KernelSpecManager().get_kernel_spec("python3")
    KernelProvisionerFactory.instance().create_provisioner_instance("import", spec, parent=None)
    import ipykernel.kernelspec  # noqa: F401
    import jupyter_client.asynchronous  # noqa: F401
    import zmq.asyncio  # noqa: F401


def read_submission(path: Path, cap: int) -> bytes | str:
    """The submission's bytes, or why it cannot be graded: only a regular file, its last link not followed, at
    most ``cap`` bytes (read before anything is parsed)."""
    flags = os.O_RDONLY | getattr(os, "O_NOFOLLOW", 0) | getattr(os, "O_NONBLOCK", 0)
    try:
        fd = os.open(path, flags)
    except FileNotFoundError:
        return f"missing file: {path} does not exist"
    except OSError as err:
        if err.errno == errno.ELOOP:
            return f"not a regular file: {path} is a symbolic link (grade the file it points to instead)"
        return f"unreadable file: {path} ({err.strerror})"
    try:
        info = os.fstat(fd)
        if not stat.S_ISREG(info.st_mode):
            kind = {stat.S_IFDIR: "a directory", stat.S_IFIFO: "a FIFO", stat.S_IFCHR: "a device",
                    stat.S_IFBLK: "a device", stat.S_IFSOCK: "a socket"}.get(stat.S_IFMT(info.st_mode), "special")
            return f"not a regular file: {path} is {kind}"
        with os.fdopen(os.dup(fd), "rb") as handle:
            data = handle.read(cap + 1)
        if len(data) > cap:
            return f"too large: {path} is over the limit of {cap / 2**20:g} MB (--max-notebook-mb)"
        return data
    except OSError as err:
        return f"unreadable file: {path} ({err.strerror})"
    finally:
        os.close(fd)


def _library_state() -> dict[str, str]:
    """A digest of each file of the library (without a sandbox a kernel could change them)."""
    files = sorted(LIBRARY.rglob("*.py"))
    return {str(p.relative_to(LIBRARY.parent)): hashlib.sha256(p.read_bytes()).hexdigest() for p in files}


def _supervise(path: Path, data: bytes, limits: Limits, seed: int, full: bool, protection: jail.Jail,
               build: Path, scratch: Path) -> list[dict]:
    """Grade one notebook in a worker, with its private folder and cgroup made here and removed here after it,
    whatever happened to the worker."""
    private = Path(tempfile.mkdtemp(prefix="notebook-", dir=scratch))
    group = None
    try:
        os.chmod(private, 0o755)
        for folder in ("in", "run", "grader"):
            (private / folder).mkdir()
        if protection.uid is not None:
            os.chown(private / "run", protection.uid, protection.uid)
        if "limits on the whole sandbox" not in protection.off:
            group = cgroups.create(limits.memory_bytes, limits.max_processes)
        job = {"private": str(private), "build": str(build), "library": str(LIBRARY), "file_name": path.name,
               "jail": {"bwrap": protection.bwrap, "as_root": protection.as_root, "off": protection.off,
                        "uid": protection.uid},
               "cgroup": group and {"folders": {k: str(v) for k, v in group.folders.items()}, "v2": group.v2,
                                    "procs": group.procs_files()}}
        return _grade_in_worker(path, data, limits, seed, full, job)
    finally:
        if group is not None:
            group.kill()
        sandbox.kill_descendants()  # reaps what the sandbox's init left to this subreaper, so the group empties
        if group is not None:
            group.remove()
        shutil.rmtree(private, ignore_errors=True)


def _grade_in_worker(path: Path, data: bytes, limits: Limits, seed: int, full: bool, extra: dict) -> list[dict]:
    """Grade one notebook in a forked worker; its rows come back through a pipe after a token only it knows."""
    token = secrets.token_hex(16)
    job = {"name": str(path), "notebook": data.decode("utf-8", errors="replace"), "seed": seed, "full": full,
           **limits.job(), **extra}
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
    return checked_rows(json.loads(lines[-1]), path)


def checked_rows(rows, path: Path) -> list[dict]:
    """The worker's rows, if they are this notebook's: one per exercise of its lesson with points within its
    points, and error rows; ValueError otherwise."""
    expected = {ex.id: ex.points for ex in lesson_exercises(path.name)}
    if not isinstance(rows, list) or not all(isinstance(r, dict) and set(KEYS) <= set(r) for r in rows):
        raise ValueError("the worker's report is malformed")
    graded = [r for r in rows if not r.get("error")]
    if sorted(r["exercise"] for r in graded) not in ([], sorted(expected)) or \
            any(r["notebook"] != str(path) for r in rows):
        raise ValueError("the worker's report is not this notebook's")
    for r in graded:
        points, out_of = r["points"], expected[r["exercise"]]
        if type(points) is not int or not 0 <= points <= out_of or r["max_points"] != out_of:
            raise ValueError(f"the worker's report gives {r['exercise']} impossible points")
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


def write_json(path: Path, rows: list[dict], protection: jail.Jail, seed: int) -> None:
    """Write the results to ``path`` atomically (a temporary file in the same folder, then a rename): the
    sandbox's protections, the seed and the rows."""
    path = Path(path)
    handle, temporary = tempfile.mkstemp(prefix=f".{path.name}.", dir=path.parent or ".")
    try:
        with os.fdopen(handle, "w", encoding="utf-8") as out:
            out.write(json.dumps({"sandbox": protection.report(), "seed": seed, "rows": rows}, indent=2) + "\n")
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
