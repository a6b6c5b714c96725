"""``course/Keepaway-v2``: 3 vs 2 keepaway soccer as the semi-Markov decision process of the keepaway thesis.

The thesis is "Deep Reinforcement Learning in Keepaway Soccer" (master's thesis; Chapter 4 describes the task);
the task, skills and benchmark policies are those of Stone, Sutton & Kuhlmann, "Reinforcement Learning for
RoboCup Soccer Keepaway" (Adaptive Behavior, 2005), played here in the course's own soccer-server-style simulator.
"""

from __future__ import annotations

import math
from dataclasses import fields
from typing import Any, ClassVar, NamedTuple

import gymnasium as gym
import numpy as np
from gymnasium import spaces

from course_lib.envs.keepaway.congestion import Congestion
from course_lib.envs.keepaway.drawing import draw_field
from course_lib.envs.keepaway.perception import QUANTIZE_STEP, SENSE_STEP, WorldModel, WorldModels
from course_lib.envs.keepaway.perception_kernels import PX, PY
from course_lib.envs.keepaway.physics import ServerParams, Simulator
from course_lib.envs.keepaway.region import Referee
from course_lib.envs.keepaway.skills import HOLD_RATIO_KEEPER, Skills
from course_lib.envs.keepaway.state import StateLayout, state_variables

CYCLE_SECONDS = 0.1
SMDP_MODES = ("keeper", "team")
_PARAM_NAMES = {f.name for f in fields(ServerParams)}


class Positions(NamedTuple):
    """The players' and the ball's true positions at one moment (metres; the region's centre is the
    origin)."""

    keepers: np.ndarray  # (K, 2): K1, K2, ..., KK in the order of the last observation (info["keepers"])
    takers: np.ndarray   # (T, 2): T1, T2, ... by their true distance to K1
    ball: np.ndarray     # (2,)


class KeepawayEnv(gym.Env):
    """Keepaway: K keepers try to keep the ball inside a square region away from K - 1 takers.

    ## Description

    Keepaway is the keepers' half of soccer: a team of K keepers passes the ball around inside a square region
    while K - 1 takers try to win it or knock it out of the region.
    The environment is the learning interface of the standardized keepaway framework (the keepaway thesis,
    Section 4.4): an episode is the sequence of decision points of whichever keeper has the ball, K1.
    At each one, K1 picks a macro-action; the simulator then runs 100 ms cycles, with every other keeper
    playing Receive and the takers playing the hand-coded taker policy, until some keeper has the ball within
    kicking distance again or the episode ends.
    This makes the task a semi-Markov decision process: a transition lasts a variable number of cycles, given
    in ``info["elapsed"]``.
    The game runs in the course's own soccer-server-style simulator: rcssserver's movement model
    (``physics``), its keepaway referee (``region``), the players' skills (``skills``) and, optionally, the
    players' own world models and say/hear messages (``perception``).

    ## Action Space

    ``Discrete(K)``, the macro-actions of Stone, Sutton & Kuhlmann (2005):

    - 0: HoldBall for one cycle;
    - k = 1 .. K - 1: PassBall to K(k+1), then Receive (the kicks continue automatically while the ball stays
      kickable).

    Anything else (a float, a bool, a string, an int out of range) raises ``ValueError``.

    ## Observation Space

    ``Box(0, high / obs_scale, (4K + 2T - 3,), float32)``: the state variables of the keepaway thesis
    (Section 4.3.1) from K1's point of view, 13 in 3 vs 2, each divided by its scale (``env.obs_scale``) so that
    it lies in about [0, 1].
    Keepers K2..KK and takers T1..TT are numbered by their distance to K1, and C is the centre of the region.
    Raw distances are in metres, capped at twice the region's diagonal (56.6 m in a 20 m region); raw angles are
    in degrees.
    With ``noise`` on, the distances carry the soccer server's log quantisation (read from K1's own world
    model when ``world_models`` is on, see ``perception``); with it off they are exact.
    The scales are powers of two (:func:`observation_scale`: the one nearest to each block's largest value inside
    the region), so the division is exact: ``obs * env.obs_scale`` is the raw vector, bit for bit, which
    ``info["raw_obs"]`` also holds; ``scale_obs=False`` returns the raw vector itself (``obs_scale`` all ones).
    In the 20 m region every scaled value of players inside the region is at most 1.42:

    | Num (3 vs 2) | Observation (raw) | scale, 20 m region | raw max inside the region |
    |---|---|---|---|
    | 0-2 | dist(K1, C), dist(K2, C), dist(K3, C) | 16 m | region_size / sqrt(2) = 14.1 m |
    | 3-4 | dist(T1, C), dist(T2, C) | 16 m | 14.1 m |
    | 5-6 | dist(K1, K2), dist(K1, K3) | 32 m | sqrt(2) region_size = 28.3 m |
    | 7-8 | dist(K1, T1), dist(K1, T2) | 32 m | 28.3 m |
    | 9-10 | min over takers of dist(K2, T), dist(K3, T) | 32 m | 28.3 m |
    | 11-12 | min over takers of the angle K2-K1-T, K3-K1-T (vertex at K1) | 128 degrees | 180 degrees |

    ``env.layout`` (a ``state.StateLayout``) gives the blocks for other team sizes, and ``env.positions()``
    the true positions they are computed from, by role (``Positions``: keepers K1..KK, takers T1..TT, the
    ball).

    ## Rewards

    ``0.1 * info["elapsed"]`` seconds, where ``elapsed`` depends on ``smdp``:

    - ``"keeper"`` (default): each keeper has its own SMDP, as in the keepaway framework, where every keeper
      runs its own learner (``KeepawayPlayer::keeperWithBall``) and is rewarded with
      ``WorldModel::keeperReward()`` = the cycles since its own last action (``WorldModelKeepaway.cc``; the
      kicks that follow a pass through count as actions). Consecutive steps are then different keepers'
      decisions: the reward of a step belongs to the keeper deciding at the returned observation,
      ``info["keeper"]``, and ends *its* transition, from its previous decision to this one; it is 0 at a
      keeper's first decision of the episode (no transition ends there). At the episode's end every keeper's
      last transition ends: the step's reward is the last decider's, and ``info["final_elapsed"]`` gives
      every keeper's. This is the turn-taking convention of multi-agent environments (PettingZoo's AEC:
      ``last()`` returns what the agent earned since its own last action). A learner chains each keeper's own
      steps (``info["keeper"]``); ``course_lib.training.train``, which chains consecutive steps, wants ``"team"``.
      The rewards of an episode do not add up to its hold time: read ``info["hold_time"]``.
    - ``"team"``: one SMDP for the team: the time since the previous decision point, whoever made it, so an
      episode's return is its hold time less the opening cycles before a keeper first reaches the ball
      (``reset``'s ``info["hold_time"]``, about 0.3 s).

    ## Starting State

    The start formation of the keepaway thesis (Section 4.2.1) and rcssserver's keepaway referee
    (``region.Referee``).
    The takers start at random in the 3 m x 3 m square in the bottom-left corner of the region.
    The keepers take the same squares in the other three corners, in an order that starts at a random corner;
    keepers beyond three start in the 2 m x 2 m square at the centre.
    Players keep the body directions of the previous episode, as rcssserver's keepaway referee moves them
    without turning them (``KeepawayRef::resetField``); ``reset(seed=...)`` starts a new game, in which every
    player faces a random direction.
    The ball lies 4 m in from the top-left corner along both sides.
    ``reset`` then plays the opening cycles until a keeper has the ball within kicking distance and returns
    that first decision point; an opening that ends the episode before any decision is drawn again.

    ## Episode End

    The episode ends if any one of the following occurs:

    1. Termination: the ball leaves the region (``info["end_cause"] == "o"``).
    2. Termination: the takers win the ball (``info["end_cause"] == "t"``).
       Each cycle with a taker within kicking distance of the ball counts one, and a cycle with only keepers
       there resets the count; the episode ends in the cycle after the count reaches 4 (rcssserver's
       ``TURNOVER_TIME``, see ``region``).
    3. Truncation: the episode has lasted ``max_cycles`` cycles (``info["end_cause"] is None``).

    ## Info

    | key | meaning |
    |---|---|
    | ``elapsed`` | the transition's duration in cycles (0 after ``reset``) |
    | ``keeper`` | id (0..K-1, fixed for the episode) of the keeper who decides at this observation |
    | ``keepers`` | keeper ids in the order K1, K2, ..., KK of the observation |
    | ``cycle`` | cycles since the episode started |
    | ``hold_time`` | the same in seconds, the score of keepaway |
    | ``end_cause`` | ``"o"``, ``"t"`` or None |
    | ``keeper_elapsed`` | cycles since ``keeper``'s own last action (its decision or its last follow-through kick), the transition that ends here for it; None at its first decision |
    | ``final_elapsed`` | only at the episode's end: for each keeper id, the cycles from its last action to the end (None if it never decided) |
    | ``raw_obs`` | the observation before scaling (metres and degrees) |

    ``elapsed`` counts time steps of the simulator (cycles of 100 ms): a learner discounts a transition's
    bootstrap by ``gamma ** elapsed``, and its reward is ``0.1 * elapsed`` seconds.
    After the episode's end ``keeper`` is the last keeper who decided.
    A heterogeneous team (one learner per keeper) stores, for each keeper, the transition from its previous
    decision to its new one when ``keeper`` decides (``keeper_elapsed`` cycles) and, at the end, every keeper's
    last one (``final_elapsed``): that is each keeper's own experience, in either ``smdp`` mode.

    ## Arguments

    | Argument | Default | Meaning | Default from |
    |---|---|---|---|
    | ``n_keepers`` | 3 | keepers K | the thesis, Section 4.2 (3 vs 2) |
    | ``n_takers`` | None | takers T; None means K - 1 | the thesis, Section 4.2 |
    | ``region_size`` | 20.0 | side of the square region (m) | the thesis, Section 4.2 |
    | ``noise`` | True | the server's motion, turn, kick and perception noise | rcssserver (the thesis, 4.1) |
    | ``world_models`` | True | with noise: each player decides from its own world model; False: from the true world | the keepaway framework |
    | ``communication`` | True | with world models: players say and hear every cycle | keepaway framework |
    | ``quantize_step`` | 0.1 | log-quantisation step of perceived distances | rcssserver |
    | ``sense_step`` | 1.5 | cycles between a player's see messages | rcssserver |
    | ``pass_end_speed`` | 1.2 | speed of a pass on arrival (m/cycle) | UvA Trilearn |
    | ``max_cycles`` | 36000 | truncation (cycles) | the course |
    | ``smdp`` | ``"keeper"`` | ``"keeper"``: each keeper's own transitions; ``"team"``: the team's (see Rewards) | keepaway framework |
    | ``scale_obs`` | True | divide the state variables by ``obs_scale`` (see Observation Space) | the course |
    | ``params`` | None | a ``ServerParams``; None means ``ServerParams()`` | rcssserver's defaults |
    | ``**physics`` | | ``ServerParams`` fields by name, overriding ``params`` | |
    | ``render_mode`` | None | None or ``"rgb_array"`` (a top-down picture) | |

    The keepaway thesis is "Deep Reinforcement Learning in Keepaway Soccer" (master's thesis); its task,
    skills and benchmark policies are those of Stone, Sutton & Kuhlmann (2005).
    Its region is 20 m x 20 m; 15, 25 and 30 m regions and 4 vs 3 and 5 vs 4 teams also appear in the
    literature.
    ``noise=False`` turns every kind of noise off, and with it ``world_models``, ``communication`` and the
    quantisation.
    Perception comes in two modes:

    - ``world_models=True`` (default): every player decides from its own quantised, possibly stale world model,
      with a see message every ``sense_step`` cycles and dead reckoning in between, as the keepaway framework's
      players do (``perception``): the perception of the thesis and of the published benchmarks.
    - ``world_models=False``: the players' skills read the true world, so that perception noise reaches only the
      learner's state variables (log-quantised distances from the true positions): a simpler game for teaching.
      A learned team gains much more from it than the fixed policies do (the thesis' champion protocol: 18.4 s
      with world models, as in the thesis, about twice that with the true world; README, "Keepaway").

    ``python -m course_lib.bench keepaway`` (world models) and ``--true-world`` measure the benchmark policies
    against the published figures of Stone et al. (2005), as the keepaway thesis quotes them; printed by
    ``--episodes 1000`` on 24 Dec 2026 (the course's 2-core VM, seed 0; mean +- 95% interval, difference from the
    published mean):

    | policy | world models (default) | true world | published |
    |---|---|---|---|
    | Always Hold | 3.26 +- 0.07 s (+12.4%) | 3.18 +- 0.04 s (+9.7%) | 2.9 +- 1.0 s (std) |
    | Random | 4.87 +- 0.09 s (-8.1%) | 4.75 +- 0.07 s (-10.4%) | 5.3 +- 1.8 s |
    | Hand-coded, 10 m (Stone et al. 2005) | 11.08 +- 0.49 s (-16.7%) | 15.05 +- 0.73 s (+13.2%) | 13.3 +- 8.3 s |
    | Hand-coded, 5 m (framework 0.6) | 16.20 +- 0.71 s (+21.8%) | 22.89 +- 0.96 s (+72.1%) | none (13.3 s is the 10 m rule's) |

    Both modes are within 20% of the three published figures (re-measured, the same to the digit, after issue
    32's speed-ups, which keep every seeded trajectory bit for bit; the table's world-model column again on
    24 Dec 2026 14:28 UTC with the compiled kernels below). The world models' seeing, predicting, saying and
    hearing, and every view's ball prediction (interceptions, the fastest keeper and taker), run as compiled
    kernels (numba: ``perception_kernels``, ``prediction_kernels``, on ``float_kernels``' CPython-exact hypot and
    x ** 2); the first use on a machine compiles them, about 6 CPU seconds, and numba's cache keeps them (about
    0.3 s to load in a new process). The world models still cost CPU time: every player runs its Python skills on
    its own view (the true world's players share one). ``python -m course_lib.bench keepaway --episodes 1
    --policies always_hold`` (its throughput lines, Hand-coded 10 m, 200 episodes per mode; 24 Dec 2026 14:32 UTC,
    the 2-core VM at a load average of about 5, three runs, each beside one of main 97b7c74's plain-Python world
    models) measured 12 795-14 093 simulated cycles per CPU second with world models and 17 460-19 025 with the
    true world (0.73-0.75x), where main measured 7 244-7 966 and 15 196-16 349 (0.46-0.49x); before issue 32's
    speed-ups the code measured 5 255 and 13 635 (0.39x) at a load of about 20. Issue 32's 10 000 cycles per CPU
    second is met; its 0.75x was not there (0.747 at best: the true world got faster too, its ball prediction
    compiled alike). With less Python around the compiled call (one input array, arguments built once, a see's
    count of random numbers without quantising the near objects: 3.8% fewer instructions per world-model cycle,
    valgrind), the same command measured 13 631-14 262 and 17 843-18 892 (0.753-0.764x; 24 Dec 2026 15:21 UTC,
    load about 3.5, three runs), where main 77debfb's code measured 13 811-15 177 and 18 194-19 983
    (0.759-0.761x) in the same minutes: 0.75x is met at this load, by both, and the ratio follows the machine's
    load more than these last changes.

    With ``communication`` the players say and hear the ball's state and nearby opponents within the server's
    message limits (``perception``).
    The quantisation step is rcssserver's ``quantize_step`` for the ball and players, and the sense step its
    ``sense_step`` of 150 ms, the visual period the thesis quotes (Section 4.1).
    The pass speed on arrival is that of UvA Trilearn, the base of the keepaway framework's players.
    ``max_cycles`` is one simulated hour, a course choice.
    Physical defaults are the soccer server's, as ``physics.ServerParams`` lists them; keyword arguments named
    like its fields (``ball_decay=0.9``) override single values.

    ## Version History

    - v0: first version: 3 vs 2 keepaway (K vs T in general) in the course's own soccer-server-style
      simulator, with the standardized keepaway framework's macro-actions and state variables, rewards in
      seconds and each transition's duration in cycles in ``info["elapsed"]``.
    - v1: observations divided by powers of two to about [0, 1] (raw ones in ``info["raw_obs"]`` or with
      ``scale_obs=False``); each keeper's own SMDP by default (``smdp="keeper"``: ``info["keeper_elapsed"]``,
      ``info["final_elapsed"]``; v0's team SMDP with ``smdp="team"``); the simulator as rcssserver 15.2.2 and
      the keepaway framework 0.6 (issue 16: player speed 1.05, stamina 8000 / 3500, polar motion and kick noise,
      collisions, kept body directions) and faster, with the same trajectories for a seed.
    - v2 (issue 32): the players' world models are the default perception (``world_models=True``; v1's default,
      the true world, is ``world_models=False``), and a ball seen at an opponent's feet is given velocity 0 as
      the framework's world model does; the same default arguments now play a different game, hence the new
      version (``gym.make("course/Keepaway-v1")`` raises gymnasium's ``DeprecatedEnv``). Faster with world
      models, with the same trajectories for a seed.
    """

    metadata: ClassVar[dict[str, Any]] = {"render_modes": ["rgb_array"], "render_fps": 10}

    def __init__(self, n_keepers: int = 3, n_takers: int | None = None, region_size: float = 20.0,
                 noise: bool = True, world_models: bool = True, communication: bool = True,
                 quantize_step: float = QUANTIZE_STEP,
                 sense_step: float = SENSE_STEP, pass_end_speed: float = 1.2, max_cycles: int = 36000,
                 smdp: str = "keeper", scale_obs: bool = True, params: ServerParams | None = None,
                 render_mode: str | None = None, **physics: float) -> None:
        unknown = sorted(set(physics) - _PARAM_NAMES)
        if unknown:
            raise TypeError(f"unknown KeepawayEnv arguments {unknown}; physical parameters are {sorted(_PARAM_NAMES)}")
        if not isinstance(n_keepers, int) or n_keepers < 2:
            raise ValueError(f"n_keepers must be an int >= 2, got {n_keepers!r}")
        n_takers = n_keepers - 1 if n_takers is None else n_takers
        if not isinstance(n_takers, int) or n_takers < 1:
            raise ValueError(f"n_takers must be an int >= 1, got {n_takers!r}")
        if not region_size > 0:
            raise ValueError(f"region_size must be > 0 metres, got {region_size!r}")
        if quantize_step < 0 or sense_step < 1 or pass_end_speed <= 0 or max_cycles < 1:
            raise ValueError(f"need quantize_step >= 0, sense_step >= 1, pass_end_speed > 0, max_cycles >= 1; got "
                             f"{quantize_step!r}, {sense_step!r}, {pass_end_speed!r}, {max_cycles!r}")
        if smdp not in SMDP_MODES:
            raise ValueError(f"smdp must be one of {SMDP_MODES}, got {smdp!r}")
        if render_mode is not None and render_mode not in self.metadata["render_modes"]:
            raise ValueError(f"render_mode must be None or 'rgb_array', got {render_mode!r}")
        base = params if params is not None else ServerParams()
        self.params = ServerParams(**{**{f.name: getattr(base, f.name) for f in fields(base)}, **physics})
        self.n_keepers, self.n_takers = n_keepers, n_takers
        self.region_size = float(region_size)
        self.noise = bool(noise)
        self.world_models = bool(world_models) and self.noise
        self.communication = bool(communication) and self.world_models
        self.quantize_step = float(quantize_step) if noise else 0.0
        self.sense_step = float(sense_step)
        self.pass_end_speed = float(pass_end_speed)
        self.max_cycles = int(max_cycles)
        self.render_mode = render_mode
        self.layout = StateLayout(n_keepers, n_takers)
        high = np.full(self.layout.size, 2.0 * math.sqrt(2.0) * self.region_size, dtype=np.float32)
        high[self.layout.open_angle] = 180.0
        self._high = high
        self.smdp = smdp
        self.scale_obs = bool(scale_obs)
        self.obs_scale = observation_scale(self.layout, self.region_size) if self.scale_obs else \
            np.ones(self.layout.size, dtype=np.float32)
        self.observation_space = spaces.Box(0.0, high / self.obs_scale, dtype=np.float32)
        self.action_space = spaces.Discrete(n_keepers)
        self._sim: Simulator | None = None
        self._skills: list[Skills] = []     # the skills each player decides with (one shared without models)
        self._models: list[WorldModel] = []
        self._world_models: WorldModels | None = None   # the players' models (their arrays; _models shows them)
        self._referee = Referee(region_size, region_size, n_keepers, n_takers, self.params.kickable_area)
        self._decider = -1
        self._order: list[int] = []
        self._cycles = 0
        self._done = True
        self._raw = np.zeros(self.layout.size, dtype=np.float32)
        self._last_action: dict[int, int] = {}  # keeper -> cycle of its last command as K1 (the framework's)

    # ------------------------------------------------------------------ gymnasium API

    def reset(self, *, seed: int | None = None, options: dict[str, Any] | None = None):
        super().reset(seed=seed)
        rng = self.np_random
        # the server's referee moves the players without turning them: a game goes on with the body directions
        # the last episode left (a seed starts a new game, with random ones)
        bodies = list(self._sim.body) if seed is None and self._sim is not None else None
        while True:
            self._sim = Simulator(self.n_keepers + self.n_takers, self.params, self.noise, rng)
            half = self.region_size / 2.0
            self._referee.reset(self._sim, rng, bodies)
            bodies = list(self._sim.body)
            n = self.n_keepers + self.n_takers
            if self.world_models:
                # each model's see phase is drawn as it starts, after the previous model's first see
                phases = (float(rng.uniform()) for _ in range(n))
                if self._world_models is None:   # the models, their views and skills, kept from episode to episode
                    self._world_models = WorldModels(self._sim, self.n_keepers, range(n), phases, self.quantize_step,
                                                     self.sense_step, self.communication)
                    self._models = self._world_models.views
                    # the keepers' GetOpen congestion, each from its own model, in one numpy pass per cycle
                    keepers = self._world_models.players[:self.n_keepers]
                    board = Congestion(self._models[:self.n_keepers], half, half, (keepers[:, PX], keepers[:, PY]))
                    self._skills = [Skills(m, self.n_keepers, self.n_takers, half, half, self.pass_end_speed,
                                           (board, i) if i < self.n_keepers else None)
                                    for i, m in enumerate(self._models)]
                else:
                    self._world_models.start(self._sim, phases)
                    for skills in self._skills:
                        skills.restart()
            else:
                self._skills = [Skills(self._sim, self.n_keepers, self.n_takers, half, half,
                                       self.pass_end_speed)] * n
            self._cycles = 0
            self._done = False
            self._last_action = {}
            end = None
            while end is None and self._find_decider() < 0 and self._cycles < self.max_cycles:
                end = self._play_cycle(-1, None)
            if end is None:  # a keeper has the ball (an episode that ends before any decision is redrawn)
                break
        self._decider = max(self._find_decider(), 0)
        obs = self._observe()
        return obs, self._info(0, None, None)

    def step(self, action):
        if self._done or self._sim is None:
            raise RuntimeError("call reset() before step(), and again after an episode has ended")
        if isinstance(action, np.ndarray) and action.shape == ():
            action = action.item()
        if isinstance(action, (bool, np.bool_)) or not isinstance(action, (int, np.integer)) \
                or not 0 <= int(action) < self.n_keepers:
            raise ValueError(f"action must be an int in [0, {self.n_keepers - 1}] (0 = hold, k = pass to "
                             f"K{{k+1}}), got {action!r}")
        action = int(action)
        k1 = self._decider
        skills = self._skills[k1]
        target = self._order[action] if action > 0 else -1
        takers = range(self.n_keepers, self.n_keepers + self.n_takers)
        elapsed, acting, end, truncated = 0, True, None, False
        while True:
            if acting:
                self._last_action[k1] = self._cycles  # a follow-through kick counts as an action, as in the framework
                command = skills.pass_ball(k1, target) if action > 0 else skills.hold_ball(k1, HOLD_RATIO_KEEPER,
                                                                                            takers)
                end = self._play_cycle(k1, command)
            else:
                end = self._play_cycle(-1, None)
            elapsed += 1
            if end is not None:
                break
            if self._cycles >= self.max_cycles:
                truncated = True
                break
            if acting and action > 0 and skills.world.kickable(k1):
                continue  # follow through with the pass
            acting = False
            decider = self._find_decider()
            if decider >= 0:
                self._decider = decider
                break
        self._done = end is not None or truncated
        obs = self._observe()
        own = self._cycles - self._last_action[self._decider] if self._decider in self._last_action else None
        info = self._info(elapsed, own, end)
        if self.smdp == "keeper":
            elapsed = info["elapsed"] = own or 0
        return obs, elapsed * CYCLE_SECONDS, end is not None, truncated, info

    def render(self):
        if self.render_mode != "rgb_array" or self._sim is None:
            return None
        return draw_field(self._sim, self.region_size, self.n_keepers, self._decider if not self._done else -1)

    def positions(self) -> Positions:
        """The true positions now, the players by role (:class:`Positions`), for pictures and checks; the
        learner sees only the state variables."""
        if self._sim is None:
            raise RuntimeError("call reset() before positions()")
        sim = self._sim
        keepers = np.array([(sim.px[i], sim.py[i]) for i in self._order])
        takers = np.array([(sim.px[j], sim.py[j]) for j in range(self.n_keepers, sim.n)])
        takers = takers[np.argsort(np.hypot(*(takers - keepers[0]).T))]
        return Positions(keepers, takers, np.array([sim.bx, sim.by]))

    # ------------------------------------------------------------------ internals

    def _play_cycle(self, holder: int, command) -> str | None:
        """One cycle: the holder's command, Receive for the other keepers, the taker policy (each player from its own
        view); then the world models catch up and the referee judges."""
        skills, k = self._skills, self.n_keepers
        commands = [command if i == holder else skills[i].receive(i) for i in range(k)]
        commands += [skills[j].taker_command(j) for j in range(k, k + self.n_takers)]
        self._sim.execute(commands)
        if self._world_models is not None:   # say, see or predict, hear (each player hears one teammate a cycle)
            self._world_models.update(commands)
        self._cycles += 1
        return self._referee.judge(self._sim)

    def _find_decider(self) -> int:
        """The keeper closest to the ball among those who see it within kicking distance, or -1."""
        best, best_d = -1, self.params.kickable_area
        hypot, skills = math.hypot, self._skills
        for i in range(self.n_keepers):
            w = skills[i].world
            d = hypot(w.bx - w.px[i], w.by - w.py[i])  # w.ball_distance(i), inline
            if d <= best_d:
                best, best_d = i, d
        return best

    def _observe(self) -> np.ndarray:
        """The deciding keeper's state variables, divided by ``obs_scale`` (the raw ones are kept for ``info``)."""
        if self._models:
            obs, self._order = state_variables(self._models[self._decider], self._decider, self.n_keepers,
                                               self.n_takers, 0.0)
        else:
            obs, self._order = state_variables(self._sim, self._decider, self.n_keepers, self.n_takers,
                                               self.quantize_step)
        self._raw = np.minimum(obs, self._high)
        return self._raw / self.obs_scale if self.scale_obs else self._raw.copy()

    def _info(self, elapsed: int, own: int | None, end: str | None) -> dict[str, Any]:
        info = {"keeper": self._decider, "keepers": list(self._order), "elapsed": elapsed, "keeper_elapsed": own,
                "cycle": self._cycles, "hold_time": self._cycles * CYCLE_SECONDS, "end_cause": end,
                "raw_obs": self._raw}
        if self._done:
            last = self._last_action
            info["final_elapsed"] = [self._cycles - last[k] if k in last else None for k in range(self.n_keepers)]
        return info


def observation_scale(layout: StateLayout, region_size: float) -> np.ndarray:
    """Divisors that bring the state variables to about [0, 1]: powers of two, so that dividing is exact and the
    raw values come back exactly (``obs * scale``).

    Each block gets the power of two nearest (in log scale) to its largest value for players inside the region:
    distances to the centre region_size / sqrt(2) (16 m in a 20 m region), distances between players
    region_size * sqrt(2) (32 m), angles 180 degrees (128 degrees); the scaled values then stay within
    [0, 1.42] inside the region.
    """
    def nearest_power_of_two(x: float) -> float:
        return 2.0 ** round(math.log2(x))

    scale = np.full(layout.size, nearest_power_of_two(region_size * math.sqrt(2.0)), dtype=np.float32)
    scale[layout.keeper_center] = scale[layout.taker_center] = nearest_power_of_two(region_size / math.sqrt(2.0))
    scale[layout.open_angle] = nearest_power_of_two(180.0)
    return scale
