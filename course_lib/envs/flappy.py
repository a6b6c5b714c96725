"""Flappy Bird, the game of the Flappy Bird thesis, as a fast configurable environment: ``course/FlappyBird-v0``.

The thesis ("Deep Q-Learning Algorithm: An Experimental Investigation of the Impact of Environmental
Configurations on Learning Complexity and Performance in a 2D Video Game", UCLouvain, 2024) trained DQN on its own
fork of Gabriel Nogueira's ``flappy-bird-gym``, itself adapted from Sourabh Verma's ``FlapPyBird``. This module
writes the same game logic anew, frame for frame, with every constant a constructor argument.

Two things make it fast. The pipes do not depend on the bird: where every pipe is at every frame, which pipe
scores and which one the bird can hit are computed once per set of constants (:class:`PipeSchedule`), so a step
only moves the bird and looks the pipes up. And a game's random numbers (its gap heights and, with ``jump_k``,
one flap-force draw per frame) are drawn in one go at ``reset``, so :class:`FlappyVectorEnv` can step many games
with numpy and still reproduce, bit for bit, the single games with the same seeds.

One frame (``step``), in the order of the original game:

1. flap: an action ``i > 0`` sets the vertical velocity to ``-J_i (1 + k x)`` with
   ``J_i = J0 i / (n_actions - 1)`` (thesis eq. 5.1), ``x ~ U(-1, 1)`` (eq. 6.1), if the bird is below
   ``flap_min_y``;
2. score: +1 for a pipe whose middle ``m`` has ``m <= bird middle < m + 4``;
3. gravity ``v <- v + g`` unless the bird flapped or ``v >= max_fall_speed``; then
   ``y <- y + min(v, ground_y - y - bird_height)``;
4. pipes move by ``-pipe_speed``; a new pipe appears at ``x = W + 10`` when the oldest pipe's ``x`` is in
   ``(0, 5)``; a pipe is dropped once ``x < -pipe_width``;
5. crash (``terminated``): ``y + bird_height >= ground_y - 1``, ``y < 0`` (the thesis' ceiling), or the bird's box
   overlapping a pipe's box. Passing the ``max_pipes``-th pipe is a time limit (``truncated``).

With the default constants the ``max_pipes = 20``-th pipe is passed in frame 1517, the thesis' cap.
"""

from __future__ import annotations

import functools
import operator
import os
import sys
from dataclasses import dataclass
from typing import Any, ClassVar

import gymnasium as gym
import numpy as np
from gymnasium import spaces
from gymnasium.utils.seeding import np_random as seeded_generator
from gymnasium.vector import AutoresetMode, VectorEnv

FEATURES = (
    "player_x",
    "player_y",
    "upper_pipe_y",
    "lower_pipe_y",
    "pipe_center_y",
    "pipe_center_x",
    "v_dist",
    "h_dist",
    "player_vel_y",
)


@dataclass(frozen=True)
class FlappyParams:
    """The game's constants and the thesis' configurations; every field is an argument of :class:`FlappyBirdEnv`
    and :class:`FlappyVectorEnv`. Lengths in pixels, speeds in pixels per frame, ``y`` pointing down.

    Sources: [G] the game (``FlapPyBird`` / ``flappy-bird-gym``, as the thesis' fork keeps them); [T1] the
    thesis, Table 1 / Table 2 and chapters 3-6; [F] the thesis' fork of the game.

    =======================  ==========  ======================================================================
    argument                 default     meaning [source]
    =======================  ==========  ======================================================================
    ``pipes``                "random"    "random": gap heights drawn every game; "fixed": the same sequence every
                                         game, drawn once from ``pipe_seed`` (chapter 4) [T1]
    ``pipe_seed``            0           seed of the fixed gap sequence (the fork used a hand-written list) [F]
    ``n_actions``            2           action 0 idles, action i flaps with ``flap_force * i / (n - 1)``
                                         (eq. 5.1; the thesis tries 2, 3, 4, 8, 16 with force 9) [T1]
    ``jump_k``               0.0         flap force times ``1 + k x``, ``x ~ U(-1, 1)`` (eq. 6.1; k in 0..2.5)
                                         [T1]
    ``flap_force``           5.0         J0: 5 is the thesis' "easy" game (chapters 4, 6), 9 the original [T1]
    ``gravity``              2.0         downward acceleration per frame, as the thesis' fork applies it [F]:
                                         Table 2 and the original game say 1, but the fork adds
                                         ``PLAYER_ACC_Y + (1 + GRAVITY_VARIANCE x)`` = 1 + 1 every frame.
                                         ``gravity=1.0`` is the original game; DQN at the thesis' settings
                                         learns it far more slowly (see the lesson)
    ``max_fall_speed``       10.0        gravity acts only while the velocity is below it [G]
    ``start_velocity``       -9.0        the bird's vertical velocity at the start [G]
    ``flap_min_y``           -48.0       a flap is ignored unless ``y > flap_min_y`` (= -2 bird heights) [G]
    ``ceiling_crash``        True        ``y < 0`` ends the game, as in the thesis' fork [F]
    ``reward_alive``         0.1         reward of a frame survived (chapter 3.1.1) [T1]
    ``reward_pipe``          1.0         added in the frame a pipe is passed [T1]
    ``reward_crash``         -1.0        the whole reward of the crash frame [T1]
    ``max_pipes``            20          the game is truncated when this many pipes are passed (1517 frames)
                                         [T1]
    ``screen_width``         288         W [G]
    ``screen_height``        512         H [G]
    ``ground_fraction``      0.79        the ground's top is at ``ground_y = 0.79 H = 404.48`` [G]
    ``bird_width``           34          [G]
    ``bird_height``          24          [G]
    ``bird_x_fraction``      0.2         the bird stays at ``x = int(0.2 W) = 57``; it starts at
                                         ``y = int((H - bird_height) / 2) = 244`` [G]
    ``pipe_width``           52          [G]
    ``pipe_height``          320         [G]
    ``pipe_gap``             100         height of the gap between the upper and the lower pipe [G]
    ``pipe_speed``           4.0         pipes move left by this much every frame [G]
    ``first_pipe_x``         200.0       the first pipe starts at ``x = W + 200`` (the fork starts one pipe,
                                         not two) [F]
    ``spawn_x``              10.0        new pipes appear at ``x = W + 10`` [G]
    ``spawn_window``         5.0         ... when the oldest pipe's ``x`` lies in ``(0, spawn_window)`` [G]
    ``gap_low_fraction``     0.2         gap top = ``offset + int(0.2 ground_y)``, offset uniform in
    ``gap_range_fraction``   0.6         ``[0, int(0.6 ground_y - pipe_gap))`` = ``[0, 142)`` [G]
    ``score_window``         4.0         a pipe scores when its middle ``m`` has ``m <= bird middle < m + 4`` [G]
    ``normalize``            True        observations scaled to about [-1, 1] (see :class:`FlappyBirdEnv`)
    =======================  ==========  ======================================================================
    """

    pipes: str = "random"
    pipe_seed: int = 0
    n_actions: int = 2
    jump_k: float = 0.0
    flap_force: float = 5.0
    gravity: float = 2.0
    max_fall_speed: float = 10.0
    start_velocity: float = -9.0
    flap_min_y: float = -48.0
    ceiling_crash: bool = True
    reward_alive: float = 0.1
    reward_pipe: float = 1.0
    reward_crash: float = -1.0
    max_pipes: int = 20
    screen_width: int = 288
    screen_height: int = 512
    ground_fraction: float = 0.79
    bird_width: int = 34
    bird_height: int = 24
    bird_x_fraction: float = 0.2
    pipe_width: int = 52
    pipe_height: int = 320
    pipe_gap: int = 100
    pipe_speed: float = 4.0
    first_pipe_x: float = 200.0
    spawn_x: float = 10.0
    spawn_window: float = 5.0
    gap_low_fraction: float = 0.2
    gap_range_fraction: float = 0.6
    score_window: float = 4.0
    normalize: bool = True

    def __post_init__(self) -> None:
        if self.pipes not in ("random", "fixed"):
            raise ValueError(f"pipes must be 'random' or 'fixed', got {self.pipes!r}")
        if not isinstance(self.n_actions, (int, np.integer)) or self.n_actions < 2:
            raise ValueError(f"n_actions must be an integer >= 2 (idle plus flaps), got {self.n_actions!r}")
        if not isinstance(self.max_pipes, (int, np.integer)) or self.max_pipes < 1:
            raise ValueError(f"max_pipes must be a positive integer, got {self.max_pipes!r}")
        if self.jump_k < 0:
            raise ValueError(f"jump_k must be non-negative, got {self.jump_k}")
        positive = (
            "screen_width",
            "screen_height",
            "bird_width",
            "bird_height",
            "pipe_width",
            "pipe_height",
            "pipe_gap",
            "pipe_speed",
            "flap_force",
            "ground_fraction",
            "spawn_window",
            "score_window",
        )
        for name in positive:
            if not getattr(self, name) > 0:
                raise ValueError(f"{name} must be positive, got {getattr(self, name)}")
        if self.gap_offsets < 1:
            raise ValueError(
                f"the gap range int({self.gap_range_fraction} * ground_y - pipe_gap) = {self.gap_offsets} "
                "must hold at least one position"
            )

    @property
    def ground_y(self) -> float:
        return self.ground_fraction * self.screen_height

    @property
    def bird_x(self) -> int:
        return int(self.bird_x_fraction * self.screen_width)

    @property
    def start_y(self) -> int:
        return int((self.screen_height - self.bird_height) / 2)

    @property
    def gap_offsets(self) -> int:
        """Number of possible gap offsets (142 by default)."""
        return int(self.gap_range_fraction * self.ground_y - self.pipe_gap)

    @property
    def gap_low(self) -> int:
        """The highest gap top, ``int(0.2 ground_y) = 80`` by default."""
        return int(self.gap_low_fraction * self.ground_y)

    def flap_speeds(self) -> list[float]:
        """``J_i = J0 i / (n_actions - 1)`` for each action ``i`` (0 for idle): thesis eq. 5.1."""
        return [self.flap_force * i / (self.n_actions - 1) for i in range(self.n_actions)]

    def scales(self) -> tuple[np.ndarray, np.ndarray]:
        """``(scale, shift)`` with ``feature = raw * scale + shift`` (identity when ``normalize`` is False)."""
        w, h = float(self.screen_width), float(self.screen_height)
        if not self.normalize:
            return np.ones(len(FEATURES)), np.zeros(len(FEATURES))
        scale = np.array([2 / w, 2 / h, 2 / h, 2 / h, 2 / h, 2 / w, 1 / h, 1 / w, 1 / self.max_fall_speed])
        shift = np.array([-1.0, -1.0, -1.0, -1.0, -1.0, -1.0, 0.0, 0.0, 0.0])
        return scale, shift


@dataclass(frozen=True)
class PipeSchedule:
    """Where the pipes are, frame by frame: they move at a constant speed whatever the bird does.

    Frame ``f`` is the state after ``f`` steps; a game lasts at most ``last_step + 1`` steps (the step that
    starts at frame ``last_step`` passes the ``max_pipes``-th pipe). Arrays are padded by one frame so that a
    finished game can be indexed without a bounds check. Pipe ``j`` is the ``j``-th pipe of the game.

    ===================  ===========  =========================================================================
    field                shape        meaning
    ===================  ===========  =========================================================================
    ``live``             (F, K)       indices of the pipes on the list at frame f, oldest first (-1: none)
    ``live_x``           (F, K)       their left edges
    ``scored``           (F,)         the pipe that scores in the step starting at frame f, or -1
    ``hit``              (F, 2)       pipes overlapping the bird horizontally at frame f (-1: none)
    ``next_pipe``        (F,)         the first pipe the bird has not cleared (right edge > bird's left edge)
    ``next_x``           (F,)         its left edge
    ``n_pipes``          int          pipes a game can see (gap heights drawn per game)
    ===================  ===========  =========================================================================
    """

    live: np.ndarray
    live_x: np.ndarray
    scored: np.ndarray
    hit: np.ndarray
    next_pipe: np.ndarray
    next_x: np.ndarray
    last_step: int
    n_pipes: int


@functools.lru_cache(maxsize=32)
def pipe_schedule(params: FlappyParams) -> PipeSchedule:
    """Run the pipes of the game alone (steps 4 and 2 of the module docstring) until the ``max_pipes``-th
    scores; a ValueError if the constants make a pipe score twice or never, or leave no pipe ahead."""
    p = params
    bird_mid = p.bird_x + p.bird_width / 2
    pipes = [[0, p.screen_width + p.first_pipe_x]]  # [index, x], oldest first
    frames, scored, spawned = [], [], 1
    limit = 4 * p.max_pipes * (p.screen_width + p.first_pipe_x + p.spawn_x + p.pipe_width) / p.pipe_speed
    times_scored = {}
    while True:
        frames.append([tuple(pipe) for pipe in pipes])
        passing = [
            j for j, x in pipes if x + p.pipe_width / 2 <= bird_mid < x + p.pipe_width / 2 + p.score_window
        ]
        if len(passing) > 1:
            raise ValueError("these constants make two pipes score in the same frame")
        scored.append(passing[0] if passing else -1)
        for j in passing:
            times_scored[j] = times_scored.get(j, 0) + 1
            if times_scored[j] > 1:
                raise ValueError(
                    f"with pipe_speed={p.pipe_speed} and score_window={p.score_window} a pipe scores twice"
                )
        for pipe in pipes:
            pipe[1] -= p.pipe_speed
        if pipes and 0 < pipes[0][1] < p.spawn_window:
            pipes.append([spawned, p.screen_width + p.spawn_x])
            spawned += 1
        if pipes and pipes[0][1] < -p.pipe_width:
            pipes.pop(0)
        if len(times_scored) == p.max_pipes:
            frames.append([tuple(pipe) for pipe in pipes])
            break
        if len(frames) > limit:
            raise ValueError("with these constants the pipes never reach max_pipes: a pipe never scores")
    missed = sorted(set(range(p.max_pipes)) - set(times_scored))
    if missed:
        raise ValueError(f"with these constants pipe {missed[0]} never scores (pipe_speed vs score_window)")
    frames.append(frames[-1])  # padding frame
    scored += [-1, -1]
    n_frames, k = len(frames), max(len(frame) for frame in frames)
    live = np.full((n_frames, k), -1, dtype=np.int64)
    live_x = np.zeros((n_frames, k))
    hit = np.full((n_frames, 2), -1, dtype=np.int64)
    next_pipe = np.zeros(n_frames, dtype=np.int64)
    next_x = np.zeros(n_frames)
    for f, frame in enumerate(frames):
        overlapping = [j for j, x in frame if x < p.bird_x + p.bird_width and p.bird_x < x + p.pipe_width]
        ahead = [(j, x) for j, x in frame if x + p.pipe_width > p.bird_x]
        if len(overlapping) > 2 or not ahead:
            raise ValueError("with these constants the bird can face no pipe, or more than two at once")
        for slot, (j, x) in enumerate(frame):
            live[f, slot], live_x[f, slot] = j, x
        hit[f, : len(overlapping)] = overlapping
        next_pipe[f], next_x[f] = ahead[0]
    for array in (live, live_x, hit, next_pipe, next_x):
        array.setflags(write=False)
    return PipeSchedule(
        live=live,
        live_x=live_x,
        scored=np.array(scored, dtype=np.int64),
        hit=hit,
        next_pipe=next_pipe,
        next_x=next_x,
        last_step=len(frames) - 3,
        n_pipes=int(live.max()) + 1,
    )


def draw_game(
    params: FlappyParams, schedule: PipeSchedule, rng: np.random.Generator
) -> tuple[np.ndarray, np.ndarray]:
    """A game's random numbers, drawn at reset in this order: the gap tops of its pipes (random pipes), then one
    ``x ~ U(-1, 1)`` per frame for the flap force (only with ``jump_k > 0``; empty otherwise)."""
    p = params
    if p.pipes == "random":
        gaps = (rng.integers(p.gap_offsets, size=schedule.n_pipes) + p.gap_low).astype(np.float64)
    else:
        gaps = fixed_gaps(p, schedule.n_pipes)
    noise = 2.0 * rng.random(schedule.last_step + 2) - 1.0 if p.jump_k > 0 else np.zeros(0)
    return gaps, noise


@functools.lru_cache(maxsize=32)
def fixed_gaps(params: FlappyParams, n_pipes: int) -> np.ndarray:
    """The gap tops of ``pipes="fixed"``: one sequence drawn from ``pipe_seed``, the same in every game."""
    gaps = np.random.default_rng(params.pipe_seed).integers(params.gap_offsets, size=n_pipes) + params.gap_low
    gaps = gaps.astype(np.float64)
    gaps.setflags(write=False)
    return gaps


def _check_render_mode(render_mode: str | None, allowed: tuple) -> None:
    if render_mode is not None and render_mode not in allowed:
        raise ValueError(f"render_mode must be one of {allowed} or None, got {render_mode!r}")


class FlappyBirdEnv(gym.Env):
    """Flappy Bird (``course/FlappyBird-v0``): fly through the gaps between pipes for as long as possible.

    **Observation** (``Box(9,)``, float32): the thesis' nine features (chapter 3.1.1) of the next pipe, the first
    one whose right edge is still right of the bird's left edge. With ``normalize=True`` (default) positions
    are mapped to ``2 p / size - 1`` and differences divided by the screen size along their axis:

    ===  ==================  ===============================================  =================================
    #    feature             raw value (pixels)                                normalised
    ===  ==================  ===============================================  =================================
    0    ``player_x``        bird's left edge (57)                             ``2 x / W - 1`` (-0.60)
    1    ``player_y``        bird's top                                        ``2 y / H - 1``
    2    ``upper_pipe_y``    bottom of the upper pipe (gap top)                ``2 y / H - 1``
    3    ``lower_pipe_y``    top of the lower pipe (gap top + gap)             ``2 y / H - 1``
    4    ``pipe_center_y``   middle of the gap                                 ``2 y / H - 1``
    5    ``pipe_center_x``   middle of the pipe                                ``2 x / W - 1``
    6    ``v_dist``          gap middle - bird middle (vertical)               ``/ H``
    7    ``h_dist``          pipe middle - bird middle (horizontal)            ``/ W``
    8    ``player_vel_y``    vertical velocity                                 ``/ max_fall_speed``
    ===  ==================  ===============================================  =================================

    Every feature lies in [-1, 1] once the first pipe is on screen; before that (the first ~50 frames)
    ``pipe_center_x`` reaches 2.6 and ``h_dist`` 1.5. The thesis' network has a 10th input that its text never
    names: its fork also returned the gravity, a constant.

    **Actions** (``Discrete(n_actions)``): 0 idles, ``i >= 1`` flaps with force ``flap_force * i / (n - 1)``.

    **Reward**: ``reward_alive`` (+0.1) per frame survived, plus ``reward_pipe`` (+1) in a frame that passes a
    pipe; ``reward_crash`` (-1) alone in the crash frame (the thesis' choice after trying
    [0, +1, -1], [+1, 0, -1], [+0.1, 0, -1] and [+1, +1, -1]).

    **Episode end**: ``terminated`` on a crash (ground, ceiling, pipe); ``truncated`` once ``max_pipes`` pipes
    are passed (frame 1517 by default): a time limit, not a terminal state, so the value bootstraps.

    ``info``: ``score`` (pipes passed), ``frame`` (steps so far; the game's duration at its end) and, in a
    crash frame, ``crash``: ``"ground"``, ``"ceiling"`` or ``"pipe"``.

    **Arguments**: ``render_mode`` (None, ``"rgb_array"``: an (H, W, 3) uint8 picture drawn with numpy,
    ``"human"``: a pygame window, needs a display) and the fields of :class:`FlappyParams` (table there, with
    the source of every default).
    """

    metadata: ClassVar[dict] = {"render_modes": ["human", "rgb_array"], "render_fps": 30}

    def __init__(self, render_mode: str | None = None, **params: Any) -> None:
        _check_render_mode(render_mode, tuple(self.metadata["render_modes"]))
        self.params = p = FlappyParams(**params)
        self.render_mode = render_mode
        self.schedule = s = pipe_schedule(p)
        self.action_space = spaces.Discrete(p.n_actions)
        self.observation_space = spaces.Box(-np.inf, np.inf, shape=(len(FEATURES),), dtype=np.float32)
        # the schedule as Python lists: a step indexes them a few times, and list indexing is the fastest
        self._scored, self._next_pipe, self._next_x = (
            s.scored.tolist(),
            s.next_pipe.tolist(),
            s.next_x.tolist(),
        )
        self._hit = [tuple(j for j in row if j >= 0) for row in s.hit.tolist()]
        self._speeds = p.flap_speeds()
        scale, shift = p.scales()
        self._scale, self._shift = scale.tolist(), shift.tolist()
        self._window = None
        self._over = True
        self._y = self._vel = 0.0
        self._frame = self._score = 0

    # -- the game --------------------------------------------------------------------------------------------

    def reset(self, *, seed: int | None = None, options: dict | None = None) -> tuple[np.ndarray, dict]:
        super().reset(seed=seed)
        p = self.params
        gaps, noise = draw_game(p, self.schedule, self.np_random)
        self._gaps, self._noise = gaps.tolist(), noise.tolist()
        self._y, self._vel = float(p.start_y), float(p.start_velocity)
        self._frame = self._score = 0
        self._over = False
        if self.render_mode == "human":
            self.render()
        return self._observation(), {"score": 0, "frame": 0}

    def step(self, action: Any) -> tuple[np.ndarray, float, bool, bool, dict]:
        try:
            i = operator.index(action)
        except TypeError:
            i = -1
        if not 0 <= i < self.params.n_actions:
            raise ValueError(
                f"a Flappy Bird action is an integer in [0, {self.params.n_actions}), got {action!r}"
            )
        if self._over:
            raise RuntimeError("the game is over (or was never started): call reset() before step()")
        p, f, y, vel = self.params, self._frame, self._y, self._vel
        flapped = i > 0 and y > p.flap_min_y
        if flapped:
            vel = -self._speeds[i] * (1.0 + p.jump_k * self._noise[f]) if p.jump_k else -self._speeds[i]
        elif vel < p.max_fall_speed:
            vel += p.gravity
        ground = p.ground_y - p.bird_height
        y += min(vel, ground - y)
        scored = self._scored[f] >= 0
        f += 1
        crash = y >= ground - 1 or (p.ceiling_crash and y < 0)
        for j in self._hit[f]:
            top = self._gaps[j]
            crash = crash or y < top and y + p.bird_height > top - p.pipe_height
            bottom = top + p.pipe_gap
            crash = crash or y + p.bird_height > bottom and y < bottom + p.pipe_height
        self._y, self._vel, self._frame = y, vel, f
        self._score += scored
        truncated = not crash and self._score >= p.max_pipes
        self._over = crash or truncated
        reward = p.reward_crash if crash else p.reward_alive + p.reward_pipe * scored
        info = {"score": self._score, "frame": f}
        if crash:
            info["crash"] = (
                "ground" if y >= ground - 1 else "ceiling" if p.ceiling_crash and y < 0 else "pipe"
            )
        if self.render_mode == "human":
            self.render()
        return self._observation(), reward, crash, truncated, info

    def _observation(self) -> np.ndarray:
        p, f, y = self.params, self._frame, self._y
        top = self._gaps[self._next_pipe[f]]
        center_y = top + p.pipe_gap / 2
        center_x = self._next_x[f] + p.pipe_width / 2
        raw = (
            p.bird_x,
            y,
            top,
            top + p.pipe_gap,
            center_y,
            center_x,
            center_y - (y + p.bird_height / 2),
            center_x - (p.bird_x + p.bird_width / 2),
            self._vel,
        )
        return np.array([r * a + b for r, a, b in zip(raw, self._scale, self._shift)], dtype=np.float32)

    # -- pictures --------------------------------------------------------------------------------------------

    def render(self) -> np.ndarray | None:
        if self.render_mode is None:
            gym.logger.warn("render() called without a render_mode; pass render_mode='rgb_array' or 'human'")
            return None
        frame = draw_frame(self.params, self.schedule, self._frame, self._y, self._gaps, self._score)
        if self.render_mode == "rgb_array":
            return frame
        self._show(frame)
        return None

    def _show(self, frame: np.ndarray) -> None:
        try:
            import pygame
        except ImportError as error:
            raise RuntimeError("render_mode='human' needs pygame (pip install pygame)") from error
        if self._window is None:
            if sys.platform.startswith("linux") and not (
                os.environ.get("DISPLAY")
                or os.environ.get("WAYLAND_DISPLAY")
                or os.environ.get("SDL_VIDEODRIVER")
            ):
                raise RuntimeError("render_mode='human' needs a display; use render_mode='rgb_array' here")
            pygame.display.init()
            self._window = pygame.display.set_mode((self.params.screen_width, self.params.screen_height))
            self._clock = pygame.time.Clock()
        pygame.event.pump()
        pygame.surfarray.blit_array(self._window, frame.swapaxes(0, 1))
        pygame.display.flip()
        self._clock.tick(self.metadata["render_fps"])

    def close(self) -> None:
        if self._window is not None:
            import pygame

            pygame.display.quit()
            self._window = None


SKY, PIPE, PIPE_EDGE, GROUND, GRASS, BIRD, EYE = (
    (78, 192, 202),
    (84, 184, 50),
    (40, 110, 30),
    (222, 216, 149),
    (100, 170, 60),
    (245, 200, 40),
    (20, 20, 20),
)


def draw_frame(
    params: FlappyParams, schedule: PipeSchedule, frame: int, bird_y: float, gaps: list, score: int
) -> np.ndarray:
    """The game at ``frame`` as an ``(H, W, 3)`` uint8 picture: sky, pipes, ground, bird and the score as a row
    of small marks, drawn with numpy (no image files)."""
    p = params
    w, h = p.screen_width, p.screen_height
    image = np.empty((h, w, 3), dtype=np.uint8)
    image[:] = SKY

    def box(x0: float, y0: float, x1: float, y1: float, colour: tuple) -> None:
        c0, c1 = max(int(x0), 0), min(int(x1), w)
        r0, r1 = max(int(y0), 0), min(int(y1), h)
        if c0 < c1 and r0 < r1:
            image[r0:r1, c0:c1] = colour

    for j, x in zip(schedule.live[frame], schedule.live_x[frame]):
        if j < 0:
            continue
        top = gaps[j]
        box(x, top - p.pipe_height, x + p.pipe_width, top, PIPE)
        box(x - 2, top - 12, x + p.pipe_width + 2, top, PIPE_EDGE)
        box(x, top + p.pipe_gap, x + p.pipe_width, top + p.pipe_gap + p.pipe_height, PIPE)
        box(x - 2, top + p.pipe_gap, x + p.pipe_width + 2, top + p.pipe_gap + 12, PIPE_EDGE)
    box(0, p.ground_y, w, h, GROUND)
    box(0, p.ground_y, w, p.ground_y + 6, GRASS)
    box(p.bird_x, bird_y, p.bird_x + p.bird_width, bird_y + p.bird_height, BIRD)
    box(p.bird_x + 22, bird_y + 5, p.bird_x + 27, bird_y + 10, EYE)
    for k in range(min(score, 40)):
        box(8 + 7 * k, 8, 12 + 7 * k, 20, (255, 255, 255))
    return image


class FlappyVectorEnv(VectorEnv):
    """``num_envs`` games of :class:`FlappyBirdEnv` stepped together with numpy (a ``gymnasium.vector.VectorEnv``).

    Game ``i`` is bit for bit the single game reset with seed ``seed + i`` (or ``seeds[i]``) and then reset
    without a seed after each game, as ``gymnasium.vector.SyncVectorEnv`` does with single games: the same
    observations, rewards, ends and scores. Finished games restart by themselves (``autoreset_mode``:
    ``NEXT_STEP``, gymnasium's default, where the step after an end returns the new game's first observation
    with reward 0; or ``SAME_STEP``, where the final observation is in ``info["final_obs"]``).

    Args:
        num_envs: number of games.
        autoreset_mode: ``AutoresetMode.NEXT_STEP`` (default) or ``AutoresetMode.SAME_STEP``.
        **params: the fields of :class:`FlappyParams`.
    """

    def __init__(
        self, num_envs: int, autoreset_mode: AutoresetMode | str = AutoresetMode.NEXT_STEP, **params: Any
    ):
        if not isinstance(num_envs, (int, np.integer)) or num_envs < 1:
            raise ValueError(f"num_envs must be a positive integer, got {num_envs!r}")
        mode = AutoresetMode(autoreset_mode)
        if mode not in (AutoresetMode.NEXT_STEP, AutoresetMode.SAME_STEP):
            raise ValueError(f"autoreset_mode must be NEXT_STEP or SAME_STEP, got {mode}")
        self.params = p = FlappyParams(**params)
        self.schedule = s = pipe_schedule(p)
        self.num_envs = n = int(num_envs)
        self.metadata = {"autoreset_mode": mode, "render_modes": []}
        self.render_mode = None
        self.single_action_space = spaces.Discrete(p.n_actions)
        self.single_observation_space = spaces.Box(-np.inf, np.inf, shape=(len(FEATURES),), dtype=np.float32)
        self.action_space = spaces.MultiDiscrete(np.full(n, p.n_actions))
        self.observation_space = spaces.Box(-np.inf, np.inf, shape=(n, len(FEATURES)), dtype=np.float32)
        self._speeds = np.array(p.flap_speeds())
        self._scale, self._shift = p.scales()
        self._rows = np.arange(n)
        self._rngs: list[np.random.Generator] = [seeded_generator(None)[0] for _ in range(n)]
        self._gaps = np.zeros((n, s.n_pipes))
        self._noise = np.zeros((n, s.last_step + 2 if p.jump_k > 0 else 0))
        self._y, self._vel = np.zeros(n), np.zeros(n)
        self._frame, self._score = np.zeros(n, dtype=np.int64), np.zeros(n, dtype=np.int64)
        self._done = np.zeros(n, dtype=bool)
        self._started = False

    def reset(
        self, *, seed: int | list | None = None, options: dict | None = None
    ) -> tuple[np.ndarray, dict]:
        n = self.num_envs
        if seed is None:
            seeds = [None] * n
        elif isinstance(seed, (int, np.integer)):
            seeds = [int(seed) + i for i in range(n)]
        else:
            seeds = list(seed)
            if len(seeds) != n:
                raise ValueError(f"reset needs one seed per game ({n}), got {len(seeds)}")
        self._rngs = [seeded_generator(one)[0] for one in seeds]
        self._restart(self._rows)
        self._done[:] = False
        self._started = True
        return self._observations(), self._info()

    def _restart(self, games: np.ndarray) -> None:
        """Start a new game in each of ``games``: the draws of :func:`draw_game` from its own generator."""
        p = self.params
        for i in games:
            gaps, noise = draw_game(p, self.schedule, self._rngs[i])
            self._gaps[i] = gaps
            if noise.size:
                self._noise[i] = noise
        self._y[games], self._vel[games] = float(p.start_y), float(p.start_velocity)
        self._frame[games] = 0
        self._score[games] = 0

    def step(self, actions: Any) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, dict]:
        if not self._started:
            raise RuntimeError("call reset() before step()")
        p, s, n = self.params, self.schedule, self.num_envs
        a = np.asarray(actions)
        if a.shape != (n,) or not np.issubdtype(a.dtype, np.integer):
            raise ValueError(
                f"expected {n} integer actions, got an array of shape {a.shape} and dtype {a.dtype}"
            )
        if a.min() < 0 or a.max() >= p.n_actions:
            raise ValueError(
                f"Flappy Bird actions are integers in [0, {p.n_actions}), got {a.min()}..{a.max()}"
            )
        next_step = self.metadata["autoreset_mode"] == AutoresetMode.NEXT_STEP
        restarting = self._done.copy() if next_step else np.zeros(n, dtype=bool)
        live = ~restarting
        f, y, vel = self._frame, self._y, self._vel
        flap = live & (a > 0) & (y > p.flap_min_y)
        force = self._speeds[a]
        if p.jump_k:
            force = force * (1.0 + p.jump_k * self._noise[self._rows, f])
        vel = np.where(flap, -force, np.where(live & (vel < p.max_fall_speed), vel + p.gravity, vel))
        ground = p.ground_y - p.bird_height
        y = np.where(live, y + np.minimum(vel, ground - y), y)
        scored = live & (s.scored[f] >= 0)
        f = f + live
        crash = (y >= ground - 1) | ((y < 0) if p.ceiling_crash else False)
        for slot in range(s.hit.shape[1]):
            j = s.hit[f, slot]
            top = self._gaps[self._rows, np.maximum(j, 0)]
            bottom = top + p.pipe_gap
            upper = (y < top) & (y + p.bird_height > top - p.pipe_height)
            lower = (y + p.bird_height > bottom) & (y < bottom + p.pipe_height)
            crash |= (j >= 0) & (upper | lower)
        crash &= live
        self._y, self._vel, self._frame = y, vel, f
        self._score += scored
        truncated = live & ~crash & (self._score >= p.max_pipes)
        rewards = np.where(crash, p.reward_crash, p.reward_alive + p.reward_pipe * scored)
        rewards[restarting] = 0.0
        done = crash | truncated
        info: dict = {}
        if next_step:
            if restarting.any():
                self._restart(np.flatnonzero(restarting))
            self._done = done
            obs = self._observations()
        else:
            obs = self._observations()
            if done.any():
                finished = np.flatnonzero(done)
                final = np.empty(n, dtype=object)
                final[finished] = list(obs[finished])
                info["final_obs"], info["_final_obs"] = final, done.copy()
                self._restart(finished)
                obs = self._observations()
        info.update(self._info())
        return obs, rewards, crash, truncated, info

    def _observations(self) -> np.ndarray:
        p, s = self.params, self.schedule
        f, y = self._frame, self._y
        top = self._gaps[self._rows, s.next_pipe[f]]
        center_y = top + p.pipe_gap / 2
        center_x = s.next_x[f] + p.pipe_width / 2
        raw = np.empty((self.num_envs, len(FEATURES)))
        raw[:, 0] = p.bird_x
        raw[:, 1] = y
        raw[:, 2] = top
        raw[:, 3] = top + p.pipe_gap
        raw[:, 4] = center_y
        raw[:, 5] = center_x
        raw[:, 6] = center_y - (y + p.bird_height / 2)
        raw[:, 7] = center_x - (p.bird_x + p.bird_width / 2)
        raw[:, 8] = self._vel
        return (raw * self._scale + self._shift).astype(np.float32)

    def _info(self) -> dict:
        every = np.ones(self.num_envs, dtype=bool)
        return {"score": self._score.copy(), "_score": every, "frame": self._frame.copy(), "_frame": every}


__all__ = [
    "FEATURES",
    "FlappyBirdEnv",
    "FlappyParams",
    "FlappyVectorEnv",
    "PipeSchedule",
    "draw_frame",
    "fixed_gaps",
    "pipe_schedule",
]
