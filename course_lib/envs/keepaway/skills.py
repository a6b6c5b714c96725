"""The players' skills, built from the primitive dash/turn/kick commands, and the hand-coded taker policy.

These follow the skills of Stone, Sutton & Kuhlmann, "Reinforcement Learning for RoboCup Soccer Keepaway"
(Adaptive Behavior, 2005), as the keepaway thesis ("Deep Reinforcement Learning in Keepaway Soccer", master's
thesis) describes them, and the behaviour of the standardized keepaway player framework that the thesis ran
(itself built on the UvA Trilearn skills):

* HoldBall(): stay put and keep kicking the ball to a spot inside the kickable area; when a taker is within 5 m of
  the ball, the spot is 45 degrees off the line from the taker, on the side away from where the taker is heading.
* PassBall(k): kick the ball towards keeper k so that it would arrive with speed ``pass_end_speed`` (one kick when
  the ball lies well, otherwise first a kick that repositions the ball on the receiver's side of the body).
* GoToBall(): intercept: one dash into kicking reach when the ball is that close (the framework's
  ``interceptClose``), else run to the ball's predicted position at the first cycle at which the player can reach it.
* GetOpen(): move to the least congested point of a 5 x 5 grid over the region (15% border) whose pass lane from
  the predicted receiving point is free of takers (a cone of half-width 0.3 per metre, takers farther than the
  point do not count): the framework's simple stand-in for SPAR.
* BlockPass(k): stand between the ball and keeper k (4 m in front of k, or half-way when closer).
* Receive (keepers without the ball): GoToBall() if this keeper can reach the ball first, else GetOpen().
* Takers (hand-coded-T): the two takers closest to the ball (and the fastest one) go to the ball, a taker that has
  it holds it; any others BlockPass the most open keeper. In 3 vs 2 this is All-to-ball.

Each skill reads one ``physics.World``: the deciding player's own world model (``perception``) when perception
noise is on, the true world when it is off; each returns one command tuple for the current cycle (see
``physics``).
"""

from __future__ import annotations

import math

from course_lib.envs.keepaway.congestion import Congestion
from course_lib.envs.keepaway.physics import (
    DASH,
    DEG,
    KICK,
    NO_COMMAND,
    TURN,
    TWO_PI,
    World,
    normalize_angle,
)
from course_lib.envs.keepaway.prediction import WHEN_TO_TURN, BallPrediction

HOLD_OPPONENT_RANGE = 5.0     # HoldBall turns the ball away from a taker closer than this to the ball
HOLD_RATIO_KEEPER = 0.7       # HoldBall keeps the ball at player_size + ball_size + ratio * kickable_margin
HOLD_RATIO_TAKER = 0.3
REPOSITION_RATIO = 0.16       # kick the ball close to the body before a pass that one kick cannot make
GET_OPEN_BUFFER = 1.5         # GetOpen stops (turns to the ball) within this distance of its target
CONE_WIDTH = 0.3              # pass-lane cone half-width per metre from the passer
BLOCK_DISTANCE = 4.0


class Skills(BallPrediction):
    """Skills of the players who decide from one view of the game, on that view's per-cycle ball prediction and
    interception times (:class:`~course_lib.envs.keepaway.prediction.BallPrediction`). A player with its own world model gets its own ``Skills``; players who all read the true
    world can share one.

    Args:
        world: what the players see: the simulator itself, or a player's ``perception.WorldModel`` (players
            0..K-1 are keepers, K..K+T-1 takers).
        n_keepers: K.
        n_takers: T.
        half_x: half the region's length in metres.
        half_y: half the region's width in metres.
        pass_end_speed: speed (m/cycle) a pass should have when it reaches the receiver (1.2, UvA Trilearn).
        congestion: ``(board, view)``: a ``congestion.Congestion`` over several views, ``world`` being its view
            number ``view``, so that the views' congestion is computed in one pass (the keepers' world models);
            None gives this Skills its own.
    """

    def __init__(self, world: World, n_keepers: int, n_takers: int, half_x: float, half_y: float,
                 pass_end_speed: float = 1.2, congestion: tuple[Congestion, int] | None = None) -> None:
        super().__init__(world, n_keepers)
        self.k, self.t = n_keepers, n_takers
        self.keepers, self.takers = range(n_keepers), range(n_keepers, n_keepers + n_takers)
        self.half_x, self.half_y = half_x, half_y
        self.pass_end_speed = pass_end_speed
        self.rest_roll = 1.0 / (1.0 - self.p.player_decay)   # distance to rest from a speed of 1: 1 / (1 - decay)
        # GetOpen's congestion: this view's own, or a view of one shared by several Skills (see congestion)
        self.congestion, self.view = (Congestion([world], half_x, half_y), 0) if congestion is None else congestion

    def restart(self) -> None:
        """Forget this cycle's prediction and congestion: the world starts a new episode."""
        super().restart()
        self.congestion.restart()

    # ------------------------------------------------------------------ movement

    def turn_to_point(self, i: int, x: float, y: float) -> tuple[int, float, float]:
        """Turn the body towards (x, y) as seen from the next cycle's position, undoing the inertia factor."""
        sim, p = self.world, self.p
        nx, ny = sim.px[i] + sim.vx[i], sim.py[i] + sim.vy[i]
        # the angle to (x, y) off the body direction (normalize_angle, inline)
        ang = (math.atan2(y - ny, x - nx) - sim.body[i] + math.pi) % TWO_PI - math.pi
        speed = math.hypot(sim.vx[i], sim.vy[i])
        moment = ang / DEG * (1.0 + p.inertia_moment * speed)
        limit = p.max_moment  # clamp to [-limit, limit] as max(-limit, min(limit, moment)) would
        moment = moment if moment < limit else limit
        return (TURN, moment if moment > -limit else -limit, 0.0)

    def dash_to_point(self, i: int, x: float, y: float) -> tuple[int, float, float]:
        """Dash along the body with the power that brings the player closest to (x, y) next cycle."""
        sim, p = self.world, self.p
        c, s = math.cos(sim.body[i]), math.sin(sim.body[i])
        along = (x - sim.px[i]) * c + (y - sim.py[i]) * s
        v_along = sim.vx[i] * c + sim.vy[i] * s
        power = (along - v_along) / (p.dash_power_rate * sim.effort[i])
        limit = p.max_power  # clamp to [-limit, limit] as max(-limit, min(limit, power)) would
        power = power if power < limit else limit
        return (DASH, power if power > -limit else -limit, 0.0)

    def move_to(self, i: int, x: float, y: float, when_to_turn: float = WHEN_TO_TURN) -> tuple[int, float, float]:
        """Dash to (x, y) when it lies within ``when_to_turn`` radians of the body direction, else turn to it.

        The direction is measured from where the player will come to rest, p + v / (1 - player_decay).
        """
        sim = self.world
        roll = self.rest_roll
        fx, fy = sim.px[i] + sim.vx[i] * roll, sim.py[i] + sim.vy[i] * roll
        # the angle to (x, y) off the body direction (normalize_angle, inline)
        ang = (math.atan2(y - fy, x - fx) - sim.body[i] + math.pi) % TWO_PI - math.pi
        if abs(ang) < when_to_turn:
            return self.dash_to_point(i, x, y)
        return self.turn_to_point(i, x, y)

    # ------------------------------------------------------------------ ball handling

    def _kick(self, i: int, ax: float, ay: float, rate: float) -> tuple[int, float, float]:
        """Kick that adds acceleration (ax, ay) to the ball (power capped at max_power)."""
        power = min(math.hypot(ax, ay) / rate, self.p.max_power)
        return (KICK, power, normalize_angle(math.atan2(ay, ax) - self.world.body[i]) / DEG)

    def freeze_ball(self, i: int) -> tuple[int, float, float]:
        """Kick against the ball's velocity so that it stops (as far as one kick can)."""
        sim = self.world
        rate = sim.kick_rate(i)
        if rate <= 0.0:
            return NO_COMMAND
        return self._kick(i, -sim.bvx, -sim.bvy, rate)

    def kick_ball_close_to_body(self, i: int, rel: float, ratio: float) -> tuple[int, float, float]:
        """Kick the ball to the spot at angle ``rel`` (radians, relative to the body) and distance
        player_size + ball_size + ratio * kickable_margin from where the player will be next cycle.

        When one kick cannot get it there and the ball is moving, the ball is frozen instead.
        """
        sim, p = self.world, self.p
        rate = sim.kick_rate(i)
        if rate <= 0.0:
            return NO_COMMAND
        r = p.player_size + p.ball_size + ratio * p.kickable_margin
        a = sim.body[i] + rel
        tx = sim.px[i] + sim.vx[i] + r * math.cos(a)
        ty = sim.py[i] + sim.vy[i] + r * math.sin(a)
        ax, ay = tx - sim.bx - sim.bvx, ty - sim.by - sim.bvy
        if math.hypot(ax, ay) > p.max_power * rate and math.hypot(sim.bvx, sim.bvy) > 0.1:
            return self._kick(i, -sim.bvx, -sim.bvy, rate)
        return self._kick(i, ax, ay, rate)

    def hold_ball(self, i: int, ratio: float, opponents: range) -> tuple[int, float, float]:
        """HoldBall(): keep the ball in the kickable area, away from the closest opponent (see module docstring)."""
        sim = self.world
        best, best_d = -1, HOLD_OPPONENT_RANGE
        for j in opponents:
            d = math.hypot(sim.px[j] - sim.bx, sim.py[j] - sim.by)
            if d < best_d:
                best, best_d = j, d
        rel = 0.0
        if best >= 0:
            away = math.atan2(sim.py[i] - sim.py[best], sim.px[i] - sim.px[best])
            side = -1.0 if normalize_angle(sim.body[best] - away) > 0 else 1.0
            rel = normalize_angle(away + side * 45.0 * DEG - sim.body[i])
        p = self.p
        r = p.player_size + p.ball_size + ratio * p.kickable_margin
        a = sim.body[i] + rel
        spot_x, spot_y = sim.px[i] + r * math.cos(a), sim.py[i] + r * math.sin(a)
        if math.hypot(sim.bx - spot_x, sim.by - spot_y) < 0.3:
            # the ball already lies at the spot: turn to it if it stays well inside the kickable area
            nbx, nby = sim.bx + sim.bvx, sim.by + sim.bvy
            if math.hypot(nbx - sim.px[i] - sim.vx[i], nby - sim.py[i] - sim.vy[i]) < 0.85 * p.kickable_area:
                return self.turn_to_point(i, nbx, nby)
        return self.kick_ball_close_to_body(i, rel, ratio)

    def kick_to(self, i: int, x: float, y: float, end_speed: float) -> tuple[int, float, float]:
        """Kick the ball towards (x, y) so that it would arrive with speed ``end_speed``.

        The first speed follows from the decay: distance = (v0 - v_end) / (1 - ball_decay), so
        v0 = v_end + distance * (1 - ball_decay), capped at ball_speed_max. When the player's own body lies in the
        ball's path, or one kick cannot reach v0 from a badly placed ball, the ball is first kicked close to the
        body on the target's side (turning it round the body a quarter at a time).
        """
        sim, p = self.world, self.p
        rate = sim.kick_rate(i)
        if rate <= 0.0:
            return NO_COMMAND
        dx, dy = x - sim.bx, y - sim.by
        dist = math.hypot(dx, dy)
        if dist < 1e-9:
            return self.freeze_ball(i)
        ex, ey = dx / dist, dy / dist
        speed = min(end_speed + dist * (1.0 - p.ball_decay), p.ball_speed_max)
        nx, ny = sim.px[i] + sim.vx[i], sim.py[i] + sim.vy[i]
        ox, oy = nx - sim.bx, ny - sim.by
        ahead = ox * ex + oy * ey
        blocked = ahead > 0.0 and abs(ox * ey - oy * ex) < p.player_size + p.ball_size + 0.05
        ax, ay = speed * ex - sim.bvx, speed * ey - sim.bvy
        need = math.hypot(ax, ay) / rate
        if not blocked:
            if need <= p.max_power:
                return self._kick(i, ax, ay, rate)
            if need <= 1.05 * p.max_power or rate >= 0.85 * p.kick_power_rate:
                return self._kick_max_along(i, ex, ey, rate)
        ball_dir = math.atan2(sim.by - ny, sim.bx - nx)
        delta = normalize_angle(math.atan2(y - ny, x - nx) - ball_dir)
        if abs(delta) > math.pi / 2:
            delta = math.copysign(math.pi / 2, delta)
        return self.kick_ball_close_to_body(i, normalize_angle(ball_dir + delta - sim.body[i]), REPOSITION_RATIO)

    def _kick_max_along(self, i: int, ex: float, ey: float, rate: float) -> tuple[int, float, float]:
        """Full-power kick whose result moves the ball along the unit vector (ex, ey): the acceleration cancels the
        ball's sideways velocity and spends the rest along (ex, ey)."""
        sim = self.world
        amax = self.p.max_power * rate
        side = -sim.bvx * ey + sim.bvy * ex  # ball velocity along the normal (-ey, ex)
        if abs(side) >= amax:
            return self._kick(i, ey * side, -ex * side, rate)
        along = math.sqrt(amax * amax - side * side)
        return self._kick(i, along * ex + side * ey, along * ey - side * ex, rate)

    def pass_ball(self, i: int, k: int) -> tuple[int, float, float]:
        """PassBall(k): kick towards keeper k's current position with the pass end speed."""
        return self.kick_to(i, self.world.px[k], self.world.py[k], self.pass_end_speed)

    def dash_into_reach(self, i: int) -> tuple[int, float, float] | None:
        """One dash, forwards or backwards along the body, after which the ball is within 0.95 kickable_area of
        player i, or None when there is none: the first option of the keepaway framework's close interception
        (``BasicPlayer::interceptClose``).

        With q = p + v the player's next position without a dash and b the ball's predicted next position (a ball
        at some player's feet stays put, as the framework's world model sets the velocity of a ball in an
        opponent's kicking reach to zero), the dash aims at one of the two points of the body line at distance
        r = player_size + ball_size + kickable_margin / 6 from b (the one that needs the smaller power; the
        framework prefers the one farther up the field), or, when neither works, at the body line's point
        nearest b: power = (along-body offset) / (dash_power_rate * effort), capped at max_power.
        """
        if self._cycle != self.world.cycle:
            self._refresh()
        w, p = self.world, self.p
        rate = p.dash_power_rate * w.effort[i]
        reach = 0.95 * p.kickable_area
        roll = self.roll[1]
        dx = self.ball_x + self.ball_vx * roll - w.px[i] - w.vx[i]
        dy = self.ball_y + self.ball_vy * roll - w.py[i] - w.vy[i]
        if dx * dx + dy * dy > (reach + p.max_power * rate) ** 2:  # out of one dash's reach: no need to look
            return None
        c, s = math.cos(w.body[i]), math.sin(w.body[i])
        along, across = dx * c + dy * s, dy * c - dx * s
        r = p.player_size + p.ball_size + p.kickable_margin / 6.0
        targets = []
        if abs(across) < r:
            h = math.sqrt(r * r - across * across)
            targets = sorted((along - h, along + h), key=abs)
        for t in (*targets, along):
            power = max(-p.max_power, min(p.max_power, t / rate))
            if math.hypot(along - power * rate, across) < reach:
                return (DASH, power, 0.0)
        return None

    def go_to_ball(self, i: int) -> tuple[int, float, float]:
        """GoToBall(): turn to the ball when it is already kickable; else one dash into kicking reach when
        :meth:`dash_into_reach` finds one; else run to the interception point.

        The player dashes when the point lies ahead within half the kickable distance of its body line, or within
        7 degrees of it; otherwise it turns first.
        """
        sim = self.world
        if self._cycle != sim.cycle:
            self._refresh()
        if self.ball_dist[i] <= self.ka:  # sim.kickable(i), from this cycle's distances
            return self.turn_to_point(i, sim.bx, sim.by)
        close = self.dash_into_reach(i)
        if close is not None:
            return close
        _, x, y = self.intercept(i)
        c, s = math.cos(sim.body[i]), math.sin(sim.body[i])
        dx, dy = x - sim.px[i], y - sim.py[i]
        if dx * c + dy * s > 0.0 and abs(dx * s - dy * c) < 0.5 * self.p.kickable_area:
            return self.dash_to_point(i, x, y)  # running straight on passes close enough to the ball
        return self.move_to(i, x, y)

    # ------------------------------------------------------------------ positioning

    def _least_congested(self, i: int) -> int:
        """The least congested grid point for keeper i (the first of :meth:`_congestion_order`), where the
        congestion of a point is the sum over the other players of 1 / distance (``congestion``)."""
        return self.congestion.least(self.view, i)

    def _congestion_order(self, i: int) -> list[int]:
        """Grid point indices sorted by congestion for keeper i, least congested first (ties by index)."""
        return self.congestion.order(self.view, i)

    def lane_is_open(self, from_x: float, from_y: float, x: float, y: float) -> bool:
        """Whether no taker stands in the pass lane from (from_x, from_y) to (x, y).

        A taker at w (relative to the start) is in the lane s when its projection lies on the segment,
        0 <= w.s <= |s|^2, it lies within the cone, |s x w| < CONE_WIDTH * (w.s) (distance from the lane less
        than CONE_WIDTH times the distance along it), and it is closer to the start than the target, |w| < |s|
        (the keepaway framework's ``WorldModel::getNrInSetInCone``).
        """
        sim = self.world
        sx, sy = x - from_x, y - from_y
        ss = sx * sx + sy * sy
        for j in self.takers:
            wx, wy = sim.px[j] - from_x, sim.py[j] - from_y
            dot = wx * sx + wy * sy
            if 0.0 <= dot <= ss and abs(sx * wy - sy * wx) < CONE_WIDTH * dot and wx * wx + wy * wy < ss:
                return False
        return True

    def open_point(self, i: int, from_x: float, from_y: float) -> tuple[float, float]:
        """GetOpen()'s target for keeper i: the least congested grid point with an open lane from (from_x, from_y)
        (the region's centre if there is none). The least congested point is most often open: the whole order
        is sorted only when it is not."""
        gx, gy = self.congestion.grid_x, self.congestion.grid_y
        g = self._least_congested(i)
        if self.lane_is_open(from_x, from_y, gx[g], gy[g]):
            return gx[g], gy[g]
        for g in self._congestion_order(i)[1:]:
            if self.lane_is_open(from_x, from_y, gx[g], gy[g]):
                return gx[g], gy[g]
        return 0.0, 0.0

    def get_open(self, i: int, from_x: float, from_y: float) -> tuple[int, float, float]:
        """GetOpen(): move to :meth:`open_point`; once within 1.5 m of it, turn to the ball."""
        sim = self.world
        x, y = self.open_point(i, from_x, from_y)
        if math.hypot(x - sim.px[i], y - sim.py[i]) < GET_OPEN_BUFFER:
            return self.turn_to_point(i, sim.bx, sim.by)
        return self.move_to(i, x, y)

    def block_pass(self, i: int, k: int) -> tuple[int, float, float]:
        """BlockPass(k): stand on the line from keeper k to the ball, 4 m from k (half-way when closer)."""
        sim = self.world
        dx, dy = sim.bx - sim.px[k], sim.by - sim.py[k]
        d = math.hypot(dx, dy)
        if d < 1e-9:
            return self.go_to_ball(i)
        step = min(BLOCK_DISTANCE, d / 2.0) / d
        x, y = sim.px[k] + dx * step, sim.py[k] + dy * step
        if math.hypot(x - sim.px[i], y - sim.py[i]) < GET_OPEN_BUFFER:
            return self.turn_to_point(i, sim.bx, sim.by)
        return self.move_to(i, x, y, when_to_turn=25.0 * DEG)

    # ------------------------------------------------------------------ team behaviours

    def receive(self, i: int) -> tuple[int, float, float]:
        """Receive: GoToBall() if keeper i reaches the ball first among the keepers, else GetOpen() for a pass
        from where the fastest keeper will meet the ball."""
        if self._cycle != self.world.cycle:
            self._refresh()
        fastest, cycles = self.fastest(self.keepers)
        if fastest == i:
            return self.go_to_ball(i)
        roll = self.roll[cycles]
        return self.get_open(i, self.ball_x + self.ball_vx * roll, self.ball_y + self.ball_vy * roll)

    def taker_command(self, j: int) -> tuple[int, float, float]:
        """Hand-coded-T for taker j: the taker nearest the ball holds it when it can kick it; the two takers
        nearest the ball (and, with more than two takers, the fastest one) go to the ball, or turn to it while
        another taker has it; any other taker blocks the pass to the most open keeper."""
        if self._cycle != self.world.cycle:
            self._refresh()
        sim, k, t, dist, takers = self.world, self.k, self.t, self.ball_dist, self.takers
        if self._by_ball is None:
            self._by_ball = sorted(takers, key=dist.__getitem__)
        by_ball, closest_player = self._by_ball, self.closest
        ka = self.ka
        if j == by_ball[0] and dist[j] <= ka:
            return self.hold_ball(j, HOLD_RATIO_TAKER, self.keepers)
        if j not in by_ball[:2] and (t <= 2 or self.fastest(takers)[0] != j):
            return self.block_pass(j, self._most_open_keeper())
        if closest_player != j and closest_player >= k and dist[closest_player] < ka:
            return self.turn_to_point(j, sim.bx, sim.by)
        return self.go_to_ball(j)

    def _most_open_keeper(self) -> int:
        """The keeper (not the one nearest the ball) with the largest angle, vertex at the ball, to any taker."""
        sim, k = self.world, self.k
        holder = min(range(k), key=self.ball_dist.__getitem__)
        best, best_angle = holder, -1.0
        for i in range(k):
            if i == holder:
                continue
            a_i = math.atan2(sim.py[i] - sim.by, sim.px[i] - sim.bx)
            angle = min(abs(normalize_angle(math.atan2(sim.py[j] - sim.by, sim.px[j] - sim.bx) - a_i))
                        for j in self.takers)
            if angle > best_angle:
                best, best_angle = i, angle
        return best
