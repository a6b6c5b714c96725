"""What one view of the keepaway game predicts of the ball, cycle by cycle: where it rolls, who is nearest it,
and when each player can first have it within kicking distance (the interception model of the UvA Trilearn
skills that the keepaway framework is built on). :class:`BallPrediction` is the base of
:class:`~course_lib.envs.keepaway.skills.Skills`, whose GoToBall, Receive and takers read it.
"""

from __future__ import annotations

import bisect
import functools
import math

from course_lib.envs.keepaway.physics import DEG, TWO_PI, ServerParams, World

WHEN_TO_TURN = 7.0 * DEG      # UvA Trilearn PlayerWhenToTurnAngle: dash when within 7 degrees of the target
INTERCEPT_HORIZON = 30        # UvA Trilearn PlayerWhenToIntercept: cycles looked ahead for an interception
BOUND_SPEED_STEP = 0.05       # m/cycle: the ball speeds of the interception search's precomputed bounds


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


class BallPrediction:
    """The ball's predicted trajectory and every player's interception time in one view of the game, cached per
    cycle (recomputed when the world has moved on a cycle).

    Args:
        world: what the players see: the simulator itself, or a player's ``perception.WorldModel``.
    """

    def __init__(self, world: World) -> None:
        self.world = world
        self.p: ServerParams = world.p
        self.reach, self.reach_ka2, self.roll, self._bounds = _tables(self.p)
        self.ka = self.p.kickable_area
        self.ball_still = False
        self._cycle = -1
        self._intercepts: dict[int, tuple[int, float, float]] = {}
        self._fastest: dict[range, tuple[int, int]] = {}
        self.ball_dist: list[float] = []
        self._by_ball: list[int] | None = None   # per-cycle takers by ball distance (Skills' takers sort them)
        self.closest = -1                         # per-cycle player nearest the ball
        # per-cycle predicted ball: b_t = (ball_x + ball_vx roll[t], ball_y + ball_vy roll[t]) (velocity 0 while still)
        self.ball_x = self.ball_y = self.ball_vx = self.ball_vy = 0.0
        self._bound: list[float] | None = None   # per-cycle lower bound on the reach needed, see intercept

    def _refresh(self) -> None:
        """Recompute the ball's predicted trajectory (callers do so when the world has moved on a cycle since):
        noise-free rolling with ball_decay, or standing still while some player has it within kicking distance."""
        sim = self.world
        self._cycle = sim.cycle
        self._intercepts = {}
        self._fastest = {}
        self._by_ball = None
        x, y, vx, vy = sim.bx, sim.by, sim.bvx, sim.bvy
        hypot = math.hypot
        dist = self.ball_dist = [hypot(x - px, y - py) for px, py in zip(sim.px, sim.py)]
        closest = self.closest = dist.index(min(dist))   # the player nearest the ball (the first)
        self.ball_still = dist[closest] <= self.ka or (vx == 0.0 and vy == 0.0)
        self.ball_x, self.ball_y = x, y
        if self.ball_still:  # a ball under a player's control stays with that player
            self.ball_vx = self.ball_vy = 0.0
            self._bound = self.reach
        else:
            self.ball_vx, self.ball_vy = vx, vy
            self._bound = None

    def intercept(self, i: int) -> tuple[int, float, float]:
        """Earliest cycle t at which player i can have the ball within kickable distance, and the ball there.

        Player i reaches ball position b_t when |b_t - p_i| - kickable_area <= reach[t - turns], where reach[n] is
        the distance of n full dashes from rest and turns is the number of turn cycles needed first (0 within
        7 degrees, 1 when one turn at the current speed suffices, else 2). Returns (INTERCEPT_HORIZON, final ball
        position) when no such t exists within the horizon.
        """
        if self._cycle != self.world.cycle:
            self._refresh()
        hit = self._intercepts.get(i)
        if hit is not None:
            return hit
        sim, p = self.world, self.p
        px, py, body = sim.px[i], sim.py[i], sim.body[i]
        ka, reach, reach2, roll = p.kickable_area, self.reach, self.reach_ka2, self.roll
        bx, by, bvx, bvy = self.ball_x, self.ball_y, self.ball_vx, self.ball_vy
        result = (INTERCEPT_HORIZON, bx + bvx * roll[-1], by + bvy * roll[-1])
        # no t' can work while |b_t - p| - kickable_area > reach[t'] + |b_t' - b_t| for a t already tried (the
        # triangle inequality; |b_t' - b_t| = speed (roll[t'] - roll[t])): with bound[t] = reach[t] + speed roll[t],
        # the search starts at the first t with bound[t] >= |b_0 - p| - kickable_area, and from a t out of
        # reach jumps to the first t' with bound[t'] >= |b_t - p| - kickable_area + speed roll[t] (less
        # 1e-9 m, far above the rounding error, so that no t' that works is jumped over). A speed above the ball's
        # gives a looser bound that is as valid (the search may only start earlier and jump shorter, to the same
        # t): the precomputed one of a speed at least one BOUND_SPEED_STEP higher
        if self._bound is None:
            speed = math.hypot(sim.bvx, sim.bvy)
            k = int(speed / BOUND_SPEED_STEP) + 2
            self._bound = self._bounds[k] if k < len(self._bounds) else \
                [r + speed * c for r, c in zip(reach, self.roll)]
        bound = self._bound
        t = bisect.bisect_left(bound, self.ball_dist[i] - ka)
        while t <= INTERCEPT_HORIZON:
            dx, dy = bx + bvx * roll[t] - px, by + bvy * roll[t] - py
            d2 = dx * dx + dy * dy
            if d2 > reach2[t]:
                jump = bisect.bisect_left(bound, math.sqrt(d2) - ka + bound[t] - reach[t] - 1e-9)
                t = jump if jump > t else t + 1
                continue
            gap = math.sqrt(d2) - ka
            if gap > 0.0:
                # the angle to b_t off the body direction (normalize_angle, inline)
                diff = abs((math.atan2(dy, dx) - body + math.pi) % TWO_PI - math.pi)
                if diff >= WHEN_TO_TURN:
                    speed = math.hypot(sim.vx[i], sim.vy[i])
                    turns = 1 if diff <= p.max_moment * DEG / (1.0 + p.inertia_moment * speed) else 2
                    if t < turns or gap > reach[t - turns]:
                        t += 1
                        continue
            result = (t, bx + bvx * roll[t], by + bvy * roll[t])
            break
        self._intercepts[i] = result
        return result

    def fastest(self, players: range) -> tuple[int, int]:
        """The player of ``players`` who reaches the ball first (ties: the closer one) and its cycles to the ball."""
        if self._cycle != self.world.cycle:
            self._refresh()
        hit = self._fastest.get(players)
        if hit is not None:
            return hit
        best, best_key = -1, (INTERCEPT_HORIZON + 2, 0.0)
        dist = self.ball_dist
        closest = self.closest if self.closest in players else min(players, key=dist.__getitem__)
        if dist[closest] <= self.p.kickable_area:  # one of them has the ball: 0 cycles
            self._fastest[players] = (closest, 0)
            return closest, 0
        # nearest the ball first (equal distances in id order, as the keys are compared strictly): a player farther
        # than the best so far wins only by a strictly earlier interception, so one whose search (see intercept)
        # starts at the best's cycle or later is not computed (its search starts at the first t with
        # bound[t] >= its distance - kickable_area, and its cycles are at least that or the horizon)
        for i in sorted(players, key=dist.__getitem__):
            if best >= 0 and (best_key[0] == 0 or self._bound[best_key[0] - 1] < dist[i] - self.ka):
                continue
            key = (self.intercept(i)[0], dist[i])
            if key < best_key:
                best, best_key = i, key
        self._fastest[players] = (best, best_key[0])
        return best, best_key[0]


__all__ = ["BOUND_SPEED_STEP", "INTERCEPT_HORIZON", "WHEN_TO_TURN", "BallPrediction"]
