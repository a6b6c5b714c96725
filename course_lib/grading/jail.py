"""The sandbox a graded notebook's kernel runs in: bubblewrap (``bwrap``) on Linux.

Inside: a read-only view of the system and of Python's environment, the answer-free library
(:mod:`.answer_free`) mounted over the real one (and over any other copy on ``sys.path``), nothing else of the
course or the submissions; a size-capped private folder holding only this notebook's copy, a fresh HOME and
IPYTHONDIR, user site off; no network; its own PID, IPC and UTS namespaces (it cannot see or signal the grader or
any other process); killed with its parent. Run as root, bwrap needs no user namespace and the kernel drops to
an unprivileged uid of its grader's own (no account has it, no other grader shares it, so a process limit on it
counts this batch's kernel alone) before it starts; run as a user, bwrap uses an unprivileged user namespace.
The limits on the whole sandbox come from :mod:`.cgroups`. :func:`probe` says which of these protections work
on this machine; where bwrap cannot start, :func:`Jail.line` says what is off.
"""

from __future__ import annotations

import functools
import json
import os
import shutil
import subprocess
import sys
from dataclasses import dataclass, field
from pathlib import Path

KERNEL_UIDS = 1_500_000_000  # + the grader's pid: a uid of its own, with no account, for each grader's kernels
SANDBOX = "/sandbox"  # the private folder as the kernel sees it: work/ (its cwd), home/, ipython/, tmp/, in/
PROTECTIONS = ("read-only system", "answer-free library only", "private folder only", "fresh HOME", "no network",
               "own PID namespace", "unprivileged uid", "limits on the whole sandbox")
INSTALL_HINT = "install bubblewrap (Debian/Ubuntu: apt-get install bubblewrap; Fedora: dnf install bubblewrap)"

# Run by bwrap inside the sandbox: make the private folder, copy the notebook in, drop to the unprivileged uid,
# set the process limit on it, and become the kernel.
_INSIDE = (
    "import json, os, resource, sys\n"
    "c = json.loads(sys.argv[1])\n"
    "for d in ('work', 'home', 'ipython', 'tmp'):\n"
    "    os.mkdir(c['root'] + '/' + d, 0o700)\n"
    "    c['uid'] is None or os.chown(c['root'] + '/' + d, c['uid'], c['uid'])\n"
    "with open(c['root'] + '/in/' + c['name'], 'rb') as src, open(c['root'] + '/work/' + c['name'], 'wb') as dst:\n"
    "    dst.write(src.read())\n"
    "if c['uid'] is not None:\n"
    "    os.chown(c['root'] + '/work/' + c['name'], c['uid'], c['uid'])\n"
    "    c['nproc'] and resource.setrlimit(resource.RLIMIT_NPROC, (c['nproc'], c['nproc']))\n"
    "    os.setgroups([]); os.setresgid(c['uid'], c['uid'], c['uid']); os.setresuid(c['uid'], c['uid'], c['uid'])\n"
    "os.environ.pop('JPY_PARENT_PID', None)  # the grader's pid means nothing here; bwrap kills us with it\n"
    "os.chdir(c['root'] + '/work')\n"
    "os.execv(c['argv'][0], c['argv'])\n"
)


@dataclass(frozen=True)
class Jail:
    """How notebooks are sandboxed on this machine: ``bwrap`` (None: no sandbox), root mode, what is off."""

    bwrap: str | None
    as_root: bool = False
    off: dict[str, str] = field(default_factory=dict)  # protection -> why it is off
    kernel_uid: int | None = None  # the uid the kernel drops to (root mode only)

    def line(self) -> str:
        """One line for the grader's output: what protects the notebooks, and what does not."""
        if not self.off:
            return "sandbox: bubblewrap, every protection on (" + ", ".join(PROTECTIONS) + ")"
        reasons = sorted(set(self.off.values()))
        return ("sandbox " + ("partly on" if self.bwrap else "OFF") + ": protections off: " +
                ", ".join(p for p in PROTECTIONS if p in self.off) + " (" + "; ".join(reasons) + ")")

    def report(self) -> dict:
        return {"tool": "bubblewrap" if self.bwrap else None, "on": [p for p in PROTECTIONS if p not in self.off],
                "off": {p: self.off[p] for p in PROTECTIONS if p in self.off}, "line": self.line()}

    @property
    def uid(self) -> int | None:
        """The uid the kernel drops to inside the sandbox (None: it keeps the grader's)."""
        return self.kernel_uid if self.bwrap and self.as_root else None

    def kernel_command(self, kernel: list[str], *, library: Path, build: Path, private: Path, name: str,
                       disk_bytes: int, max_processes: int) -> list[str]:
        """bwrap's command line that runs ``kernel`` in the sandbox (``private``/in holds the notebook)."""
        args = [self.bwrap, "--unshare-pid", "--unshare-ipc", "--unshare-uts", "--unshare-net",
                "--unshare-cgroup-try", "--die-with-parent"]
        if not self.as_root:
            args += ["--unshare-user"]
        args += ["--dev", "/dev", "--proc", "/proc", "--perms", "1777", "--size", str(disk_bytes), "--tmpfs", "/tmp"]
        created: set[str] = set()
        for source in _system_paths():
            args += _bind(source, source, created, read_only=True)
        for copy in _library_copies(library):
            args += _bind(build, copy, created, read_only=True)
        args += ["--perms", "0755", "--size", str(disk_bytes), "--tmpfs", SANDBOX]
        args += ["--ro-bind", str(private / "in"), f"{SANDBOX}/in"]
        args += _bind(private / "run", private / "run", created, read_only=False)
        args += _bind(private / "grader", private / "grader", created, read_only=True)
        config = {"root": SANDBOX, "name": name, "uid": self.uid, "nproc": max_processes, "argv": kernel}
        return [*args, "--", sys.executable, "-I", "-S", "-c", _INSIDE, json.dumps(config)]


def _bind(source: Path | str, dest: Path | str, created: set[str], read_only: bool) -> list[str]:
    """bwrap arguments that bind ``source`` at ``dest``, creating its missing parents with mode 0755."""
    args = []
    for parent in reversed(Path(dest).parents):
        text = str(parent)
        if text != "/" and text not in created and not _covered(text, created):
            args += ["--perms", "0755", "--dir", text]
            created.add(text)
    if os.path.islink(source) and str(source) == str(dest):
        return args + ["--symlink", os.readlink(source), str(dest)]
    created.add(str(dest) + "/")  # a mount: whatever lies below it exists already
    return args + ["--ro-bind" if read_only else "--bind", str(source), str(dest)]


def _covered(path: str, created: set[str]) -> bool:
    """Whether ``path`` lies inside a folder already mounted (entries ending in "/")."""
    return any(path.startswith(done) for done in created if done.endswith("/"))


def _system_paths() -> list[str]:
    """The system folders and Python's own (its prefixes, and the site-packages folders on sys.path), read-only.

    Nothing else on sys.path goes in: not the course's folder (solutions, lessons), and not the folder the grader
    was started in (``python -m`` puts it first on sys.path, and it may hold the submissions).
    """
    system = [p for p in ("/usr", "/bin", "/sbin", "/lib", "/lib32", "/lib64", "/libx32", "/etc") if os.path.lexists(p)]
    course = Path(__file__).resolve().parents[2]
    python = {sys.prefix, sys.base_prefix, sys.exec_prefix, os.path.dirname(os.path.dirname(sys.executable))}
    python |= {p for p in sys.path if p and os.path.isdir(p) and Path(p).name in ("site-packages", "dist-packages")}
    keep = []
    for path in sorted(python):
        resolved = Path(path).resolve()
        if resolved == course or course in resolved.parents or resolved in course.parents:
            continue  # the course's folder stays out; only the answer-free library goes in
        if not any(path.startswith(p.rstrip("/") + "/") or path == p for p in system + keep):
            keep.append(path)
    return system + keep


def _library_copies(library: Path) -> list[Path]:
    """Where the kernel could import ``course_lib`` from: the grader's library and any copy on sys.path."""
    copies = [library]
    for path in sys.path:
        candidate = Path(path or ".").resolve() / "course_lib"
        if path and (candidate / "__init__.py").exists() and candidate not in copies:
            copies.append(candidate)
    return copies


@functools.lru_cache(maxsize=1)
def probe() -> Jail:
    """Which protections the sandbox gives on this machine (bwrap found and started once to find out)."""
    off_all = lambda why: Jail(None, off={p: why for p in PROTECTIONS})  # noqa: E731
    if not sys.platform.startswith("linux"):
        return off_all(f"no bubblewrap sandbox on {sys.platform}")
    bwrap = shutil.which("bwrap")
    if bwrap is None:
        return off_all(f"bwrap not found: {INSTALL_HINT}")
    as_root = hasattr(os, "getuid") and os.getuid() == 0
    for root_mode in ([True, False] if as_root else [False]):
        jail = Jail(bwrap, as_root=root_mode)
        if _starts(jail):
            off = {}
            if as_root and not root_mode:
                off["unprivileged uid"] = "bwrap cannot run here without a user namespace, so the kernel's uid " \
                                          "is root's outside it"
            return Jail(bwrap, as_root=root_mode, off=off, kernel_uid=KERNEL_UIDS + os.getpid() if root_mode else None)
    return off_all("bwrap is installed but cannot create namespaces here (a container without user namespaces?)")


def _starts(jail: Jail) -> bool:
    args = [jail.bwrap, "--unshare-pid", "--unshare-net", "--die-with-parent", *([] if jail.as_root else
            ["--unshare-user"]), "--dev", "/dev", "--proc", "/proc"]
    created: set[str] = set()
    for source in _system_paths():
        args += _bind(source, source, created, read_only=True)
    try:
        done = subprocess.run([*args, sys.executable, "-I", "-S", "-c", "pass"], capture_output=True, timeout=60)
    except (OSError, subprocess.TimeoutExpired):
        return False
    return done.returncode == 0
