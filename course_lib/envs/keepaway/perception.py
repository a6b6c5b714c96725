"""What each player perceives: the soccer server's visual sensor and a player's own world model.

In the soccer server a player never reads the true world. The standardized keepaway player sees the whole field
(its view angle is 360 degrees, Stone, Sutton & Kuhlmann 2005) but only every ``sense_step`` = 150 ms, that is
every 1.5 cycles of 100 ms, at a moment that does not line up with the cycles; and what it sees is quantised. The
soccer server manual gives the visual sensor model (quantisation noise model, the default):

* distance: ``d' = Quantize(exp(Quantize(ln(d + EPS), quantize_step)), 0.1)`` with ``quantize_step`` = 0.1 for
  the ball and players (an error of about +- 5% of the distance), ``Quantize(v, q) = rint(v / q) q``;
* direction: the angle relative to the player's facing direction, rounded to whole degrees;
* distance change and direction change (the relative velocity, radial and tangential):
  ``DistChng' = d' Quantize(DistChng / d, 0.02)`` and ``DirChng' = Quantize(DirChng, 0.1)`` (degrees per cycle);
  they are sent only for objects closer than ``unum_far_length`` = 20 m (``ball_vel_far_length`` for the ball);
  between 20 m and 40 m with a probability that falls linearly from 1 to 0;
* the observed player's body direction relative to the observer's, in whole degrees.

A player's world model (:class:`WorldModel`) is built from those messages the way the keepaway players' UvA
Trilearn world model builds it: after a see, each object sits where it was seen, with the velocity rebuilt from
DistChng and DirChng (or, when they were not sent, the previously estimated one), except that a ball seen within an
opponent's kicking distance, and out of the owner's, gets velocity 0, as the framework's
``WorldModel::calculateStateBall`` sets it (that opponent controls the ball: the velocity seen now says little
about where it goes next; measured with Always Hold over 1000 episodes: 3.59 -> 3.26 s, published 2.9 s); in a
cycle without a see, every
object is predicted one cycle ahead with the movement model (``p += v``, ``v *= decay``), and the ball's velocity
also gets the acceleration of the owner's own kick; a ball that hit the owner (its body sensor tells) is put at
its body with the bounced velocity, as the framework's world model does. The owner's own state (position, velocity, body direction,
effort) is exact: the body sensor reports it every cycle, and self-localisation from the field's flags uses the
far finer landmark step (0.01). Simplification: a player always knows who every seen player is (the server hides
uniform numbers beyond 20 m, and the keepaway framework then matches players to its earlier estimates).
Two rules of the framework's world model are left out, each measured over 1000 episodes per policy (issue 32):
predicting the opponent fastest to the ball 0.3 m towards it and the other opponents 0.25-0.5 m along x with the
ball (``WorldModel::updateDynamicObjectForNextCycle``; with the rule above: Always Hold 3.26 -> 3.38 s,
Hand-coded 10 m 11.08 -> 10.72 s, both farther from the published figures), and averaging a seen ball velocity
with the predicted one (``calculateStateBall``; Always Hold 3.59 -> 3.69 s).

Communication (the server's say/hear, as the keepaway player framework of Stone, Sutton & Kuhlmann uses it):
every cycle each player *says* one message of at most ``SAY_MSG_SIZE`` = 10 characters (the server's
``say_msg_size``), written with the framework's one-character-per-value code (73 characters; x on
[-53, 53) m, y on [-34, 34) m, velocities on [-2.7, 2.7) m/cycle, each value truncated to the lower edge of its
cell: steps of 1.45 m, 0.93 m and 0.074 m/cycle). The message holds, in this order while they fit:

* ``BallInfo`` (6 characters): the ball's position and velocity, when the speaker saw the ball this cycle with
  its velocity (and within 20 m) or within ``visible_distance`` = 3 m, or when its kick sends the ball out of its
  kickable area. A kick that passes the ball reports the ball as predicted after the kick (age 0); a ball that
  stays at the speaker's feet is reported at rest (age 1); otherwise the ball as the speaker's model has it (age 1);
* ``OppPos`` (4): the position of the nearest opponent seen this cycle within ``visible_distance``;
* ``OurPos`` (3): the speaker's own position after its command, if at most 7 characters are used so far.

A message said during cycle t is heard in cycle t + 1. A player hears at most ``HEAR_MAX`` = 1 message per cycle
from its teammates (the server's ``hear_max = hear_inc = hear_decay = 1``); when several teammates speak, which one
gets through is random (the order in which their messages reach the server). Every message is within
``audio_cut_dist`` = 50 m in keepaway, so distance never cuts one. The hearer uses a heard ``BallInfo``, moved
forward by its age with ball_decay, when its own ball velocity is more than 3 cycles old, or when it is older than
the message and differs from the heard one by more than 0.3 m/cycle (both only for a ball farther than 3 m), as
the framework's decoder does; a heard position of a player replaces the own estimate only when that one is older
than the heard one counts as (``OurPos``: 1 cycle, ``OppPos``: 2 cycles; the framework compares confidences that
fall with age). With see messages every 1.5 cycles the own player estimates are never that old, so in practice
only the ball information matters: it tells a receiver at once that a pass is on its way.

With ``noise`` off the environment gives every player the true world instead (no model, no delay).

The models of all the players of a game live in arrays (:class:`WorldModels`) and are brought on a cycle together,
in one call of the compiled kernels of ``perception_kernels`` (the same doubles as plain Python, bit for bit);
each :class:`WorldModel` shows one of them to the skills as a ``physics.World`` of plain lists.
"""

from __future__ import annotations

import functools
import itertools
import math
import struct
from collections.abc import Iterable, Sequence
from typing import NamedTuple

import numpy as np

from course_lib.envs.keepaway import perception_kernels as kernels
from course_lib.envs.keepaway.perception_kernels import (
    BALL_INFO_COST,
    CODE_CHARS,
    EPS,
    FIELD_X,
    FIELD_Y,
    HEAR_MAX,
    OPP_POS_COST,
    OUR_POS_COST,
    SPEED,
)
from course_lib.envs.keepaway.physics import Simulator, World
from course_lib.envs.keepaway.prediction import kernel_constants, table_arrays
from course_lib.envs.keepaway.prediction_kernels import predict_views

SENSE_STEP = 1.5          # server::sense_step = 150 ms, in cycles of 100 ms
QUANTIZE_STEP = 0.1       # server::quantize_step (ball and players)
SAY_MSG_SIZE = 10         # server::say_msg_size (characters)
# the model's other constants are perception_kernels' (the compiled model reads them there)




def quantize(value: float, step: float) -> float:
    """The soccer server's ``Quantize(v, q) = rint(v / q) * q`` (round half to even, like C's rint)."""
    return round(value / step) * step


def seen_distance(distance: float, quantize_step: float = QUANTIZE_STEP) -> float:
    """The distance a see message reports: ``Quantize(exp(Quantize(ln(d + EPS), q)), 0.1)``; d itself when q <= 0.

    Args:
        distance: the true centre distance d in metres.
        quantize_step: q, the step in log space (0.1 for the ball and players).
    """
    return kernels.quantized_distance(float(distance), float(quantize_step))


SEEN_TABLE_RANGE = (1e-3, 300.0)   # metres: centre distances that see() quantises through the step table


@functools.lru_cache(maxsize=8)
def seen_distance_steps(quantize_step: float) -> tuple[tuple[float, ...], tuple[float, ...]]:
    """:func:`seen_distance` as a step function of the squared distance dd, within ``SEEN_TABLE_RANGE``:
    ``(thresholds, distances)`` such that ``distances[bisect_right(thresholds, dd)]`` is
    ``seen_distance(sqrt(dd), quantize_step)`` for every double dd in the range, bit for bit.

    The log step index Quantize(ln(d + EPS), q) / q only grows with dd, so each threshold, the smallest double dd
    of a new step, is found by bisection over the doubles with the very formula; one bisect of a table then
    replaces a square root, a logarithm and a rounding per seen object.
    """
    q = float(quantize_step)
    if not q > 0.0:
        raise ValueError(f"quantize_step must be > 0, got {quantize_step!r}")

    def step(dd: float) -> int:
        return round(math.log(math.sqrt(dd) + EPS) / q)

    def as_int(x: float) -> int:   # the order of positive doubles is the order of their bit patterns
        return struct.unpack("<q", struct.pack("<d", x))[0]

    def as_float(b: int) -> float:
        return struct.unpack("<d", struct.pack("<q", b))[0]

    lo, hi = SEEN_TABLE_RANGE[0] ** 2, SEEN_TABLE_RANGE[1] ** 2
    first, last = step(lo), step(hi)
    thresholds = []
    for k in range(first + 1, last + 1):   # the smallest dd in [lo, hi] with step(dd) >= k
        a, b = as_int(lo), as_int(hi)
        while b - a > 1:
            m = (a + b) // 2
            if step(as_float(m)) >= k:
                b = m
            else:
                a = m
        thresholds.append(as_float(b))
    distances = [round(math.exp(k * q) / 0.1) * 0.1 for k in range(first, last + 1)]
    return (lo, *thresholds, hi), (math.nan, *distances, math.nan)


def encode_pair(x: float, y: float, half_x: float, half_y: float) -> tuple[float, float]:
    """What two values become in the framework's say-message code: x in one of ``CODE_CHARS`` cells of
    [-half_x, half_x), y of [-half_y, half_y), each decoded to its cell's lower edge (the encoder truncates), values
    outside clamped to the first or last cell (``perception_kernels.encode``)."""
    return kernels.encode(float(x), float(half_x)), kernels.encode(float(y), float(half_y))


class Message(NamedTuple):
    """One say message as its hearers decode it (``None``: that part was not sent).

    Attributes:
        sender: the speaking player's id.
        ball: ``(x, y, vx, vy, age)`` of ``BallInfo``, encoded; age in cycles at the moment of hearing.
        opponent: ``(player id, x, y)`` of ``OppPos``, encoded.
        own: ``(x, y)`` of ``OurPos``, the sender's position after its command, encoded.
    """

    sender: int
    ball: tuple[float, float, float, float, int] | None = None
    opponent: tuple[int, float, float] | None = None
    own: tuple[float, float] | None = None

    @property
    def size(self) -> int:
        """Characters the message takes in the framework's code."""
        return (BALL_INFO_COST * (self.ball is not None) + OPP_POS_COST * (self.opponent is not None)
                + OUR_POS_COST * (self.own is not None))

    @classmethod
    def from_row(cls, sender: int, row: np.ndarray) -> Message:
        """The message in a row of ``perception_kernels``' ``messages`` array."""
        ball = opponent = own = None
        if row[kernels.HAS_BALL]:
            x, y, vx, vy, age = row[kernels.HAS_BALL + 1:kernels.HAS_BALL + 6].tolist()
            ball = (x, y, vx, vy, int(age))
        if row[kernels.HAS_OPP]:
            j, x, y = row[kernels.HAS_OPP + 1:kernels.HAS_OPP + 4].tolist()
            opponent = (int(j), x, y)
        if row[kernels.HAS_OWN]:
            own = tuple(row[kernels.HAS_OWN + 1:kernels.HAS_OWN + 3].tolist())
        return cls(sender, ball, opponent, own)

    def row(self) -> np.ndarray:
        """The message as a row of ``perception_kernels``' ``messages`` array."""
        row = np.zeros(kernels.MESSAGE_SIZE)
        for start, part in ((kernels.HAS_BALL, self.ball), (kernels.HAS_OPP, self.opponent),
                            (kernels.HAS_OWN, self.own)):
            if part is not None:
                row[start], row[start + 1:start + 1 + len(part)] = 1.0, part
        return row


class WorldModels:
    """The world models of some players of one game (``owners``), kept in arrays and brought on a cycle together by
    the compiled kernels of ``perception_kernels``; :attr:`views` shows each one to the skills as a ``World``.

    Call :meth:`update` after every simulated cycle with every owner's command of that cycle: each owner says its
    message (when ``communication`` is on), each model takes in a see or predicts, and each hears its teammates'
    messages. A see message arrives every ``sense_step`` cycles, the first one at a random phase (a fraction in
    [0, 1) of a period); a see during cycle c reports the state after cycle c (the module docstring).

    Args:
        sim: the true world (each model starts from a see of it).
        n_keepers: players 0..n_keepers-1 are keepers, the others takers (who is a teammate, who an opponent).
        owners: the players whose models these are.
        phases: each owner's see phase, read one at a time as each model starts (so that a generator that draws
            them meets the simulator's random stream in the order of one model after another).
        quantize_step: log-space step of seen distances (0.1; 0 reports distances exactly).
        sense_step: cycles between see messages (1.5; 1 gives a see every cycle).
        communication: whether the owners say and hear (teammates among the owners hear each other).
        views: the :class:`WorldModel` objects to show the models in (new ones by default).
    """

    def __init__(self, sim: Simulator, n_keepers: int, owners: Sequence[int], phases: Iterable[float],
                 quantize_step: float = QUANTIZE_STEP, sense_step: float = SENSE_STEP,
                 communication: bool = False, views: list[WorldModel] | None = None) -> None:
        owners = [int(i) for i in owners]
        if not owners or any(not 0 <= i < sim.n for i in owners):
            raise ValueError(f"owners must be player ids in [0, {sim.n - 1}], got {owners}")
        if not 1 <= n_keepers <= sim.n:
            raise ValueError(f"n_keepers must be in [1, {sim.n}], got {n_keepers}")
        if sense_step < 1.0:
            raise ValueError(f"sense_step must be >= 1 cycle, got {sense_step}")
        self.sim, self.n_keepers, self.communication = sim, n_keepers, bool(communication)
        self.quantize_step, self.sense_step = float(quantize_step), float(sense_step)
        n, size = sim.n, len(owners)
        self.owners = np.array(owners, dtype=np.int64)
        mates = [[k for k in range(size) if k != m and (owners[k] < n_keepers) == (owners[m] < n_keepers)]
                 for m in range(size)]
        self.mates = np.full((size, max(1, *map(len, mates))), -1, dtype=np.int64)
        for m, row in enumerate(mates):
            self.mates[m, :len(row)] = row
        self.params = np.array([getattr(sim.p, name) for name in kernels.PARAMS[:-1]] + [2.0])
        steps = seen_distance_steps(self.quantize_step) if self.quantize_step > 0.0 else ((), ())
        self.thresholds, self.distances = np.array(steps[0], dtype=float), np.array(steps[1], dtype=float)
        self.players = np.zeros((size, 5, n))
        self.balls = np.zeros((size, 6))
        self.clocks = np.zeros((size, 3 + n), dtype=np.int64)
        self.messages = np.zeros((size, kernels.MESSAGE_SIZE))
        self.heard = np.full((size, kernels.HEAR_MAX), -1, dtype=np.int64)
        # each view's ball prediction, computed with the models (prediction_kernels; shown as WorldModel.predicted)
        self.predicted = (np.zeros((size, 3, n)), np.zeros((size, n + 6), dtype=np.int64))
        teams = [(0, n_keepers) if i < n_keepers else (n_keepers, n) for i in owners]   # each predicts its team's
        self._prediction = (n_keepers, *table_arrays(sim.p), *kernel_constants(sim.p))
        self._arrays = (self.players, self.balls, self.clocks, self.owners, self.mates, self.messages, self.heard,
                        np.array(teams, dtype=np.int64), *self.predicted)
        self._every = range(size)
        self._settings = (n_keepers, self.sense_step, self.thresholds, self.distances, self.quantize_step, self.params)
        self._dropped = sum(max(0, len(row) - kernels.HEAR_MAX) for row in mates)   # messages dropped a cycle
        self._all = self._arguments(self._arrays)   # the kernels' arguments for every model, built once
        self.views = views if views is not None else [WorldModel.__new__(WorldModel) for _ in owners]
        self.start(sim, phases)

    def start(self, sim: Simulator, phases: Iterable[float]) -> None:
        """Start every model afresh from a see of ``sim`` (at its cycle), as at construction: a new episode, the
        same players in a new simulator (``phases`` as for the constructor)."""
        if sim.n != self.players.shape[2] or sim.p != self.sim.p:
            raise ValueError(f"start needs a simulator of {self.players.shape[2]} players with the same parameters")
        self.sim = sim
        for a in (self.players, self.balls, self.messages, *self.predicted):
            a[:] = 0.0
        self.clocks[:] = sim.cycle
        self.heard[:] = -1
        # every model's first see; each phase is drawn before the random numbers of its model's see are, as
        # when the models started one after another
        n, owners = sim.n, self.owners.tolist()
        truth, phases, draw, draws = self._inputs((), ()).reshape(7, n + 1), iter(phases), sim.uniform.next, []
        for m, view in enumerate(self.views):
            view.attach(self, m)
            phase = float(next(phases))
            if not 0.0 <= phase < 1.0:
                raise ValueError(f"phase must be in [0, 1), got {phase}")
            self.balls[m, kernels.NEXT_SEE] = sim.cycle + phase * self.sense_step
            draws += [draw() for _ in range(kernels.far_draws(truth, m, owners[m], n, self.thresholds,
                                                                self.distances, self.quantize_step))]
        self._perceive([(0, 0.0, 0.0)] * len(owners), self._all, False, draws, first=True)
        self.show(self._every)

    def update(self, commands: Sequence[tuple[int, float, float]]) -> None:
        """Bring every model to the simulator's current cycle; ``commands[m]``: model m's owner's command of the
        cycle just simulated (its message is the one it said deciding it; its kick changes its predicted ball)."""
        draw = self.sim.uniform.next
        self._perceive(commands, self._all, self.communication,
                       [draw() for _ in range(self._dropped)] if self.communication else [])
        self.show(self._every)

    def said(self, m: int) -> Message:
        """What model m's owner said in the last cycle (as :meth:`update` computed it)."""
        return Message.from_row(int(self.owners[m]), self.messages[m])

    def update_one(self, m: int, command: tuple[int, float, float]) -> None:
        """Bring model m alone to the simulator's current cycle, without communication."""
        one = slice(m, m + 1)
        self._perceive([command], self._arguments(tuple(a[one] for a in self._arrays)), False, [])
        self.show((m,))

    def _inputs(self, commands: Sequence[tuple[int, float, float]], draws: list[float]) -> np.ndarray:
        """``perception_kernels.perceive``'s ``inputs``: the true world now (its ``truth`` array, flattened), then
        ``commands`` and ``draws``, in one array."""
        sim = self.sim   # every object's x, y, vx, vy, the ball last; then each player's own sensing
        return np.array([*sim.px, sim.bx, *sim.py, sim.by, *sim.vx, sim.bvx, *sim.vy, sim.bvy, *sim.body, 0.0,
                         *sim.ball_collision, 0.0, *sim.effort, 1.0, *itertools.chain.from_iterable(commands),
                         *draws], dtype=float)

    def _arguments(self, arrays: tuple) -> tuple[tuple, tuple]:
        """The arguments of ``perception_kernels.perceive`` after the cycle's own (``inputs, now, communication,
        first``) and those of ``prediction_kernels.predict_views``, for the models of ``arrays`` (``_arrays`` or a
        slice of each)."""
        players, balls, clocks, owners, mates, messages, heard, teams, spots, hits = arrays
        return ((players, balls, clocks, owners, mates, messages, heard, *self._settings),
                (players, balls, teams, *self._prediction, spots, hits))

    def _perceive(self, commands: Sequence[tuple[int, float, float]], arguments: tuple[tuple, tuple], talk: bool,
                  draws: list[float], first: bool = False) -> None:
        """:func:`perception_kernels.perceive` on the models of ``arguments`` (:meth:`_arguments`), then their ball
        prediction; ``commands[m]``: model m's owner's command. ``draws``: uniform numbers drawn for it (those for
        the messages dropped); when the sees need more, the stream's next ones are added (its order, as the kernel
        uses them) and it runs again."""
        while True:
            need = kernels.perceive(self._inputs(commands, draws), self.sim.cycle, talk, first, *arguments[0])
            if need <= len(draws):
                predict_views(*arguments[1])
                return
            draw = self.sim.uniform.next
            draws += [draw() for _ in range(need - len(draws))]

    def predict(self, arrays: tuple) -> None:
        """``prediction_kernels.predict_views`` on the models of ``arrays`` (``_arrays`` or a slice of each)."""
        predict_views(*self._arguments(arrays)[1])

    def show(self, models: Iterable[int]) -> None:
        """Copy the arrays of ``models`` into their views' lists."""
        players, balls, now, views = self.players.tolist(), self.balls.tolist(), self.sim.cycle, self.views
        spots, hits = self.predicted[0].tolist(), self.predicted[1].tolist()
        for m in models:
            view = views[m]
            view.px, view.py, view.vx, view.vy, view.body = players[m]
            view.bx, view.by, view.bvx, view.bvy, _, view.effort[view.owner] = balls[m]
            view.cycle = now
            view.predicted = spots[m], hits[m]


class WorldModel(World):
    """Player ``owner``'s estimate of the world (one of :class:`WorldModels`, whose arrays hold it), as plain lists
    for the skills: ``px, py, vx, vy, body``, the ball ``bx, by, bvx, bvy``, ``cycle``; ``seen_at``, ``last_see``,
    ``ball_vel_at`` read the model's clocks.

    Built alone (``WorldModel(owner, sim, ...)``), it is a model of its own, without communication: call
    :meth:`update` after every simulated cycle with the owner's command of it; :meth:`say` and :meth:`hear` give
    and take one message by hand.

    Args:
        owner: the player whose model this is.
        sim: the true world (the model starts from a see of it).
        n_keepers: players 0..n_keepers-1 are keepers, the others takers (who is a teammate, who an opponent).
        quantize_step: log-space step of seen distances (0.1; 0 reports distances exactly).
        sense_step: cycles between see messages (1.5; 1 gives a see every cycle).
        phase: where in its first period the first see falls, as a fraction in [0, 1).
    """

    def __init__(self, owner: int, sim: Simulator, n_keepers: int, quantize_step: float = QUANTIZE_STEP,
                 sense_step: float = SENSE_STEP, phase: float = 0.0) -> None:
        WorldModels(sim, n_keepers, [owner], [phase], quantize_step, sense_step, views=[self])

    def attach(self, models: WorldModels, m: int) -> None:
        """Make this the view of model m of ``models``."""
        World.__init__(self, models.sim.n, models.sim.p)
        self.models, self.index, self.owner, self.sim = models, m, int(models.owners[m]), models.sim

    @property
    def seen_at(self) -> list[int]:
        """The cycle of each player's latest position information."""
        return self.models.clocks[self.index, kernels.SEEN_AT:].tolist()

    @property
    def last_see(self) -> int:
        """The cycle of the latest see message."""
        return int(self.models.clocks[self.index, kernels.LAST_SEE])

    @property
    def ball_vel_at(self) -> int:
        """The cycle of the latest ball velocity information."""
        return int(self.models.clocks[self.index, kernels.BALL_VEL_AT])

    def update(self, command: tuple[int, float, float]) -> None:
        """Bring this model alone to the simulator's current cycle: a see if one arrives now, else a prediction with
        the owner's ``command`` (its kick changes the predicted ball)."""
        self.models.update_one(self.index, command)

    def say(self, command: tuple[int, float, float]) -> Message:
        """The message the owner says this cycle, deciding ``command`` from this model (module docstring)."""
        models, row = self.models, np.zeros(kernels.MESSAGE_SIZE)
        kernels.say(models.players, models.balls, models.clocks, self.index, self.owner, self.n, models.n_keepers,
                    np.array(command, dtype=float), models.params, row)
        return Message.from_row(self.owner, row)

    def hear(self, message: Message) -> None:
        """Take in a teammate's message said during the previous cycle (call after :meth:`update`)."""
        models = self.models
        kernels.hear(models.players, models.balls, models.clocks, self.index, self.owner, message.sender,
                     message.row(), models.params)
        models.predict(tuple(a[self.index:self.index + 1] for a in models._arrays))
        models.show((self.index,))


__all__ = ["BALL_INFO_COST", "CODE_CHARS", "EPS", "FIELD_X", "FIELD_Y", "HEAR_MAX", "OPP_POS_COST", "OUR_POS_COST",
           "QUANTIZE_STEP", "SAY_MSG_SIZE", "SEEN_TABLE_RANGE", "SENSE_STEP", "SPEED", "Message", "WorldModel",
           "WorldModels", "encode_pair", "quantize", "seen_distance", "seen_distance_steps"]
