"""Limits on a whole sandbox, summed over all its processes: a control group per notebook (Linux).

cgroups v2 where this process's group can hold a child with the ``memory`` and ``pids`` controllers; otherwise
the v1 ``memory``, ``pids`` and ``cpuacct`` hierarchies (a hybrid machine). The group caps the processes and
threads (``pids.max``), the memory of all its processes together (``memory.max`` / ``memory.limit_in_bytes``)
and counts the CPU time of every process in it, children included. Without a writable group (not root, a
container that hides them) :func:`create` returns None and only per-process rlimits apply.
"""

from __future__ import annotations

import os
import secrets
import signal
import time
from pathlib import Path

_V1 = {"memory": "memory.limit_in_bytes", "pids": "pids.max", "cpuacct": None}


class Group:
    """The cgroup(s) of one notebook: ``folders`` (one per v1 hierarchy, or the one v2 folder)."""

    def __init__(self, folders: dict[str, Path], v2: bool) -> None:
        self.folders, self.v2 = folders, v2

    def procs_files(self) -> list[str]:
        """The ``cgroup.procs`` files a process writes its pid to, to enter the group (children follow)."""
        return sorted({str(folder / "cgroup.procs") for folder in self.folders.values()})

    def pids(self) -> set[int]:
        found: set[int] = set()
        for path in self.procs_files():
            try:
                found |= {int(line) for line in Path(path).read_text().split()}
            except (OSError, ValueError):
                pass
        return found

    def cpu_seconds(self) -> float:
        """CPU time used by every process that was ever in the group (user + system)."""
        try:
            if self.v2:
                stat = dict(line.split() for line in (self.folders["v2"] / "cpu.stat").read_text().splitlines())
                return int(stat["usage_usec"]) / 1e6
            return int((self.folders["cpuacct"] / "cpuacct.usage").read_text()) / 1e9
        except (OSError, KeyError, ValueError):
            return 0.0

    def kill(self) -> None:
        """Kill every process in the group until it is empty (v2: ``cgroup.kill``)."""
        if self.v2 and (self.folders["v2"] / "cgroup.kill").exists():
            _write(self.folders["v2"] / "cgroup.kill", "1")
        for _ in range(200):
            alive = self.pids()
            if not alive:
                return
            for pid in alive:
                try:
                    os.kill(pid, signal.SIGKILL)
                except (ProcessLookupError, PermissionError):
                    pass
            time.sleep(0.01)

    def remove(self) -> None:
        """Kill what is left and remove the group's folders."""
        self.kill()
        for folder in self.folders.values():
            for _ in range(50):
                try:
                    folder.rmdir()
                    break
                except FileNotFoundError:
                    break
                except OSError:  # a process still leaving
                    time.sleep(0.02)


def _write(path: Path, text: str) -> None:
    with open(path, "w", encoding="ascii") as out:
        out.write(text)


def _own_groups() -> dict[str, str]:
    """This process's cgroup path per controller ("" key for v2), from /proc/self/cgroup."""
    groups = {}
    try:
        for line in Path("/proc/self/cgroup").read_text().splitlines():
            _, controllers, path = line.split(":", 2)
            for name in controllers.split(",") if controllers else [""]:
                groups[name] = path
    except (OSError, ValueError):
        pass
    return groups


def _mounts() -> dict[str, Path]:
    """The mount point of each v1 controller's hierarchy and of the v2 one ("" key), from /proc/self/mountinfo."""
    found: dict[str, Path] = {}
    try:
        for line in Path("/proc/self/mountinfo").read_text().splitlines():
            fields = line.split()
            dash = fields.index("-")
            kind, options, root = fields[dash + 1], fields[-1].split(","), fields[3]
            if root != "/":
                continue
            if kind == "cgroup2":
                found.setdefault("", Path(fields[4]))
            elif kind == "cgroup":
                for name in options:
                    found.setdefault(name, Path(fields[4]))
    except (OSError, ValueError):
        pass
    return found


def create(memory_bytes: int, max_processes: int) -> Group | None:
    """A fresh group with these limits (0: none), or None where no writable cgroup is available."""
    if not hasattr(os, "getuid") or os.getuid() != 0:
        return None
    name = f"course-grading-{os.getpid()}-{secrets.token_hex(6)}"  # the grader's pid: a stale group shows whose
    own, mounts = _own_groups(), _mounts()
    return _create_v2(own, mounts, name, memory_bytes, max_processes) or \
        _create_v1(own, mounts, name, memory_bytes, max_processes)


def _create_v2(own, mounts, name, memory_bytes, max_processes) -> Group | None:
    """A v2 group under this process's own group, or under the nearest ancestor that can hold one (a group with
    processes of its own cannot enable controllers for children: cgroups v2's no-internal-processes rule)."""
    if "" not in mounts or "" not in own:
        return None
    parent, folder = mounts[""] / own[""].lstrip("/"), None
    for candidate in [parent, *parent.parents]:
        if candidate != mounts[""] and mounts[""] not in candidate.parents:
            break  # above the cgroup file system
        folder = _v2_child(candidate, name)
        if folder is not None:
            break
    if folder is None:
        return None
    group = Group({"v2": folder}, v2=True)
    try:
        memory_bytes and _write(folder / "memory.max", str(memory_bytes))
        memory_bytes and (folder / "memory.swap.max").exists() and _write(folder / "memory.swap.max", "0")
        max_processes and _write(folder / "pids.max", str(max_processes))
    except OSError:
        group.remove()
        return None
    return group


def _v2_child(parent: Path, name: str) -> Path | None:
    """``parent``/``name`` with the memory and pids controllers, or None where ``parent`` cannot give them."""
    try:
        if not {"memory", "pids"} <= set((parent / "cgroup.controllers").read_text().split()):
            return None
        enabled = set((parent / "cgroup.subtree_control").read_text().split())
        for controller in {"memory", "pids", "cpu"} - enabled:
            try:
                _write(parent / "cgroup.subtree_control", "+" + controller)
            except OSError:
                pass
        if not {"memory", "pids"} <= set((parent / "cgroup.subtree_control").read_text().split()):
            return None
        (parent / name).mkdir()
    except OSError:
        return None
    return parent / name


def _create_v1(own, mounts, name, memory_bytes, max_processes) -> Group | None:
    folders: dict[str, Path] = {}
    try:
        for controller, limit_file in _V1.items():
            if controller not in mounts or controller not in own:
                raise OSError(f"no {controller} hierarchy")
            folder = mounts[controller] / own[controller].lstrip("/") / name
            folder.mkdir()
            folders[controller] = folder
            limit = {"memory": memory_bytes, "pids": max_processes}.get(controller)
            if limit_file and limit:
                _write(folder / limit_file, str(limit))
    except OSError:
        Group(folders, v2=False).remove()
        return None
    return Group(folders, v2=False)
