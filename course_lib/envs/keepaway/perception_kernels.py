"""The players' world models as compiled kernels: see, predict, say and hear, for every player of a game at once.

``perception`` explains the model (what a see message reports, how a cycle without one is predicted, what the
players say and when a heard message wins); this module is its arithmetic, compiled with numba. ``cache=True``: the
first use on a machine compiles the keepaway kernels, about 6 CPU seconds, and later processes load the machine code
from numba's cache (about 0.3 s). ``error_model="numpy"``: no test for a division by zero, which none of the
divisors here can be. Each kernel performs the same floating-point operations in the same order as the plain-Python
model it replaced (``float_kernels``: ``math.hypot`` is CPython's own algorithm, ``x ** 2`` libm's pow; ``round``
rounds half to even; the libm functions are the same), so that trajectories stay identical bit for bit
(``tests/test_keepaway_trajectories``).

The state of M world models lives in arrays (``perception.WorldModels`` owns them):

| array | shape | contents |
|---|---|---|
| ``players`` | (M, 5, N) float | each model's estimate of every player: rows ``PX, PY, VX, VY, BODY`` |
| ``balls`` | (M, 6) float | ``BX, BY, BVX, BVY`` the ball's estimate, ``NEXT_SEE`` the see clock, ``EFFORT`` the owner's |
| ``clocks`` | (M, 3 + N) int | ``CYCLE``, ``LAST_SEE``, ``BALL_VEL_AT``, then ``SEEN_AT + j``: cycle of player j's last position |
| ``truth`` | (7, N + 1) float | the true world now: rows ``PX, PY, VX, VY`` of the players and the ball (column N), ``BODY``, ``HIT`` (1 if the ball hit the player), ``EFFORT`` |
| ``messages`` | (M, 13) float | what each model's owner said this cycle: ``HAS_BALL``, ball x, y, vx, vy, age, ``HAS_OPP``, player, x, y, ``HAS_OWN``, x, y |

``params`` is :data:`PARAMS`' values in order: the server parameters, and ``two`` = 2.0, the exponent of
``float_kernels.square``. A kernel that needs uniform numbers takes them in ``draws`` with the
index ``d`` of the next unused one, and returns the new index: random numbers stay with the simulator's stream.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from course_lib.envs.keepaway.float_kernels import hypot, normalize_angle, square

PX, PY, VX, VY, BODY, HIT, EFFORT = 0, 1, 2, 3, 4, 5, 6     # rows of players (0-4) and truth (0-6)
BX, BY, BVX, BVY, NEXT_SEE = 0, 1, 2, 3, 4                   # columns of balls (and EFFORT = 5, below)
BALL_EFFORT = 5
CYCLE, LAST_SEE, BALL_VEL_AT, SEEN_AT = 0, 1, 2, 3           # columns of clocks
HAS_BALL, HAS_OPP, HAS_OWN = 0, 6, 10                        # columns of messages (each part's values follow)
MESSAGE_SIZE = 13
PARAMS = ("kickable_area", "ball_decay", "player_decay", "max_power", "kick_power_rate", "dash_power_rate",
          "player_size", "ball_size", "kickable_margin", "collision_factor", "two")
KA, BALL_DECAY, PLAYER_DECAY, MAX_POWER, KICK_POWER_RATE, DASH_POWER_RATE, PLAYER_SIZE, BALL_SIZE, \
    KICKABLE_MARGIN, COLLISION_FACTOR = range(len(PARAMS) - 1)   # and "two" last, float_kernels.square's

# the perception constants (``perception``'s docstring gives the model; it re-exports them)
DASH, KICK = 1.0, 3.0     # physics.DASH and physics.KICK, as a command's first value
DEG = math.pi / 180.0
EPS = 1e-10               # the server's EPS inside the logarithm
DIST_CHG_STEP = 0.02      # relative step of the distance change
DIR_CHG_STEP = 0.1        # degrees per cycle, step of the direction change
VEL_FAR, VEL_TOO_FAR = 20.0, 40.0   # unum_far_length / ball_vel_far_length and the "too far" lengths (m)
VISIBLE_DISTANCE = 3.0    # server::visible_distance (m)
HEAR_MAX = 1              # messages a player hears from its teammates per cycle (hear_max / hear_decay)
CODE_CHARS = 73           # characters of the framework's say-message code
FIELD_X, FIELD_Y, SPEED = 53.0, 34.0, 2.7   # the code's ranges: x in [-53, 53), y in [-34, 34), velocities
BALL_INFO_COST, OPP_POS_COST, OUR_POS_COST = 6, 4, 3   # characters of each message part
OWN_POS_ROOM = 7          # OurPos is added only while at most this many characters are used
HEARD_BALL_STALE = 3      # cycles after which the own ball velocity gives way to a heard one
HEARD_BALL_VEL_DIFF = 0.3  # m/cycle: a heard ball velocity this different from the own one replaces it
HEARD_BALL_NEAR = 3.0     # m: a ball this close is left to the own sight
OUR_POS_AGE, OPP_POS_AGE = 1, 2   # how old a heard OurPos / OppPos counts as (cycles)


@njit(cache=True, error_model="numpy")
def quantized_distance(d: float, q: float) -> float:
    """The distance a see message reports for centre distance d: Quantize(exp(Quantize(ln(d + EPS), q)), 0.1) with
    Quantize(v, s) = rint(v / s) s; d itself when q <= 0 or d <= 0."""
    if q <= 0.0 or d <= 0.0:
        return d
    return round(math.exp(round(math.log(d + EPS) / q) * q) / 0.1) * 0.1


@njit(cache=True, error_model="numpy")
def seen_distance(dd: float, thresholds: np.ndarray, distances: np.ndarray, q: float) -> float:
    """:func:`quantized_distance` of the squared distance dd: read from ``perception.seen_distance_steps``' table
    (``thresholds``, ``distances``) inside its range, computed outside it; sqrt(dd) when q <= 0."""
    if q <= 0.0:
        return math.sqrt(dd)
    dist = distances[np.searchsorted(thresholds, dd, side="right")]
    if dist != dist:   # NaN: outside the table's range
        dist = quantized_distance(math.sqrt(dd), q)
    return dist


@njit(cache=True, error_model="numpy")
def encode(x: float, half: float) -> float:
    """The framework's say-message code of one value: the lower edge of its cell, i = trunc((x + half) / cell) with
    cell = 2 half / CODE_CHARS, clamped to [0, CODE_CHARS - 1]: -half + i cell."""
    cell = 2.0 * half / CODE_CHARS
    i = int((x + half) / cell)
    i = 0 if i < 0 else (CODE_CHARS - 1 if i > CODE_CHARS - 1 else i)
    return -half + i * cell


@njit(cache=True, error_model="numpy")
def kick_rate(players, balls, m: int, i: int, params) -> float:
    """Acceleration per unit of kick power of player i in model m (0 when the ball is not kickable there):
    kick_power_rate (1 - 0.25 dir_diff / 180 - 0.25 dist_diff / kickable_margin) (``physics.World.kick_rate``)."""
    dx, dy = balls[m, BX] - players[m, PX, i], balls[m, BY] - players[m, PY, i]
    dist = hypot(dx, dy)
    if dist > params[KA]:
        return 0.0
    dir_diff = abs(normalize_angle(math.atan2(dy, dx) - players[m, BODY, i])) / DEG
    dist_diff = max(0.0, dist - params[PLAYER_SIZE] - params[BALL_SIZE])
    return params[KICK_POWER_RATE] * (1.0 - 0.25 * dir_diff / 180.0 - 0.25 * dist_diff / params[KICKABLE_MARGIN])


@njit(cache=True, error_model="numpy")
def ball_after(players, balls, m: int, i: int, command, params):
    """Model m's ball one cycle on, noise-free, with the acceleration of owner i's kick (power times kick rate along
    body + direction): b' = b + v + a, v' = ball_decay (v + a); and whether the kick reached the ball."""
    vx, vy = balls[m, BVX], balls[m, BVY]
    kicked = False
    if command[0] == KICK:
        rate = kick_rate(players, balls, m, i, params)
        if rate > 0.0:
            kicked = True
            power = min(max(command[1], 0.0), params[MAX_POWER])
            d = players[m, BODY, i] + command[2] * DEG
            vx += power * rate * math.cos(d)
            vy += power * rate * math.sin(d)
    return balls[m, BX] + vx, balls[m, BY] + vy, vx * params[BALL_DECAY], vy * params[BALL_DECAY], kicked


@njit(cache=True, error_model="numpy")
def opponents_of(i: int, n_keepers: int, n: int) -> tuple[int, int]:
    """The range [start, stop) of player i's opponents: the takers for a keeper, the keepers for a taker."""
    return (n_keepers, n) if i < n_keepers else (0, n_keepers)


@njit(cache=True, error_model="numpy")
def surely_near(q: float) -> float:
    """A squared distance dd up to which every seen distance is at most VEL_FAR: Quantize(ln(d + EPS), q) is at
    most q / 2 above ln(d + EPS) and the rounding to 0.1 adds at most 0.05, so the seen distance is at most
    (d + EPS) exp(q / 2) + 0.05 (d itself when q <= 0); 1% below that bound, far beyond the rounding errors."""
    reach = (VEL_FAR - 0.05) * math.exp(-0.5 * q) - EPS if q > 0.0 else VEL_FAR
    return 0.99 * max(reach, 0.0) ** 2


@njit(cache=True, error_model="numpy")
def far_draws(truth, m: int, i: int, n: int, thresholds, distances, q: float) -> int:
    """How many uniform numbers a see of model m (owner i) needs: one per object seen between VEL_FAR and
    VEL_TOO_FAR (whether its distance and direction change are sent is random there). An object whose squared
    distance is at most :func:`surely_near` is seen within VEL_FAR without quantising its distance."""
    count = 0
    near = surely_near(q)
    for j in range(n + 1):
        if j != i:
            dx, dy = truth[PX, j] - truth[PX, i], truth[PY, j] - truth[PY, i]
            dd = dx * dx + dy * dy
            if dd > near:
                dist = seen_distance(dd, thresholds, distances, q)
                if VEL_FAR < dist < VEL_TOO_FAR:
                    count += 1
    return count


@njit(cache=True, error_model="numpy")
def see(truth, players, balls, clocks, m: int, i: int, n: int, n_keepers: int, now: int, thresholds, distances,
        q: float, params, draws, d: int) -> int:
    """Model m (owner i) takes in a see message of the true world: each object at the seen distance and whole-degree
    direction, a' = face + Quantize(normalize(atan2 - face), 1 degree); its velocity rebuilt from the quantised
    distance change dist Quantize(v_rel . r / |r|^2, 0.02) and direction change Quantize(v_rel x r / |r|^2, 0.1
    degree) when they are sent; a ball seen within an opponent's reach (out of the owner's) gets velocity 0.
    ``now`` is the true world's cycle; uses a uniform number per object seen between VEL_FAR and VEL_TOO_FAR."""
    ox, oy, ovx, ovy, face = truth[PX, i], truth[PY, i], truth[VX, i], truth[VY, i], truth[BODY, i]
    x = y = wvx = wvy = 0.0
    has_vel = True
    far_span = VEL_TOO_FAR - VEL_FAR
    for j in range(n + 1):   # the other players, then the ball (column n)
        if j == i:
            continue
        dx, dy = truth[PX, j] - ox, truth[PY, j] - oy
        dd = dx * dx + dy * dy
        has_vel = True
        if dd < 1e-18:   # on top of the owner: nothing to quantise
            x, y, wvx, wvy = truth[PX, j], truth[PY, j], truth[VX, j], truth[VY, j]
        else:
            dist = seen_distance(dd, thresholds, distances, q)
            a = face + round(normalize_angle(math.atan2(dy, dx) - face) / DEG) * DEG   # whole degrees
            c, s = math.cos(a), math.sin(a)
            x, y = ox + dist * c, oy + dist * s
            if dist > VEL_FAR and (dist >= VEL_TOO_FAR or 0.5 * (draws[d] + 1.0) < (dist - VEL_FAR) / far_span):
                has_vel = False   # too far for the distance and direction change to be sent
            else:
                rvx, rvy = truth[VX, j] - ovx, truth[VY, j] - ovy
                dist_chg = dist * round((rvx * dx + rvy * dy) / (dd * DIST_CHG_STEP)) * DIST_CHG_STEP
                dir_chg = (rvy * dx - rvx * dy) / dd / DEG
                dir_chg = round(dir_chg / DIR_CHG_STEP) * DIR_CHG_STEP * DEG if dir_chg != 0.0 else 0.0
                # relative velocity = DistChng along the seen direction + DirChng (rad/cycle) x distance across
                wvx = ovx + dist_chg * c - dir_chg * dist * s
                wvy = ovy + dist_chg * s + dir_chg * dist * c
            if VEL_FAR < dist < VEL_TOO_FAR:
                d += 1
        if j < n:
            players[m, PX, j] = x
            players[m, PY, j] = y
            if has_vel:
                players[m, VX, j] = wvx
                players[m, VY, j] = wvy
            players[m, BODY, j] = face + round(normalize_angle(truth[BODY, j] - face) / DEG) * DEG
            clocks[m, SEEN_AT + j] = now
    if has_vel:
        balls[m, BVX], balls[m, BVY] = wvx, wvy
        clocks[m, BALL_VEL_AT] = now
    # a ball seen within an opponent's kicking reach (and out of the owner's) is given velocity 0: that opponent
    # controls it (the framework's calculateStateBall)
    ka2 = params[KA] * params[KA]
    if square(x - ox, params) + square(y - oy, params) > ka2:
        start, stop = opponents_of(i, n_keepers, n)
        for j in range(start, stop):
            if square(players[m, PX, j] - x, params) + square(players[m, PY, j] - y, params) < ka2:
                balls[m, BVX] = balls[m, BVY] = 0.0
                break
    balls[m, BX], balls[m, BY] = x, y
    clocks[m, LAST_SEE] = now
    return d


@njit(cache=True, error_model="numpy")
def predict(truth, players, balls, m: int, i: int, n: int, n_keepers: int, command, params) -> None:
    """Model m (owner i) without a see: the ball moves on with the owner's kick (:func:`ball_after`) and stops
    when it comes within reach of the opponent nearest it; a ball that hit the owner lies at its body,
    at ball_size + player_size on its side before the cycle, with velocity times collision_factor; every other
    player moves on, p += v, v *= player_decay (``perception.WorldModel.predict``)."""
    before_x, before_y = balls[m, BX], balls[m, BY]
    bx, by, bvx, bvy, own_kick = ball_after(players, balls, m, i, command, params)
    start, stop = opponents_of(i, n_keepers, n)
    if not own_kick and stop > start:
        # the opponent nearest the ball before the cycle (the first nearest); the ball stops within its reach
        j, best = -1, math.inf
        for o in range(start, stop):
            d2 = square(players[m, PX, o] - before_x, params) + square(players[m, PY, o] - before_y, params)
            if j < 0 or d2 < best:
                j, best = o, d2
        if hypot(bx - players[m, PX, j], by - players[m, PY, j]) < params[KA]:
            bvx = bvy = 0.0
    if truth[HIT, i] != 0.0:   # the ball hit the owner: it lies at the body, bounced back by collision_factor
        ox, oy = truth[PX, i], truth[PY, i]
        dx, dy = before_x - ox, before_y - oy
        dist = hypot(dx, dy)
        if dist > 0.0:
            r = params[BALL_SIZE] + params[PLAYER_SIZE]
            cf = params[COLLISION_FACTOR]
            bx, by = ox + dx * r / dist, oy + dy * r / dist
            bvx, bvy = cf * bvx, cf * bvy
    balls[m, BX], balls[m, BY], balls[m, BVX], balls[m, BVY] = bx, by, bvx, bvy
    decay = params[PLAYER_DECAY]
    for j in range(n):
        if j != i:
            players[m, PX, j] += players[m, VX, j]
            players[m, PY, j] += players[m, VY, j]
            players[m, VX, j] *= decay
            players[m, VY, j] *= decay


@njit(cache=True, error_model="numpy")
def advance_clock(balls, m: int, now: int, sense_step: float) -> bool:
    """Whether a see message of model m falls within cycle ``now``; moves its see clock past it (by sense_step)."""
    seen = False
    while balls[m, NEXT_SEE] < now + 1:
        balls[m, NEXT_SEE] += sense_step
        seen = True
    return seen


@njit(cache=True, error_model="numpy")
def update(truth, players, balls, clocks, m: int, i: int, n: int, n_keepers: int, now: int, sense_step: float,
           thresholds, distances, q: float, command, params, draws, d: int, first: bool = False) -> int:
    """Bring model m (owner i) to cycle ``now``: a see when one falls within the cycle (or when it is the model's
    ``first``), else a prediction with the owner's ``command``; then the owner's own state is copied exactly (its
    body sensor). Returns the index of the next unused uniform number."""
    if first:
        d = see(truth, players, balls, clocks, m, i, n, n_keepers, now, thresholds, distances, q, params, draws, d)
        advance_clock(balls, m, now, sense_step)
    elif advance_clock(balls, m, now, sense_step):
        d = see(truth, players, balls, clocks, m, i, n, n_keepers, now, thresholds, distances, q, params, draws, d)
    else:
        predict(truth, players, balls, m, i, n, n_keepers, command, params)
    copy_owner(truth, players, balls, m, i)
    clocks[m, CYCLE] = now
    return d


@njit(cache=True, error_model="numpy")
def copy_owner(truth, players, balls, m: int, i: int) -> None:
    """The owner's own position, velocity, body direction and effort, exact (its body sensor)."""
    for row in (PX, PY, VX, VY, BODY):
        players[m, row, i] = truth[row, i]
    balls[m, BALL_EFFORT] = truth[EFFORT, i]


@njit(cache=True, error_model="numpy")
def say(players, balls, clocks, m: int, i: int, n: int, n_keepers: int, command, params, message) -> None:
    """What owner i of model m says deciding ``command``, into ``message`` (``perception``'s rules): BallInfo
    (the ball as predicted after a pass, at rest at the owner's feet, or as modelled), OppPos (the nearest
    opponent seen within VISIBLE_DISTANCE) and OurPos (where the owner's dash takes it) while they fit."""
    now = clocks[m, CYCLE]
    ka = params[KA]
    ox, oy = players[m, PX, i], players[m, PY, i]
    nx, ny = ox + players[m, VX, i], oy + players[m, VY, i]
    if command[0] == DASH:
        power = min(max(command[1], -params[MAX_POWER]), params[MAX_POWER])
        acc = power * params[DASH_POWER_RATE] * balls[m, BALL_EFFORT]
        nx += acc * math.cos(players[m, BODY, i])
        ny += acc * math.sin(players[m, BODY, i])
    seen_now = clocks[m, LAST_SEE] == now
    ball_d = hypot(balls[m, BX] - ox, balls[m, BY] - oy)
    message[:] = 0.0
    near = ball_d <= ka
    leaves = 0.0
    ax = ay = avx = avy = 0.0
    if near:
        ax, ay, avx, avy, _ = ball_after(players, balls, m, i, command, params)
        leaves = hypot(ax - nx, ay - ny)   # ball-to-owner distance after the command
    if (seen_now and ((clocks[m, BALL_VEL_AT] == now and ball_d < VEL_FAR) or ball_d < VISIBLE_DISTANCE)) \
            or leaves > ka:
        bx, by, bvx, bvy, age = balls[m, BX], balls[m, BY], balls[m, BVX], balls[m, BVY], 1.0
        if near and command[0] == KICK and leaves > ka + 0.2:   # a pass: the ball as it leaves, heard next cycle
            bx, by, bvx, bvy, age = ax, ay, avx, avy, 0.0
        elif near:                                              # the ball stays at the owner's feet
            bvx = bvy = 0.0
        message[HAS_BALL] = 1.0
        message[HAS_BALL + 1], message[HAS_BALL + 2] = encode(bx, FIELD_X), encode(by, FIELD_Y)
        message[HAS_BALL + 3], message[HAS_BALL + 4] = encode(bvx, SPEED), encode(bvy, SPEED)
        message[HAS_BALL + 5] = age
    if seen_now:
        best, best_d = -1, VISIBLE_DISTANCE
        start, stop = opponents_of(i, n_keepers, n)
        for j in range(start, stop):
            dist = hypot(players[m, PX, j] - ox, players[m, PY, j] - oy)
            if dist < best_d:
                best, best_d = j, dist
        if best >= 0:
            message[HAS_OPP], message[HAS_OPP + 1] = 1.0, best
            message[HAS_OPP + 2] = encode(players[m, PX, best], FIELD_X)
            message[HAS_OPP + 3] = encode(players[m, PY, best], FIELD_Y)
    used = BALL_INFO_COST * (message[HAS_BALL] != 0.0) + OPP_POS_COST * (message[HAS_OPP] != 0.0)
    if used <= OWN_POS_ROOM:
        message[HAS_OWN], message[HAS_OWN + 1], message[HAS_OWN + 2] = 1.0, encode(nx, FIELD_X), encode(ny, FIELD_Y)


@njit(cache=True, error_model="numpy")
def hear(players, balls, clocks, m: int, i: int, sender: int, message, params) -> None:
    """Model m (owner i) takes in teammate ``sender``'s message of the previous cycle: a heard ball, moved on by
    its age (p += v, v *= ball_decay), replaces a farther-than-HEARD_BALL_NEAR own ball whose velocity is stale or
    older and more than HEARD_BALL_VEL_DIFF off; heard positions replace only older own estimates."""
    now = clocks[m, CYCLE]
    if message[HAS_BALL] != 0.0 and \
            hypot(balls[m, BX] - players[m, PX, i], balls[m, BY] - players[m, PY, i]) > HEARD_BALL_NEAR:
        x, y, vx, vy = message[HAS_BALL + 1], message[HAS_BALL + 2], message[HAS_BALL + 3], message[HAS_BALL + 4]
        age = int(message[HAS_BALL + 5])
        decay = params[BALL_DECAY]
        for _ in range(age):
            x, y, vx, vy = x + vx, y + vy, vx * decay, vy * decay
        vel_at = clocks[m, BALL_VEL_AT]
        if vel_at < now - HEARD_BALL_STALE or (
                vel_at < now - age and hypot(vx - balls[m, BVX], vy - balls[m, BVY]) > HEARD_BALL_VEL_DIFF):
            balls[m, BX], balls[m, BY], balls[m, BVX], balls[m, BVY] = x, y, vx, vy
    if message[HAS_OPP] != 0.0:
        j = int(message[HAS_OPP + 1])
        if now - clocks[m, SEEN_AT + j] > OPP_POS_AGE:
            players[m, PX, j], players[m, PY, j] = message[HAS_OPP + 2], message[HAS_OPP + 3]
            clocks[m, SEEN_AT + j] = now - OPP_POS_AGE
    if message[HAS_OWN] != 0.0 and now - clocks[m, SEEN_AT + sender] > OUR_POS_AGE:
        players[m, PX, sender], players[m, PY, sender] = message[HAS_OWN + 1], message[HAS_OWN + 2]
        clocks[m, SEEN_AT + sender] = now - OUR_POS_AGE


@njit(cache=True, error_model="numpy")
def mate_count(row) -> int:
    """How many teammates a row of ``mates`` names (their model indices first, then -1)."""
    count = 0
    while count < row.size and row[count] >= 0:
        count += 1
    return count


@njit(cache=True, error_model="numpy")
def perceive(inputs, now: int, communication: bool, first: bool, players, balls, clocks, owners, mates, messages,
             heard, n_keepers: int, sense_step: float, thresholds, distances, q: float, params) -> int:
    """One cycle of every model: each owner says its message (deciding ``commands[m]``, before the cycle), each
    model is brought to cycle ``now`` (:func:`update`; ``first``: each takes in its first see), then each hears
    up to HEAR_MAX of its teammates' messages (``mates[m]``: their model indices, -1 padded), a random one dropped
    while there are more; ``heard[m]`` records the senders heard (-1: none).

    ``inputs`` holds, one after another (one array, built in one call): ``truth`` (7, N + 1) row by row, the M
    owners' ``commands`` (M, 3), and ``draws``, the uniform numbers drawn for the cycle.

    Returns how many uniform numbers the cycle uses: one per object that a see finds between VEL_FAR and
    VEL_TOO_FAR (:func:`far_draws`), in model order, then one per message dropped. When ``draws`` holds fewer,
    nothing is changed: call again with as many.
    """
    n, size = players.shape[2], owners.size
    truth = inputs[:7 * (n + 1)].reshape((7, n + 1))
    commands = inputs[7 * (n + 1):7 * (n + 1) + 3 * size].reshape((size, 3))
    draws = inputs[7 * (n + 1) + 3 * size:]
    need = 0
    for m in range(owners.size):
        if first or balls[m, NEXT_SEE] < now + 1:
            need += far_draws(truth, m, owners[m], n, thresholds, distances, q)
        if communication:
            need += max(0, mate_count(mates[m]) - HEAR_MAX)
    if need > draws.size:
        return need
    if communication:
        for m in range(owners.size):
            say(players, balls, clocks, m, owners[m], n, n_keepers, commands[m], params, messages[m])
    d = 0
    for m in range(owners.size):
        d = update(truth, players, balls, clocks, m, owners[m], n, n_keepers, now, sense_step, thresholds, distances,
                   q, commands[m], params, draws, d, first)
    if not communication:
        return need
    heard[:] = -1
    for m in range(owners.size):
        count = mate_count(mates[m])
        alive = (1 << count) - 1   # bit k: teammate mates[m, k]'s message gets through
        while count > HEAR_MAX:    # which messages reach the hearer is random: drop the idx-th still in
            idx = min(int(0.5 * (draws[d] + 1.0) * count), count - 1)
            d += 1
            for k in range(mates.shape[1]):
                if alive >> k & 1:
                    if idx == 0:
                        alive ^= 1 << k
                        break
                    idx -= 1
            count -= 1
        slot = 0
        for k in range(mates.shape[1]):
            if alive >> k & 1:
                sender = mates[m, k]
                hear(players, balls, clocks, m, owners[m], owners[sender], messages[sender], params)
                heard[m, slot] = owners[sender]
                slot += 1
    return need
