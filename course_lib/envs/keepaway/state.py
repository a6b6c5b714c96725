"""The keepers' state variables: what the learner sees at a decision point.

For K keepers and T takers, from the point of view of K1 (the keeper with the ball), with K2..KK sorted by
distance to K1, T1..TT sorted by distance to K1 and C the centre of the region (the keepaway thesis, "Deep
Reinforcement Learning in Keepaway Soccer", Section 4.3.1; Stone, Sutton & Kuhlmann 2005), in this order:

| block | variables | count (3 vs 2) |
|---|---|---|
| ``keeper_center`` | dist(K1, C), ..., dist(KK, C) | 3 |
| ``taker_center`` | dist(T1, C), ..., dist(TT, C) | 2 |
| ``keeper_dist`` | dist(K1, K2), ..., dist(K1, KK) | 2 |
| ``taker_dist`` | dist(K1, T1), ..., dist(K1, TT) | 2 |
| ``open_dist`` | min_j dist(Ki, Tj) for i = 2..K | 2 |
| ``open_angle`` | min_j ang(Ki, K1, Tj) in degrees (vertex at K1) for i = 2..K | 2 |

That is 4K + 2T - 3 variables: 13 in 3 vs 2, 19 in 4 vs 3. Distances are in metres, angles in degrees.

Perception noise: the variables are computed from K1's view. Given its world model (``perception``), which is
already quantised, use ``quantize_step = 0``; given the true world and ``quantize_step = q > 0``, each player's
position relative to K1 is first rescaled to the distance a see message would report,
``perception.seen_distance(d, q)``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from course_lib.envs.keepaway.perception import EPS
from course_lib.envs.keepaway.physics import World


@dataclass(frozen=True)
class StateLayout:
    """Slices of each block of the state vector for K keepers and T takers (see the module docstring)."""

    n_keepers: int
    n_takers: int

    @property
    def size(self) -> int:
        return 4 * self.n_keepers + 2 * self.n_takers - 3

    @property
    def keeper_center(self) -> slice:
        return slice(0, self.n_keepers)

    @property
    def taker_center(self) -> slice:
        return slice(self.n_keepers, self.n_keepers + self.n_takers)

    @property
    def keeper_dist(self) -> slice:
        start = self.n_keepers + self.n_takers
        return slice(start, start + self.n_keepers - 1)

    @property
    def taker_dist(self) -> slice:
        start = 2 * self.n_keepers + self.n_takers - 1
        return slice(start, start + self.n_takers)

    @property
    def open_dist(self) -> slice:
        start = 2 * self.n_keepers + 2 * self.n_takers - 1
        return slice(start, start + self.n_keepers - 1)

    @property
    def open_angle(self) -> slice:
        start = 3 * self.n_keepers + 2 * self.n_takers - 2
        return slice(start, start + self.n_keepers - 1)


def state_variables(sim: World, k1: int, n_keepers: int, n_takers: int,
                    quantize_step: float) -> tuple[np.ndarray, list[int]]:
    """The 4K + 2T - 3 state variables seen by keeper ``k1`` and the keeper ids in the order K1, K2, ..., KK.

    The order is by perceived distance to K1, so that action k (pass to K(k+1)) names the keeper the state calls
    K(k+1). The variables are float32 (see the module docstring).

    Args:
        sim: the world K1 sees: its world model or the simulator (keepers are players 0..K-1, takers K..K+T-1; the region's centre is the origin).
        k1: the keeper with the ball.
        n_keepers: K.
        n_takers: T.
        quantize_step: the log-quantisation step of seen distances (0 for exact perception).
    """
    px, py, hypot, atan2, exp, log = sim.px, sim.py, math.hypot, math.atan2, math.exp, math.log
    x0, y0 = px[k1], py[k1]
    n = n_keepers + n_takers
    sx, sy, sd = [0.0] * n, [0.0] * n, [0.0] * n   # each player as K1 sees it, relative to K1, and its distance
    for i in range(n):
        dx, dy = px[i] - x0, py[i] - y0
        d = hypot(dx, dy)
        if i != k1 and d > 0.0 and quantize_step > 0.0:   # scaled to seen_distance(d, quantize_step), inline
            scale = round(exp(round(log(d + EPS) / quantize_step) * quantize_step) / 0.1) * 0.1 / d
            dx, dy = dx * scale, dy * scale
            d = hypot(dx, dy)
        sx[i], sy[i], sd[i] = dx, dy, d
    keepers = [k1, *sorted([i for i in range(n_keepers) if i != k1], key=sd.__getitem__)]
    takers = sorted(range(n_keepers, n), key=sd.__getitem__)
    others = keepers[1:]
    out = [hypot(x0 + sx[i], y0 + sy[i]) for i in (*keepers, *takers)]
    out += [sd[i] for i in (*others, *takers)]
    out += [min([hypot(sx[i] - sx[j], sy[i] - sy[j]) for j in takers]) for i in others]
    pi, two_pi = math.pi, 2 * math.pi
    taker_dirs = [atan2(sy[j], sx[j]) for j in takers]
    for i in others:
        ai = atan2(sy[i], sx[i])
        out.append(min([abs((a - ai + pi) % two_pi - pi) for a in taker_dirs]) * 180.0 / pi)
    return np.array(out, dtype=np.float32), keepers
