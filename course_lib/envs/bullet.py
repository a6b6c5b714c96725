"""pybullet without its start-up chatter: importing pybullet prints its build time on stderr and every new
client prints ``argv[0]=`` on stdout, from C, where Python's ``sys.stdout`` cannot catch it. In a notebook those
lines land in the committed outputs, so the course's environments import pybullet and open clients from here.

The file descriptor is pointed at /dev/null while pybullet speaks, and C's stdio buffers are flushed before it
is pointed back: when stdout is a pipe or a file (a notebook kernel, a subprocess worker, a log) C buffers its
output, and an unflushed ``argv[0]=`` would otherwise come out later, on the restored stdout.
"""

from __future__ import annotations

import contextlib
import ctypes
import os
import sys

try:
    _LIBC = ctypes.CDLL(None)  # the C library this process runs on (POSIX); fflush(NULL) flushes every stream
except (OSError, TypeError):  # Windows: no such handle, and its C runtime flushes on its own
    _LIBC = None


def _flush_c_streams() -> None:
    if _LIBC is not None:
        _LIBC.fflush(None)


@contextlib.contextmanager
def _quiet(fd: int):
    """Point the OS-level file descriptor ``fd`` at /dev/null for the duration (C code writes there directly)."""
    stream = sys.stdout if fd == 1 else sys.stderr
    stream.flush()
    _flush_c_streams()
    saved = os.dup(fd)
    try:
        with open(os.devnull, "w") as devnull:
            os.dup2(devnull.fileno(), fd)
            yield
            _flush_c_streams()
    finally:
        os.dup2(saved, fd)
        os.close(saved)


with _quiet(2):
    import pybullet  # imported here, silently
from pybullet_utils.bullet_client import BulletClient


def quiet_client(connection_mode: int = pybullet.DIRECT) -> BulletClient:
    """A new pybullet client (DIRECT by default: no window), opened without its ``argv[0]=`` line."""
    with _quiet(1):
        return BulletClient(connection_mode=connection_mode)


def camera_image(client: BulletClient, target, distance: float, yaw: float, pitch: float, width: int = 320,
                 height: int = 240, fov: float = 60.0):
    """An RGB image (height, width, 3) uint8 from pybullet's tiny (CPU) renderer, the camera ``distance`` m
    from ``target`` (x, y, z) at ``yaw`` and ``pitch`` degrees (z up)."""
    import numpy as np

    view = client.computeViewMatrixFromYawPitchRoll(cameraTargetPosition=list(target), distance=distance, yaw=yaw,
                                                    pitch=pitch, roll=0, upAxisIndex=2)
    proj = client.computeProjectionMatrixFOV(fov=fov, aspect=width / height, nearVal=0.05, farVal=30)
    _, _, rgba, _, _ = client.getCameraImage(width, height, view, proj, renderer=pybullet.ER_TINY_RENDERER)
    return np.asarray(rgba, dtype=np.uint8).reshape(height, width, 4)[:, :, :3]


__all__ = ["BulletClient", "camera_image", "pybullet", "quiet_client"]
