"""The batch grader's process limits and clean-up: a notebook read and checked in memory, the launcher that starts
a kernel (or its bubblewrap sandbox, :mod:`.jail`) inside the notebook's cgroup and under per-process limits, and
no survivors.

On Linux the grader makes itself a child subreaper (``prctl(PR_SET_CHILD_SUBREAPER)``), so processes a notebook
leaves behind become the grader's children, and it kills and reaps all of them before the next notebook starts;
in the sandbox they also die with its PID namespace, and the notebook's cgroup is killed as a whole.
"""

from __future__ import annotations

import json
import os
import signal
import sys
import time

import nbformat

# The launcher: enter the notebook's cgroup, set the per-process limits given on its command line, leave SIGINT
# to the kernel (which sets its own handler; bwrap must not die of it), then become bwrap or the kernel (same pid).
_LAUNCHER = (
    "import json, os, resource, signal, sys\n"
    "c = json.loads(sys.argv[1])\n"
    "for path in c['cgroups']:\n"
    "    with open(path, 'w') as procs:\n"
    "        procs.write(str(os.getpid()))\n"
    "resource.setrlimit(resource.RLIMIT_CORE, (0, 0))\n"
    "for name, value in c['limits']:\n"
    "    value and resource.setrlimit(getattr(resource, name), (value, value))\n"
    "signal.signal(signal.SIGINT, signal.SIG_IGN)\n"
    "os.execv(c['argv'][0], c['argv'])\n"
)


class NotGraded(Exception):
    """The notebook could not be graded; the message says why."""


def read_notebook(data: bytes, name: str) -> nbformat.NotebookNode:
    """The submission ``data`` as a validated nbformat 4 notebook; NotGraded says what is wrong otherwise."""
    try:
        raw = json.loads(data.decode("utf-8"))
    except (UnicodeDecodeError, ValueError, RecursionError):
        raise NotGraded(f"invalid notebook: {name} is not valid notebook JSON") from None
    if not isinstance(raw, dict) or not isinstance(raw.get("cells"), list):
        raise NotGraded(f"valid JSON but not a notebook: {name} has no list of cells")
    if raw.get("nbformat") != 4:
        raise NotGraded(f"not an nbformat 4 notebook: {name} has nbformat = {raw.get('nbformat')!r} "
                        "(open and save it in Jupyter)")
    try:
        nbformat.validate(raw)
        notebook = nbformat.reads(json.dumps(raw), as_version=4)
    except Exception as err:  # nbformat's ValidationError, or a structure it cannot even walk
        first = str(err).strip().splitlines()[0] if str(err).strip() else type(err).__name__
        raise NotGraded(f"not a valid nbformat 4 notebook: {name}: {first[:200]}") from None
    return notebook


def limited_command(command: list[str], memory_bytes: int, max_processes: int, file_bytes: int,
                    cgroups: list[str] = ()) -> list[str]:
    """``command`` prefixed by the launcher that enters ``cgroups`` (their cgroup.procs files), applies the
    per-process limits (0 = no limit) and then execs it.

    ``max_processes`` counts on top of the tasks your user already runs, because Linux's RLIMIT_NPROC counts
    every task (process or thread) of the user, not only the kernel's (and does not hold for root at all).
    """
    processes = _user_tasks() + max_processes if max_processes else 0
    limits = [("RLIMIT_AS", memory_bytes), ("RLIMIT_NPROC", processes), ("RLIMIT_FSIZE", file_bytes)]
    config = {"cgroups": list(cgroups), "limits": limits, "argv": command}
    return [sys.executable, "-I", "-S", "-c", _LAUNCHER, json.dumps(config)]


def _user_tasks() -> int:
    """How many tasks (threads) the current user runs, from /proc (0 where there is no /proc)."""
    uid, total = str(os.getuid()), 0
    for entry in _proc_entries():
        try:
            with open(f"/proc/{entry}/status", encoding="utf-8") as status:
                fields = dict(line.split(":", 1) for line in status if ":" in line)
        except OSError:
            continue
        if fields.get("Uid", "").split()[:1] == [uid]:
            total += int(fields.get("Threads", "1").strip() or 1)
    return total


def _proc_entries() -> list[str]:
    try:
        return [entry for entry in os.listdir("/proc") if entry.isdigit()]
    except OSError:
        return []


def become_subreaper() -> bool:
    """Linux: adopt the orphans of this process's descendants (PR_SET_CHILD_SUBREAPER); False elsewhere."""
    if not sys.platform.startswith("linux"):
        return False
    import ctypes

    libc = ctypes.CDLL(None, use_errno=True)
    return libc.prctl(36, 1, 0, 0, 0) == 0  # 36 = PR_SET_CHILD_SUBREAPER


def descendants(root: int | None = None) -> list[int]:
    """The pids of every living (non-zombie) descendant of ``root`` (default: this process), from /proc."""
    root = os.getpid() if root is None else root
    children: dict[int, list[int]] = {}
    for entry in _proc_entries():
        try:
            with open(f"/proc/{entry}/stat", encoding="utf-8") as stat:
                fields = stat.read().rsplit(")", 1)[1].split()
        except (OSError, IndexError):
            continue
        if fields[0] != "Z":
            children.setdefault(int(fields[1]), []).append(int(entry))
    found, stack = [], [root]
    while stack:
        for child in children.get(stack.pop(), []):
            found.append(child)
            stack.append(child)
    return found


def kill_descendants() -> int:
    """Stop, then kill, every descendant of this process until none is left; reap them. Returns how many."""
    killed: set[int] = set()
    for _ in range(100):
        alive = descendants()
        if not alive:
            break
        for sig in (signal.SIGSTOP, signal.SIGKILL):  # stopped first, so that none can fork a replacement
            for pid in alive:
                try:
                    os.kill(pid, sig)
                except ProcessLookupError:
                    pass
        killed.update(alive)
        _reap()
        time.sleep(0.01)
    _reap()
    return len(killed)


def _reap() -> None:
    while True:
        try:
            pid, _ = os.waitpid(-1, os.WNOHANG)
        except ChildProcessError:
            return
        if pid == 0:
            return


def cpu_seconds(pid: int) -> float:
    """CPU time of process ``pid`` and of its children it has waited for (user + system), from /proc."""
    try:
        with open(f"/proc/{pid}/stat", encoding="utf-8") as stat:
            fields = stat.read().rsplit(")", 1)[1].split()
    except (OSError, IndexError):
        return 0.0
    ticks = sum(int(x) for x in fields[11:15])  # utime, stime, cutime, cstime (fields 14-17 of stat)
    return ticks / os.sysconf("SC_CLK_TCK")


def tree_cpu_seconds(root: int) -> float:
    """CPU time of process ``root`` and of every living descendant (each with its waited-for children)."""
    return sum(cpu_seconds(pid) for pid in [root, *descendants(root)])
