"""The ball prediction of ``prediction.BallPrediction`` as compiled kernels: for each of several views of one cycle,
every player's distance to the ball and earliest interception (the UvA Trilearn model, ``prediction``'s docstrings
give it), computed in one call for all views (the true world, or every player's world model).

Each kernel performs the floating-point operations of the plain-Python search it replaced, in its order
(``float_kernels``), so that trajectories stay identical bit for bit.

Arrays: ``players`` (V, 5, N) holds each view's players (rows x, y, vx, vy, body: ``perception_kernels.PX`` ...),
``balls`` (V, >= 4) each view's ball x, y, vx, vy; ``teams`` (V, 2) the players [first, stop) whose interceptions
each view needs (a player's own model: its team's; the true world: everyone). Results: ``spots`` (V, 3, N): each
player's centre distance to the ball (row ``DIST``) and the ball where the player can first have it (rows
``SPOT_X``, ``SPOT_Y``); ``hits`` (V, N + 6): each player's interception cycle t (-1 outside ``teams``), then the
player nearest the ball (``CLOSEST``), whether the ball counts as still (1, ``STILL``), and the keeper and the
taker who have the ball first with their cycles (``FASTEST``: keeper, cycles, taker, cycles; -1 for a team outside
``teams``).
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from course_lib.envs.keepaway.float_kernels import hypot, normalize_angle

DEG = math.pi / 180.0
WHEN_TO_TURN = 7.0 * DEG      # UvA Trilearn PlayerWhenToTurnAngle: dash when within 7 degrees of the target
BOUND_SPEED_STEP = 0.05       # m/cycle: the ball speeds of the interception search's precomputed bounds
DIST, SPOT_X, SPOT_Y = 0, 1, 2        # rows of spots
CLOSEST, STILL, FASTEST = 0, 1, 2     # columns of hits after the N players'



@njit(cache=True, error_model="numpy")
def intercept(px: float, py: float, body: float, speed: float, dist: float, bx: float, by: float, bvx: float,
              bvy: float, reach, reach2, roll, bound, ka: float, max_turn: float, inertia: float):
    """Earliest cycle t at which a player at (px, py), facing ``body``, moving at ``speed``, ``dist`` from the ball,
    has the ball b_t = b_0 + v_0 roll[t] within ka: |b_t - p| - ka <= reach[t - turns], turns = 0 within
    WHEN_TO_TURN of the body, 1 if one turn of at most max_turn / (1 + inertia speed) suffices, else 2; with the
    ball there, or (horizon, the ball at the horizon). ``bound[t]`` = reach[t] + |v| roll[t] (or more) skips the
    cycles that cannot work (``BallPrediction.intercept``)."""
    horizon = roll.size - 1
    t = np.searchsorted(bound, dist - ka, side="left")
    while t <= horizon:
        dx, dy = bx + bvx * roll[t] - px, by + bvy * roll[t] - py
        d2 = dx * dx + dy * dy
        if d2 > reach2[t]:
            jump = np.searchsorted(bound, math.sqrt(d2) - ka + bound[t] - reach[t] - 1e-9, side="left")
            t = jump if jump > t else t + 1
            continue
        gap = math.sqrt(d2) - ka
        if gap > 0.0:
            diff = abs(normalize_angle(math.atan2(dy, dx) - body))   # the angle to b_t off the body direction
            if diff >= WHEN_TO_TURN:
                turns = 1 if diff <= max_turn / (1.0 + inertia * speed) else 2
                if t < turns or gap > reach[t - turns]:
                    t += 1
                    continue
        return t, bx + bvx * roll[t], by + bvy * roll[t]
    return horizon, bx + bvx * roll[horizon], by + bvy * roll[horizon]


@njit(cache=True, error_model="numpy")
def fastest(dist, t, lo: int, hi: int, ka: float) -> tuple[int, int]:
    """The player of [lo, hi) who has the ball first, and its cycles: the one nearest the ball, in 0 cycles, when
    it is within ka; else the least (t_i, dist_i), the lower id on a tie (``BallPrediction.fastest``)."""
    near = lo
    for i in range(lo + 1, hi):
        if dist[i] < dist[near]:
            near = i
    if dist[near] <= ka:
        return near, 0
    best = lo
    for i in range(lo + 1, hi):
        if t[i] < t[best] or (t[i] == t[best] and dist[i] < dist[best]):
            best = i
    return best, t[best]


@njit(cache=True, error_model="numpy")
def predict_views(players, balls, teams, n_keepers: int, reach, reach2, roll, bounds, ka: float, max_turn: float,
                  inertia: float, spots, hits) -> None:
    """Each view's ball prediction (module docstring): the ball counts as still (velocity 0) while some player has
    it within ka or it does not move; the search bound of a moving ball is the table row of the next speed step
    but one, k = trunc(|v| / BOUND_SPEED_STEP) + 2, or reach + |v| roll beyond the table."""
    n = players.shape[2]
    dist = spots[:, DIST]
    for v in range(players.shape[0]):
        x, y, vx, vy = balls[v, 0], balls[v, 1], balls[v, 2], balls[v, 3]
        closest = 0
        for j in range(n):
            dist[v, j] = hypot(x - players[v, 0, j], y - players[v, 1, j])
            if dist[v, j] < dist[v, closest]:
                closest = j
        still = dist[v, closest] <= ka or (vx == 0.0 and vy == 0.0)
        if still:
            vx = vy = 0.0
            bound = reach
        else:
            speed = hypot(vx, vy)
            row = int(speed / BOUND_SPEED_STEP) + 2
            if row < bounds.shape[0]:
                bound = bounds[row]
            else:   # faster than the table
                bound = np.empty_like(reach)
                for t in range(reach.size):
                    bound[t] = reach[t] + speed * roll[t]
        hits[v, n + CLOSEST], hits[v, n + STILL] = closest, still
        first, stop = teams[v, 0], teams[v, 1]
        hits[v, :n] = -1
        for i in range(first, stop):
            speed_i = hypot(players[v, 2, i], players[v, 3, i])
            hits[v, i], spots[v, SPOT_X, i], spots[v, SPOT_Y, i] = intercept(
                players[v, 0, i], players[v, 1, i], players[v, 4, i], speed_i, dist[v, i], x, y, vx, vy, reach,
                reach2, roll, bound, ka, max_turn, inertia)
        for team, (lo, hi) in enumerate(((0, n_keepers), (n_keepers, n))):
            col = n + FASTEST + 2 * team
            if first <= lo and hi <= stop:
                hits[v, col], hits[v, col + 1] = fastest(dist[v], hits[v], lo, hi, ka)
            else:
                hits[v, col] = hits[v, col + 1] = -1
