"""pybullet without its start-up chatter: importing pybullet prints its build time on stderr and every new
client prints ``argv[0]=`` on stdout, from C, where Python's ``sys.stdout`` cannot catch it. In a notebook those
lines land in the committed outputs, so the course's environments import pybullet and open clients from here.
"""

from __future__ import annotations

import contextlib
import os
import sys


@contextlib.contextmanager
def _quiet(fd: int):
    """Point the OS-level file descriptor ``fd`` at /dev/null for the duration (C code writes there directly)."""
    stream = sys.stdout if fd == 1 else sys.stderr
    stream.flush()
    saved = os.dup(fd)
    try:
        with open(os.devnull, "w") as devnull:
            os.dup2(devnull.fileno(), fd)
            yield
    finally:
        os.dup2(saved, fd)
        os.close(saved)


with _quiet(2):
    import pybullet  # noqa: E402  (imported here, silently)
from pybullet_utils.bullet_client import BulletClient  # noqa: E402


def quiet_client(connection_mode: int = pybullet.DIRECT) -> BulletClient:
    """A new pybullet client (DIRECT by default: no window), opened without its ``argv[0]=`` line."""
    with _quiet(1):
        return BulletClient(connection_mode=connection_mode)


__all__ = ["BulletClient", "pybullet", "quiet_client"]
