"""Soccer-server 2D physics for keepaway: the movement model, the dash/turn/kick commands, stamina, collisions.

This follows rcssserver 15.2.2, the server the keepaway thesis ran (the file named with each step is the
server's source at tag ``rcssserver-15.2.2``). Per cycle (100 ms) every object (ball or player) moves as
(``object.cpp``, ``MPObject::_inc``)

    u = v + a            (a is capped at accel_max, then u is capped at speed_max)
    u = u + noise        (polar: length uniform in [0, rand * |u|], direction uniform in (-pi, pi])
    p = p + u
    v = decay * u,  a = 0

A dash of power P (in [-100, 100]) accelerates a player along its body direction by P * dash_power_rate * effort,
and costs P stamina (2|P| backwards), at most stamina + extra_stamina (``player.cpp``, ``dash``).
A kick of power P (in [0, 100]) in direction theta (relative to the body) accelerates the ball by
P * kick_power_rate * (1 - 0.25 dir_diff / 180 - 0.25 dist_diff / kickable_margin), where dir_diff is the angle
between the body direction and the direction to the ball (degrees) and dist_diff the gap between the player's and
the ball's edges, plus a polar noise of length uniform in [0, kick_rand * P / 100 * (pos_rate + speed_rate)],
pos_rate = 0.5 + 0.25 (dir_diff / 180 + dist_diff / kickable_margin), speed_rate = 0.5 + 0.5 |v_ball| /
(ball_speed_max * ball_decay) (``player.cpp``, ``kick``). A turn by moment m (in [-180, 180] degrees) rotates the
body by (1 + r) m / (1 + inertia_moment * speed), r uniform in [-player_rand, player_rand] (``player.cpp``,
``turn``). Overlapping objects are moved apart and each one's velocity is multiplied by -0.1 (``stadium.cpp``,
``collisions``); stamina, effort and recovery follow ``player.cpp``'s ``updateStamina``.

Everything is plain Python floats on purpose: with five players and a ball, numpy's per-call overhead costs more
than the arithmetic, and the simulator must run more than 10 000 cycles per second on one core.
"""

from __future__ import annotations

import itertools
import math
from dataclasses import dataclass, fields
from functools import cached_property

import numpy as np

TWO_PI = 2.0 * math.pi
DEG = math.pi / 180.0

# command kinds: a command is a tuple (kind, arg1, arg2)
NONE, DASH, TURN, KICK = 0, 1, 2, 3
NO_COMMAND = (NONE, 0.0, 0.0)
EPS = 1.0e-10   # the server's EPS (utility.h)


def normalize_angle(a: float) -> float:
    """Wrap an angle in radians to [-pi, pi)."""
    return (a + math.pi) % TWO_PI - math.pi


@dataclass(frozen=True)
class ServerParams:
    """The soccer server's physical parameters as the keepaway thesis ran them: rcssserver 15.2.2's defaults, with
    the one value that the keepaway framework 0.6 sets when it starts the server.

    Distances are in metres, speeds in metres per cycle, accelerations in metres per cycle squared, angles in
    degrees. Sources: ``serverparam.cpp`` is rcssserver 15.2.2's ``src/serverparam.cpp`` (its constants such as
    ``PLAYER_SPEED_MAX``), which the default player type copies (``heteroplayer.cpp``, ``setDefault``);
    ``keepaway.py`` is the keepaway framework's launcher, which starts the server with
    ``server::stamina_inc_max=3500``; ``object.h`` is the server's source where the collision factor is written
    into the code rather than a parameter.

    | name | default | meaning | source |
    |---|---|---|---|
    | ball_decay | 0.94 | ball speed kept per cycle | serverparam.cpp |
    | ball_rand | 0.05 | ball motion noise factor | serverparam.cpp |
    | ball_size | 0.085 | ball radius | serverparam.cpp |
    | ball_speed_max | 3.0 | ball speed cap (2.7 before 12.0.0) | serverparam.cpp |
    | ball_accel_max | 2.7 | ball acceleration cap (one cycle's kicks together) | serverparam.cpp |
    | player_decay | 0.4 | player speed kept per cycle | serverparam.cpp |
    | player_rand | 0.1 | player motion (and turn) noise factor | serverparam.cpp |
    | player_size | 0.3 | player radius | serverparam.cpp |
    | player_speed_max | 1.05 | player speed cap (1.2 before 13.0.0) | serverparam.cpp |
    | player_accel_max | 1.0 | player acceleration cap | serverparam.cpp |
    | dash_power_rate | 0.006 | acceleration per unit of dash power (times effort) | serverparam.cpp |
    | kick_power_rate | 0.027 | acceleration per unit of kick power (times the kick-position factor) | serverparam.cpp |
    | kick_rand | 0.1 | kick noise factor (0 before 12.0.0) | serverparam.cpp |
    | kickable_margin | 0.7 | ball kickable within player_size + ball_size + kickable_margin | serverparam.cpp |
    | inertia_moment | 5.0 | turn = moment / (1 + inertia_moment * speed) | serverparam.cpp |
    | max_power | 100.0 | dash/kick power limit | serverparam.cpp |
    | max_moment | 180.0 | turn moment limit | serverparam.cpp |
    | stamina_max | 8000.0 | full stamina (4000 before 13.0.0) | serverparam.cpp |
    | stamina_inc_max | 3500.0 | stamina recovered per cycle (times recovery); the server's default is 45 | keepaway.py |
    | extra_stamina | 50.0 | a dash may spend this much more than the stamina left (0 before 13.0.0) | serverparam.cpp |
    | stamina_capacity | 130600.0 | stamina a player can recover in one episode; negative: no limit | serverparam.cpp |
    | recover_dec_thr, recover_dec, recover_min | 0.3, 0.002, 0.5 | recovery drops below 30% stamina | serverparam.cpp |
    | effort_dec_thr, effort_dec, effort_min | 0.3, 0.005, 0.6 | effort drops below 30% stamina | serverparam.cpp |
    | effort_inc_thr, effort_inc | 0.6, 0.01 | effort recovers above 60% stamina | serverparam.cpp |
    | collision_factor | -0.1 | velocity factor of an object that collided in a cycle | object.h |

    With stamina_inc_max 3500 a player regains in one cycle more than a cycle of dashing costs, so in keepaway
    nobody tires; the referee gives every player full stamina and capacity at each episode's start
    (``referee.cpp``, ``KeepawayRef::resetField``).
    """

    ball_decay: float = 0.94
    ball_rand: float = 0.05
    ball_size: float = 0.085
    ball_speed_max: float = 3.0
    ball_accel_max: float = 2.7
    player_decay: float = 0.4
    player_rand: float = 0.1
    player_size: float = 0.3
    player_speed_max: float = 1.05
    player_accel_max: float = 1.0
    dash_power_rate: float = 0.006
    kick_power_rate: float = 0.027
    kick_rand: float = 0.1
    kickable_margin: float = 0.7
    inertia_moment: float = 5.0
    max_power: float = 100.0
    max_moment: float = 180.0
    stamina_max: float = 8000.0
    stamina_inc_max: float = 3500.0
    extra_stamina: float = 50.0
    stamina_capacity: float = 130600.0
    recover_dec_thr: float = 0.3
    recover_dec: float = 0.002
    recover_min: float = 0.5
    effort_dec_thr: float = 0.3
    effort_dec: float = 0.005
    effort_min: float = 0.6
    effort_inc_thr: float = 0.6
    effort_inc: float = 0.01
    collision_factor: float = -0.1

    def __post_init__(self) -> None:
        for f in fields(self):
            value = getattr(self, f.name)
            if not isinstance(value, (int, float)) or not math.isfinite(value):
                raise ValueError(f"ServerParams.{f.name} must be a finite number, got {value!r}")
        for name in ("ball_size", "player_size", "ball_speed_max", "player_speed_max", "ball_accel_max",
                     "player_accel_max", "dash_power_rate", "kick_power_rate", "kickable_margin", "max_power",
                     "stamina_max"):
            if getattr(self, name) <= 0:
                raise ValueError(f"ServerParams.{name} must be > 0, got {getattr(self, name)!r}")
        for name in ("ball_rand", "player_rand", "kick_rand", "extra_stamina", "stamina_inc_max"):
            if getattr(self, name) < 0:
                raise ValueError(f"ServerParams.{name} must be >= 0, got {getattr(self, name)!r}")
        for name in ("ball_decay", "player_decay"):
            if not 0.0 <= getattr(self, name) < 1.0:
                raise ValueError(f"ServerParams.{name} must be in [0, 1), got {getattr(self, name)!r}")

    @cached_property
    def kickable_area(self) -> float:
        """Centre distance within which a player can kick the ball: player_size + ball_size + kickable_margin."""
        return self.player_size + self.ball_size + self.kickable_margin


class UniformStream:
    """Uniform numbers in [-1, 1) drawn from a numpy Generator in blocks (one numpy call per 4096 numbers).

    ``next()`` returns the next number; a block is drawn only when the previous one is used up (the first call
    draws the first), so the generator is consumed at the same moments whatever the block size divides.
    """

    __slots__ = ("next",)

    def __init__(self, rng: np.random.Generator, block: int = 4096) -> None:
        if block < 1:
            raise ValueError(f"block must be >= 1, got {block}")
        blocks = (rng.uniform(-1.0, 1.0, block).tolist() for _ in itertools.repeat(None))
        self.next = itertools.chain.from_iterable(blocks).__next__  # one C call per number


class World:
    """What a player can know about one keepaway game: players 0..n-1 and the ball, with the queries the skills ask.

    State (plain Python lists, one entry per player): ``px, py`` position, ``vx, vy`` velocity, ``body`` body
    direction in radians, ``effort``; the ball: ``bx, by, bvx, bvy``; ``cycle`` counts simulated cycles. Coordinates
    have the region's centre at the origin, x to the right and y up. The :class:`Simulator` is the true world; a
    player's world model (``perception.WorldModel``) is its noisy, possibly one cycle old estimate of it.

    Args:
        n_players: number of players (keepers and takers together).
        params: physical parameters (see :class:`ServerParams`).
    """

    def __init__(self, n_players: int, params: ServerParams) -> None:
        if n_players < 1:
            raise ValueError(f"n_players must be >= 1, got {n_players}")
        self.n = n_players
        self.p = params
        n = n_players
        self.px = [0.0] * n
        self.py = [0.0] * n
        self.vx = [0.0] * n
        self.vy = [0.0] * n
        self.body = [0.0] * n
        self.effort = [1.0] * n
        self.bx = self.by = self.bvx = self.bvy = 0.0
        self.cycle = 0
        # this cycle's ball prediction when a view computes it itself (``perception.WorldModel``, with the other
        # models), in ``prediction_kernels``' form; None: ``prediction.BallPrediction`` computes it
        self.predicted: tuple | None = None

    # ------------------------------------------------------------------ queries

    def ball_distance(self, i: int) -> float:
        """Centre distance from player i to the ball."""
        return math.hypot(self.bx - self.px[i], self.by - self.py[i])

    def kickable(self, i: int) -> bool:
        """Whether player i can kick the ball (centre distance <= kickable_area)."""
        return self.ball_distance(i) <= self.p.kickable_area

    def kick_rate(self, i: int) -> float:
        """Acceleration per unit of kick power for player i now (0 when the ball is not kickable).

        rate = kick_power_rate * (1 - 0.25 * dir_diff / 180 - 0.25 * dist_diff / kickable_margin)
        """
        p = self.p
        dx, dy = self.bx - self.px[i], self.by - self.py[i]
        dist = math.hypot(dx, dy)
        if dist > p.kickable_area:
            return 0.0
        dir_diff = abs(normalize_angle(math.atan2(dy, dx) - self.body[i])) / DEG
        dist_diff = max(0.0, dist - p.player_size - p.ball_size)
        return p.kick_power_rate * (1.0 - 0.25 * dir_diff / 180.0 - 0.25 * dist_diff / p.kickable_margin)


class Simulator(World):
    """The true world of one keepaway game, moved by soccer-server physics (see :class:`World` for the state; the
    simulator adds ``stamina``, ``recovery`` and ``capacity`` per player).

    Each cycle, :meth:`execute` applies one command per player (simultaneously: turns and kicks are computed from
    the state at the start of the cycle) and then moves every object, resolves collisions and updates stamina.

    Args:
        n_players: number of players (keepers and takers together).
        params: physical parameters (see :class:`ServerParams`).
        noise: add the server's motion, turn and kick noise (``ball_rand``, ``player_rand``, ``kick_rand``).
        rng: the random generator that drives the noise.
    """

    def __init__(self, n_players: int, params: ServerParams, noise: bool, rng: np.random.Generator) -> None:
        super().__init__(n_players, params)
        self.noise = bool(noise)
        self.uniform = UniformStream(rng)
        self.stamina = [params.stamina_max] * n_players
        self.recovery = [1.0] * n_players
        self.capacity = [params.stamina_capacity] * n_players
        self.ball_collision = [False] * n_players  # player i touched the ball in the last cycle (sense_body)
        self._player_pairs = list(itertools.combinations(range(n_players), 2))

    # ------------------------------------------------------------------ placement

    def place_player(self, i: int, x: float, y: float, body: float) -> None:
        """Put player i at (x, y), at rest, facing ``body`` radians, with full stamina, effort, recovery and
        capacity (the referee's reset: ``Player::place`` and ``Player::recoverAll``)."""
        self.px[i], self.py[i], self.vx[i], self.vy[i] = float(x), float(y), 0.0, 0.0
        self.body[i] = normalize_angle(float(body))
        self.stamina[i], self.effort[i], self.recovery[i] = self.p.stamina_max, 1.0, 1.0
        self.capacity[i] = self.p.stamina_capacity

    def place_ball(self, x: float, y: float, vx: float = 0.0, vy: float = 0.0) -> None:
        """Put the ball at (x, y) with velocity (vx, vy)."""
        self.bx, self.by, self.bvx, self.bvy = float(x), float(y), float(vx), float(vy)

    # ------------------------------------------------------------------ one cycle

    def polar_noise(self, max_length: float) -> tuple[float, float]:
        """The server's noise vector: length uniform in [0, max_length], direction uniform in (-pi, pi]
        (``object.cpp``, ``MPObject::noise``; ``player.cpp``, the kick noise)."""
        u = self.uniform
        length = 0.5 * (u.next() + 1.0) * max_length
        direction = math.pi * u.next()
        return length * math.cos(direction), length * math.sin(direction)

    def kick_noise_max(self, i: int, power: float) -> float:
        """Largest kick-noise length of player i's kick of ``power`` now (``player.cpp``, ``Player::kick``):
        kick_rand * power / max_power * (pos_rate + speed_rate), where pos_rate = 0.5 + 0.25 (dir_diff / 180 +
        dist_diff / kickable_margin) and speed_rate = 0.5 + 0.5 |v_ball| / (ball_speed_max * ball_decay)."""
        p = self.p
        dx, dy = self.bx - self.px[i], self.by - self.py[i]
        dir_diff = abs(normalize_angle(math.atan2(dy, dx) - self.body[i])) / DEG
        dist_diff = max(0.0, math.hypot(dx, dy) - p.player_size - p.ball_size)
        pos_rate = 0.5 + 0.25 * (dir_diff / 180.0 + dist_diff / p.kickable_margin)
        speed_rate = 0.5 + 0.5 * math.hypot(self.bvx, self.bvy) / (p.ball_speed_max * p.ball_decay)
        return p.kick_rand * power / p.max_power * (pos_rate + speed_rate)

    def execute(self, commands: list[tuple[int, float, float]]) -> None:
        """Apply one command per player, then move everything one cycle (see the module docstring).

        Args:
            commands: ``commands[i]`` is ``(DASH, power, 0)``, ``(TURN, moment_deg, 0)``,
                ``(KICK, power, direction_deg_relative_to_body)`` or ``NO_COMMAND``. A kick when the ball is not
                kickable does nothing, as in the server.
        """
        p = self.p
        n = self.n
        if len(commands) != n:
            raise ValueError(f"expected {n} commands, got {len(commands)}")
        u = self.uniform
        noise = self.noise
        body, stamina, effort = self.body, self.stamina, self.effort
        max_power, max_moment = p.max_power, p.max_moment
        dash_rate, extra = p.dash_power_rate, p.extra_stamina
        # kicks first, from the start-of-cycle positions and bodies; accelerations add up
        bax = bay = 0.0
        acc_x = [0.0] * n
        acc_y = [0.0] * n
        turns = []
        for i in range(n):
            kind, a1, a2 = commands[i]
            if kind == DASH:
                # min(max(a1, -max_power), max_power), written out (cheaper than the calls, the same result)
                power = -max_power if a1 < -max_power else a1
                power = max_power if power > max_power else power
                # the stamina a dash needs (twice the power backwards), at most stamina + extra_stamina
                need, most = (power if power >= 0.0 else -2.0 * power), stamina[i] + extra
                cost = most if most < need else need
                left = stamina[i] - cost
                stamina[i] = left if left > 0.0 else 0.0
                power = cost if power >= 0.0 else -0.5 * cost
                acc = power * dash_rate * effort[i]
                b = body[i]
                acc_x[i] = acc * math.cos(b)
                acc_y[i] = acc * math.sin(b)
            elif kind == TURN:  # the moment clamped to [-max_moment, max_moment], as for the dash power
                moment = -max_moment if a1 < -max_moment else a1
                turns.append((i, max_moment if moment > max_moment else moment))
            elif kind == KICK:
                rate = self.kick_rate(i)
                if rate > 0.0:
                    power = min(max(a1, 0.0), max_power)
                    d = body[i] + a2 * DEG
                    acc = power * rate
                    bax += acc * math.cos(d)
                    bay += acc * math.sin(d)
                    if noise and power > 0.0 and p.kick_rand > 0.0:
                        nx, ny = self.polar_noise(self.kick_noise_max(i, power))
                        bax += nx
                        bay += ny
        for i, moment in turns:
            if noise:
                moment *= 1.0 + p.player_rand * u.next()
            speed = math.hypot(self.vx[i], self.vy[i])
            turned = body[i] + moment * DEG / (1.0 + p.inertia_moment * speed)
            body[i] = (turned + math.pi) % TWO_PI - math.pi   # normalize_angle, inline

        # move the ball
        a = math.hypot(bax, bay)
        if a > p.ball_accel_max:
            bax, bay = bax * p.ball_accel_max / a, bay * p.ball_accel_max / a
        ux, uy = self.bvx + bax, self.bvy + bay
        s = math.hypot(ux, uy)
        if s > p.ball_speed_max:
            ux, uy, s = ux * p.ball_speed_max / s, uy * p.ball_speed_max / s, p.ball_speed_max
        cos, sin, hypot, nxt, pi = math.cos, math.sin, math.hypot, u.next, math.pi
        if noise and s > 0.0:  # polar_noise(ball_rand * s), inline
            length = 0.5 * (nxt() + 1.0) * (p.ball_rand * s)
            direction = pi * nxt()
            ux += length * cos(direction)
            uy += length * sin(direction)
        self.bx += ux
        self.by += uy
        self.bvx, self.bvy = p.ball_decay * ux, p.ball_decay * uy

        # move the players
        px, py, vx, vy = self.px, self.py, self.vx, self.vy
        amax, smax, decay, prand = p.player_accel_max, p.player_speed_max, p.player_decay, p.player_rand
        for i in range(n):
            ax, ay = acc_x[i], acc_y[i]
            if ax or ay:  # (no dash: nothing to cap)
                a = hypot(ax, ay)
                if a > amax:
                    ax, ay = ax * amax / a, ay * amax / a
            ux, uy = vx[i] + ax, vy[i] + ay
            s = hypot(ux, uy)
            if s > smax:
                ux, uy, s = ux * smax / s, uy * smax / s, smax
            if noise and s > 0.0:  # polar_noise(player_rand * s), inline
                length = 0.5 * (nxt() + 1.0) * (prand * s)
                direction = pi * nxt()
                ux += length * cos(direction)
                uy += length * sin(direction)
            px[i] += ux
            py[i] += uy
            vx[i], vy[i] = decay * ux, decay * uy

        self._collide()
        self._update_stamina()
        self.cycle += 1

    def _collide(self) -> None:
        """Resolve overlaps as ``stadium.cpp``'s ``Stadium::collisions`` does.

        Up to 10 rounds while anything overlaps: every overlapping pair (ball-player at centre distance below
        ball_size + player_size, player-player below 2 player_size) proposes for each of its two objects the
        position at (sum of radii) / 2 from the pair's midpoint along their centre line, and each object moves to
        the mean of the positions proposed to it. Afterwards each object that collided in the cycle has its
        velocity multiplied by collision_factor (-0.1) once (``object.h``, ``updateCollisionVel``). A player
        that touched the ball is marked in ``ball_collision`` (its body sensor reports it: ``sense_body``'s
        ``collision`` from protocol 14 on; the keepaway framework's players infer it from their own velocity).
        """
        p = self.p
        n = self.n
        px, py = self.px, self.py
        rb, rp = p.player_size + p.ball_size, 2.0 * p.player_size
        ball_hit, hit = False, [False] * n
        touched = self.ball_collision
        touched[:] = [False] * n
        rb2, rp2 = rb * rb, rp * rp
        for _ in range(10):
            pairs = []  # (a, b, sum of radii); index n is the ball
            bx, by = self.bx, self.by
            # dx^2 + dy^2 < r^2 needs |dx| < r (also in floating point), so most pairs stop at dx
            for i in range(n):
                dx = px[i] - bx
                if -rb < dx < rb:
                    dy = py[i] - by
                    if dx * dx + dy * dy < rb2:
                        pairs.append((n, i, rb))
                        touched[i] = True
            for i, j in self._player_pairs:
                dx = px[j] - px[i]
                if -rp < dx < rp:
                    dy = py[j] - py[i]
                    if dx * dx + dy * dy < rp2:
                        pairs.append((i, j, rp))
            if not pairs:
                break
            xs, ys = [*px, self.bx], [*py, self.by]
            sum_x, sum_y, count = [0.0] * (n + 1), [0.0] * (n + 1), [0] * (n + 1)
            for a, b, r in pairs:
                mx, my = 0.5 * (xs[a] + xs[b]), 0.5 * (ys[a] + ys[b])
                dx, dy = xs[a] - mx, ys[a] - my
                d = math.hypot(dx, dy)
                if d < EPS:  # on top of each other: apart at a random angle
                    ang = math.pi * self.uniform.next()
                    dx, dy, d = math.cos(ang), math.sin(ang), 1.0
                half = 0.5 * r + EPS
                dx, dy = dx * half / d, dy * half / d
                sum_x[a] += mx + dx
                sum_y[a] += my + dy
                sum_x[b] += mx - dx
                sum_y[b] += my - dy
                count[a] += 1
                count[b] += 1
            for k in range(n):
                if count[k]:
                    px[k], py[k] = sum_x[k] / count[k], sum_y[k] / count[k]
                    hit[k] = True
            if count[n]:
                self.bx, self.by = sum_x[n] / count[n], sum_y[n] / count[n]
                ball_hit = True
        cf = p.collision_factor
        if ball_hit:
            self.bvx, self.bvy = cf * self.bvx, cf * self.bvy
        vx, vy = self.vx, self.vy
        for k in range(n):
            if hit[k]:
                vx[k], vy[k] = cf * vx[k], cf * vy[k]

    def _update_stamina(self) -> None:
        """``player.cpp``'s ``updateStamina``: recovery falls below recover_dec_thr of stamina_max and effort below
        effort_dec_thr; effort rises above effort_inc_thr; stamina regains min(stamina_inc_max * recovery,
        stamina_max - stamina), at most what is left of the player's capacity (unless stamina_capacity < 0)."""
        p = self.p
        smax = p.stamina_max
        low = p.recover_dec_thr * smax
        tired = p.effort_dec_thr * smax
        fresh = p.effort_inc_thr * smax
        limited = p.stamina_capacity >= 0.0
        stamina, effort, recovery, capacity = self.stamina, self.effort, self.recovery, self.capacity
        for i in range(self.n):
            s = stamina[i]
            if s >= fresh:  # the usual case: only effort can recover
                if effort[i] < 1.0:
                    effort[i] = min(1.0, effort[i] + p.effort_inc)
            else:
                if s <= low:
                    recovery[i] = max(p.recover_min, recovery[i] - p.recover_dec)
                if s <= tired:
                    effort[i] = max(p.effort_min, effort[i] - p.effort_dec)
            if s < smax:  # min() written out
                gain, room = p.stamina_inc_max * recovery[i], smax - s
                inc = room if room < gain else gain
                if limited:
                    inc = capacity[i] if capacity[i] < inc else inc
                    capacity[i] -= inc
                stamina[i] = s + inc
