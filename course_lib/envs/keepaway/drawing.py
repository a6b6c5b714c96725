"""The keepaway field drawn from above (``KeepawayEnv.render``): grass, the region's lines, the players with their
body directions and the ball."""

from __future__ import annotations

import math

import numpy as np

from course_lib.envs.keepaway.physics import Simulator


def _disc(img: np.ndarray, cx: float, cy: float, r: float, color: tuple[int, int, int]) -> None:
    """Paint a filled disc of radius r pixels centred at pixel (cx, cy)."""
    h, w, _ = img.shape
    x0, x1 = max(int(cx - r), 0), min(int(cx + r) + 2, w)
    y0, y1 = max(int(cy - r), 0), min(int(cy + r) + 2, h)
    if x0 >= x1 or y0 >= y1:
        return
    yy, xx = np.ogrid[y0:y1, x0:x1]
    mask = (xx - cx) ** 2 + (yy - cy) ** 2 <= r * r
    img[y0:y1, x0:x1][mask] = color


def draw_field(sim: Simulator, region_size: float, n_keepers: int, holder: int, size: int = 400) -> np.ndarray:
    """Top-down picture (size x size x 3, uint8): grass, the region's lines, keepers (blue), takers (red), the ball
    (white) and a yellow ring round the keeper deciding now (``holder``; -1 for none)."""
    margin = 2.0
    scale = size / (region_size + 2 * margin)
    half = region_size / 2.0

    def to_px(x: float, y: float) -> tuple[float, float]:
        return (x + half + margin) * scale, (half + margin - y) * scale

    img = np.empty((size, size, 3), dtype=np.uint8)
    img[:] = (40, 130, 60)
    a, b = to_px(-half, half), to_px(half, -half)
    x0, y0, x1, y1 = int(a[0]), int(a[1]), int(b[0]), int(b[1])
    img[y0:y0 + 2, x0:x1 + 2] = img[y1:y1 + 2, x0:x1 + 2] = (240, 240, 240)
    img[y0:y1 + 2, x0:x0 + 2] = img[y0:y1 + 2, x1:x1 + 2] = (240, 240, 240)
    r_player = max(sim.p.player_size * scale, 4.0)
    for i in range(sim.n):
        cx, cy = to_px(sim.px[i], sim.py[i])
        if i == holder:
            _disc(img, cx, cy, r_player + 4, (250, 220, 30))
        _disc(img, cx, cy, r_player, (40, 80, 220) if i < n_keepers else (210, 40, 40))
        hx, hy = cx + r_player * math.cos(sim.body[i]), cy - r_player * math.sin(sim.body[i])
        _disc(img, hx, hy, 1.5, (0, 0, 0))
    bx, by = to_px(sim.bx, sim.by)
    _disc(img, bx, by, max(sim.p.ball_size * scale, 3.0), (255, 255, 255))
    return img


__all__ = ["draw_field"]
