"""What one view of the keepaway game predicts of the ball, cycle by cycle: where it rolls, who is nearest it,
and when each player can first have it within kicking distance (the interception model of the UvA Trilearn
skills that the keepaway framework is built on). :class:`BallPrediction` is the base of
:class:`~course_lib.envs.keepaway.skills.Skills`, whose GoToBall, Receive and takers read it.
"""

from __future__ import annotations

import functools

import numpy as np

from course_lib.envs.keepaway import prediction_kernels as kernels
from course_lib.envs.keepaway.physics import DEG, ServerParams, World
from course_lib.envs.keepaway.prediction_kernels import BOUND_SPEED_STEP, WHEN_TO_TURN

INTERCEPT_HORIZON = 30        # UvA Trilearn PlayerWhenToIntercept: cycles looked ahead for an interception


@functools.lru_cache(maxsize=16)
def _tables(p: ServerParams) -> tuple:
    """The skills' fixed tables for one set of parameters (shared read-only by every ``BallPrediction``): reach[n], the
    distance of n full-power dashes from rest (effort 1), the interception model; (reach[n] + kickable_area)^2;
    roll[t] = (1 - ball_decay^t) / (1 - ball_decay), the distance factor of a ball rolling t cycles
    (b_t = b_0 + v_0 roll[t]); and :meth:`BallPrediction.intercept`'s bounds reach[t] + s roll[t] for the ball speeds
    s = k BOUND_SPEED_STEP, k = 0, 1, ..., up to two steps above ball_speed_max."""
    reach, v, x = [0.0], 0.0, 0.0
    for _ in range(INTERCEPT_HORIZON + 1):
        u = min(v + min(p.max_power * p.dash_power_rate, p.player_accel_max), p.player_speed_max)
        x += u
        v = p.player_decay * u
        reach.append(x)
    reach_ka2 = [(r + p.kickable_area) ** 2 for r in reach]
    roll = [(1.0 - p.ball_decay ** t) / (1.0 - p.ball_decay) for t in range(INTERCEPT_HORIZON + 1)]
    bounds = [[r + k * BOUND_SPEED_STEP * c for r, c in zip(reach, roll)]
              for k in range(int(p.ball_speed_max / BOUND_SPEED_STEP) + 3)]
    return reach, reach_ka2, roll, bounds


@functools.lru_cache(maxsize=16)
def table_arrays(p: ServerParams) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """:func:`_tables` as read-only arrays (bounds as rows of one array), for ``prediction_kernels``."""
    arrays = tuple(np.array(table, dtype=float) for table in _tables(p))
    for a in arrays:
        a.flags.writeable = False
    return arrays


def kernel_constants(p: ServerParams) -> tuple[float, float, float]:
    """The interception model's constants as ``prediction_kernels.predict_views`` takes them: kickable_area,
    max_moment in radians, inertia_moment."""
    return p.kickable_area, p.max_moment * DEG, p.inertia_moment


class BallPrediction:
    """The ball's predicted trajectory and every player's interception time in one view of the game, cached per
    cycle (recomputed when the world has moved on a cycle).

    Args:
        world: what the players see: the simulator itself, or a player's ``perception.WorldModel``.
        n_keepers: players 0..n_keepers-1 are keepers, the others takers (the teams :meth:`fastest` compares).
    """

    def __init__(self, world: World, n_keepers: int) -> None:
        self.world = world
        self.n_keepers = n_keepers
        self.p: ServerParams = world.p
        self.roll = _tables(self.p)[2]
        self.ka = self.p.kickable_area
        self.ball_still = False
        self._cycle = -1
        self.ball_dist: list[float] = []
        self._by_ball: list[int] | None = None   # per-cycle takers by ball distance (Skills' takers sort them)
        self.closest = -1                         # per-cycle player nearest the ball
        # per-cycle predicted ball: b_t = (ball_x + ball_vx roll[t], ball_y + ball_vy roll[t]) (velocity 0 while still)
        self.ball_x = self.ball_y = self.ball_vx = self.ball_vy = 0.0
        self._hits: list[int] = []                # per-cycle interception cycle of each player, and the ball there
        self._spot_x: list[float] = []
        self._spot_y: list[float] = []
        n = world.n   # the constants and buffers of prediction_kernels.predict_views for this one view
        self._constants = (*table_arrays(self.p), *kernel_constants(self.p))
        self._out = (np.zeros((1, 3, n)), np.zeros((1, n + 6), dtype=np.int64))
        self._everyone = np.array([[0, n]])
        self._teams = {range(n_keepers): 0, range(n_keepers, n): 1}

    def restart(self) -> None:
        """Forget this cycle's prediction: the world starts a new episode, whose cycles count from 0 again."""
        self._cycle = -1

    def _refresh(self) -> None:
        """Take this cycle's prediction (callers do so when the world has moved on a cycle since): the ball rolling
        noise-free with ball_decay, or standing still while some player has it within kicking distance, and every
        player's interception (:meth:`intercept`), computed by ``prediction_kernels`` (for a world model, with the
        other models)."""
        world = self.world
        self._cycle = world.cycle
        self._by_ball = None
        (self.ball_dist, self._spot_x, self._spot_y), self._hits = \
            world.predicted if world.predicted is not None else self._predict()
        self.closest, still = self._hits[world.n:world.n + 2]
        self.ball_still = bool(still)
        self.ball_x, self.ball_y = world.bx, world.by
        if self.ball_still:  # a ball under a player's control stays with that player
            self.ball_vx = self.ball_vy = 0.0
        else:
            self.ball_vx, self.ball_vy = world.bvx, world.bvy

    def _predict(self) -> tuple:
        """``prediction_kernels.predict_views`` on this one view."""
        w = self.world
        players = np.array([w.px, w.py, w.vx, w.vy, w.body])[None]
        balls = np.array([[w.bx, w.by, w.bvx, w.bvy]])
        kernels.predict_views(players, balls, self._everyone, self.n_keepers, *self._constants, *self._out)
        return self._out[0].tolist()[0], self._out[1].tolist()[0]

    def intercept(self, i: int) -> tuple[int, float, float]:
        """Earliest cycle t at which player i can have the ball within kickable distance, and the ball there.

        Player i reaches ball position b_t when |b_t - p_i| - kickable_area <= reach[t - turns], where reach[n] is
        the distance of n full dashes from rest and turns is the number of turn cycles needed first (0 within
        7 degrees, 1 when one turn at the current speed suffices, else 2). Returns (INTERCEPT_HORIZON, final ball
        position) when no such t exists within the horizon. The search (``prediction_kernels.intercept``) starts
        at the first t with bound[t] = reach[t] + speed roll[t] >= |b_0 - p| - kickable_area and from a t out of
        reach jumps to the first t' with bound[t'] >= |b_t - p| - kickable_area + speed roll[t] (less 1e-9 m, far
        above the rounding error), by the triangle inequality |b_t' - b_t| = speed (roll[t'] - roll[t]); speed
        is rounded up to the next BOUND_SPEED_STEP but one, whose bound is precomputed (a looser bound is as valid).
        """
        if self._cycle != self.world.cycle:
            self._refresh()
        t = self._hits[i]
        if t < 0:
            raise ValueError(f"player {i}'s interception is not predicted in this view (a player's own world model "
                             f"predicts its team's)")
        return t, self._spot_x[i], self._spot_y[i]

    def fastest(self, players: range) -> tuple[int, int]:
        """The player of ``players`` (the keepers or the takers) who reaches the ball first and its cycles to the
        ball: 0 for the one nearest the ball when it is within kicking distance, else the earliest interception
        (ties: the closer one, then the lower id), as ``prediction_kernels.fastest`` computes it."""
        if self._cycle != self.world.cycle:
            self._refresh()
        team = self._teams.get(players)
        if team is None:
            raise ValueError(f"fastest compares the keepers {range(self.n_keepers)} or the takers, got {players}")
        col = self.world.n + kernels.FASTEST + 2 * team
        best, cycles = self._hits[col], self._hits[col + 1]
        if best < 0:
            raise ValueError(f"the fastest of {players} is not predicted in this view (a player's own world model "
                             f"predicts its team's)")
        return best, cycles


__all__ = ["BOUND_SPEED_STEP", "INTERCEPT_HORIZON", "WHEN_TO_TURN", "BallPrediction"]
