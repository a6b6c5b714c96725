"""What the two humanoid tasks share: their configuration, the simulation, seeding, action checks, falls,
pushes and rendering.

:class:`HumanoidTaskConfig` holds the settings both tasks have (episode length, the fall rule, random pushes,
the walking engine and the simulation).
Each task's constructor takes one as ``config=`` next to its own reward and track arguments, for example::

    gym.make("course/HumanoidRace-v0", track_length=10.0,
             config=HumanoidTaskConfig(horizon=1000, push_interval=100, push_force=150.0))

Subclasses of :class:`HumanoidTaskEnv` define the observation, the reward and the task's own terminations; see
:mod:`course_lib.envs.humanoid.walk_speed` and :mod:`course_lib.envs.humanoid.race`.
"""

from __future__ import annotations

import inspect
import math
from collections.abc import Mapping
from dataclasses import dataclass, field
from typing import Any, ClassVar

import gymnasium as gym
import numpy as np
from gymnasium import spaces

from course_lib.envs.humanoid.sim import HumanoidSim, TorsoState
from course_lib.envs.humanoid.walking import WalkingParams

_SIM_ARGUMENTS = sorted(set(inspect.signature(HumanoidSim).parameters) - {"walking"})


@dataclass(frozen=True)
class HumanoidTaskConfig:
    """The settings that both humanoid tasks share, given to either environment as ``config=``.

    | field | default | meaning | default from |
    |---|---|---|---|
    | ``horizon`` | 2000 | episode length in steps; reaching it truncates the episode | the thesis' T |
    | ``fall_height`` | 0.35 | fallen when the torso's centre of mass is below this (m) | the thesis, scaled |
    | ``push_interval`` | None | steps between random pushes; None: never | the course |
    | ``push_force`` | 0.0 | horizontal force of a push (N), in a random direction | the course |
    | ``push_duration`` | 0.1 | how long a push lasts (s) | the course |
    | ``walking`` | None | the walking engine's parameters; None: the task's default | :class:`WalkingParams` |
    | ``sim_kwargs`` | {} | further arguments of :class:`HumanoidSim` (substeps, friction, ...) | |

    The thesis is Muzio, *Deep Reinforcement Learning Applied to Humanoid Robots* (bachelor's thesis, ITA,
    2017).
    Its episodes last T = 2000 steps (sections 5.5.1 and 5.5.2, Table A.1), and its Nao has fallen when its
    centre of mass is below z = 0.2 m.
    The course's robot is about twice a Nao's size, with its torso's centre of mass at 0.59 m when standing,
    so the course's fall height is 0.35 m.
    The task's default engine is the current ``WalkingParams()`` for the race and the engine's first version for
    the warm-up task (see :meth:`HumanoidTaskEnv.default_walking`).
    Pushes are the course's own test of balance (an external force can make the robot fall); they are off by
    default.
    A field of the wrong type or out of range raises ``TypeError`` or ``ValueError`` when the config is made.
    Change single fields of a config with ``dataclasses.replace(config, horizon=500)``.
    """

    horizon: int = 2000
    fall_height: float = 0.35
    push_interval: int | None = None
    push_force: float = 0.0
    push_duration: float = 0.1
    walking: WalkingParams | None = None
    sim_kwargs: Mapping[str, Any] = field(default_factory=dict)

    def __post_init__(self) -> None:
        if not _is_int(self.horizon) or self.horizon < 1:
            raise ValueError(f"HumanoidTaskConfig.horizon must be an int >= 1 (steps), got {self.horizon!r}")
        if not _is_number(self.fall_height) or not self.fall_height > 0:
            raise ValueError(f"HumanoidTaskConfig.fall_height must be a number > 0 (metres), got "
                             f"{self.fall_height!r}")
        if self.push_interval is not None and (not _is_int(self.push_interval) or self.push_interval < 1):
            raise ValueError(f"HumanoidTaskConfig.push_interval must be None or an int >= 1 (steps), got "
                             f"{self.push_interval!r}")
        if not _is_number(self.push_force) or self.push_force < 0:
            raise ValueError(f"HumanoidTaskConfig.push_force must be a number >= 0 (newtons), got "
                             f"{self.push_force!r}")
        if not _is_number(self.push_duration) or not self.push_duration > 0:
            raise ValueError(f"HumanoidTaskConfig.push_duration must be a number > 0 (seconds), got "
                             f"{self.push_duration!r}")
        if self.walking is not None and not isinstance(self.walking, WalkingParams):
            raise TypeError(f"HumanoidTaskConfig.walking must be None or a WalkingParams, got "
                            f"{type(self.walking).__name__}")
        if not isinstance(self.sim_kwargs, Mapping):
            raise TypeError(f"HumanoidTaskConfig.sim_kwargs must be a mapping of HumanoidSim arguments, got "
                            f"{type(self.sim_kwargs).__name__}")
        unknown = sorted(set(self.sim_kwargs) - set(_SIM_ARGUMENTS))
        if unknown:
            raise ValueError(f"HumanoidTaskConfig.sim_kwargs has unknown HumanoidSim arguments {unknown}; "
                             f"expected some of {_SIM_ARGUMENTS} (the walking engine's go in walking=)")
        # A copy, so that later edits of the caller's dict cannot reach an environment made from this config.
        object.__setattr__(self, "sim_kwargs", dict(self.sim_kwargs))


def command_from_action(action: Any, low: Any, high: Any) -> np.ndarray:
    """The command of a normalized action: clip a to [-1, 1], then map it affinely onto [low, high],

        u = low + (a + 1) (high - low) / 2   (a = -1 gives low, a = 0 the midpoint, a = +1 high),

    elementwise (a may be one action or a batch with the axes last). Float64."""
    a = np.clip(np.asarray(action, dtype=np.float64), -1.0, 1.0)
    low, high = np.asarray(low, dtype=np.float64), np.asarray(high, dtype=np.float64)
    return low + (a + 1.0) * (high - low) / 2.0


def _is_int(value: Any) -> bool:
    return isinstance(value, (int, np.integer)) and not isinstance(value, (bool, np.bool_))


def _is_number(value: Any) -> bool:
    if isinstance(value, (bool, np.bool_)):
        return False
    return isinstance(value, (int, float, np.integer, np.floating)) and math.isfinite(value)


class HumanoidTaskEnv(gym.Env):
    """Base class: one :class:`HumanoidSim` per environment, stepped once per ``env.step``.

    Actions. The walking engine takes commands in physical units, bounded by ``command_low`` and
    ``command_high`` (the engine's ``limits``). With ``normalized_actions=False`` the action *is* the command
    and the action space has those bounds; with ``normalized_actions=True`` the action space is [-1, 1] per
    axis and an action a maps affinely onto the limits,

        u = low + (a + 1) (high - low) / 2,   so a = -1 gives low, a = +1 gives high

    (the limits are asymmetric, so a = 0 is their midpoint, not u = 0). An action outside the action space is
    clipped to it, as the walking engine clips its commands; with ``strict=True`` it raises ``ValueError``
    instead. An action of the wrong shape or not finite always raises ``ValueError``.

    Observations. Each task states finite bounds ``obs_low`` and ``obs_high`` (chosen wide enough that an
    episode stays inside them; an observation is clipped to them all the same, so the space never lies). With
    ``scale_observations=True`` each observation o is mapped affinely from its bounds to [-1, 1],
    o' = 2 (o - low) / (high - low) - 1, and the observation space is [-1, 1] per axis.

    Args:
        strict: raise on actions outside the action space instead of clipping them (default False).
        normalized_actions: actions in [-1, 1] mapped onto the command limits (default False: actions are the
            commands themselves).
        scale_observations: observations mapped from their bounds to [-1, 1] (default False).
        config: the shared settings (default ``HumanoidTaskConfig()``); see :class:`HumanoidTaskConfig`.
        render_mode: None or ``"rgb_array"`` (a chase-camera image from :meth:`render`).
    """

    metadata: ClassVar[dict[str, Any]] = {"render_modes": ["rgb_array"], "render_fps": 1 / 0.016}
    command_low: np.ndarray
    command_high: np.ndarray
    obs_low: np.ndarray
    obs_high: np.ndarray

    def __init__(self, *, strict: bool = False, normalized_actions: bool = False, scale_observations: bool = False,
                 config: HumanoidTaskConfig | None = None, render_mode: str | None = None) -> None:
        if render_mode not in (None, "rgb_array"):
            raise ValueError(f"render_mode must be None or 'rgb_array', got {render_mode!r}")
        for name, flag in (("strict", strict), ("normalized_actions", normalized_actions),
                           ("scale_observations", scale_observations)):
            if not isinstance(flag, (bool, np.bool_)):
                raise TypeError(f"{name} must be True or False, got {flag!r}")
        if config is None:
            config = HumanoidTaskConfig()
        elif not isinstance(config, HumanoidTaskConfig):
            raise TypeError(f"config must be a HumanoidTaskConfig, e.g. HumanoidTaskConfig(horizon=500), got "
                            f"{type(config).__name__}")
        self.render_mode = render_mode
        self.config = config
        self.strict, self.normalized_actions = bool(strict), bool(normalized_actions)
        self.scale_observations = bool(scale_observations)
        self.sim = HumanoidSim(config.walking or self.default_walking(), **config.sim_kwargs)
        self.dt = self.sim.dt
        self.steps = 0

    def _make_spaces(self, command_axes: list[int], obs_low: np.ndarray, obs_high: np.ndarray) -> None:
        """Set the command limits of the walking-engine axes ``command_axes`` (0: u_x, 1: u_y, 2: u_theta), the
        observation bounds, and the two spaces they imply."""
        limits = self.sim.engine.params.limits
        self.command_low = np.array([limits[i][0] for i in command_axes], dtype=np.float64)
        self.command_high = np.array([limits[i][1] for i in command_axes], dtype=np.float64)
        if self.normalized_actions:
            self._action_low, self._action_high = -np.ones(len(command_axes)), np.ones(len(command_axes))
        else:
            self._action_low, self._action_high = self.command_low, self.command_high
        self.action_space = spaces.Box(self._action_low.astype(np.float32), self._action_high.astype(np.float32),
                                       dtype=np.float32)
        self.obs_low, self.obs_high = np.asarray(obs_low, np.float64), np.asarray(obs_high, np.float64)
        if self.scale_observations:
            ones = np.ones(len(self.obs_low), dtype=np.float32)
            self.observation_space = spaces.Box(-ones, ones, dtype=np.float32)
        else:
            self.observation_space = spaces.Box(self.obs_low.astype(np.float32), self.obs_high.astype(np.float32),
                                                dtype=np.float32)

    # --- for subclasses ---------------------------------------------------------------------------------
    @staticmethod
    def default_walking() -> WalkingParams:
        """The walking engine a task uses when its config leaves ``walking`` None: the current engine."""
        return WalkingParams()

    def _command(self, command: np.ndarray) -> np.ndarray:
        """The walking command (u_x, u_y, u_theta) for the task's commanded axes (already within limits)."""
        raise NotImplementedError

    def _observe(self, state: TorsoState) -> np.ndarray:
        """The task's observation in physical units (float64), before clipping and scaling."""
        raise NotImplementedError

    def _reward(self, state: TorsoState, command: np.ndarray,
                fell: bool) -> tuple[float, bool, dict[str, Any]]:
        """(reward, task-terminated, info) for the step that reached ``state``; info holds ``reward_terms``."""
        raise NotImplementedError

    # --- gymnasium API ----------------------------------------------------------------------------------
    def reset(self, *, seed: int | None = None, options: dict[str, Any] | None = None):
        super().reset(seed=seed)
        self.steps = 0
        state = self.sim.reset(rng=self.np_random)
        return self.observation(state), self._info(state)

    def command_for(self, action: Any) -> np.ndarray:
        """The command (physical units, the task's axes) that ``action`` gives: checked, clipped to the action
        space (or a ValueError if ``strict``) and, with ``normalized_actions``, mapped onto the limits."""
        a = np.asarray(action, dtype=np.float64)
        shape = self.action_space.shape
        if a.shape != shape:
            raise ValueError(f"action must have shape {shape}, got {a.shape}")
        if not np.all(np.isfinite(a)):
            raise ValueError(f"action must be finite, got {a}")
        low, high = self._action_low, self._action_high
        if self.strict and (np.any(a < low - 1e-6) or np.any(a > high + 1e-6)):
            raise ValueError(f"action must lie in [{low}, {high}] (strict=True), got {a}")
        if self.normalized_actions:
            return command_from_action(a, self.command_low, self.command_high)
        return np.clip(a, low, high)

    def action_for(self, command: Any) -> np.ndarray:
        """The action (float32, in the action space) that gives ``command``: the inverse of :meth:`command_for`
        on the limits; a command outside them is clipped first."""
        u = np.clip(np.asarray(command, dtype=np.float64), self.command_low, self.command_high)
        if self.normalized_actions:
            u = 2.0 * (u - self.command_low) / (self.command_high - self.command_low) - 1.0
        return u.astype(np.float32)

    def observation(self, state: TorsoState) -> np.ndarray:
        """The observation of ``state``: the task's variables clipped to their bounds and, with
        ``scale_observations``, mapped to [-1, 1]."""
        o = np.clip(self._observe(state), self.obs_low, self.obs_high)
        if self.scale_observations:
            o = 2.0 * (o - self.obs_low) / (self.obs_high - self.obs_low) - 1.0
        return o.astype(np.float32)

    def step(self, action: Any):
        if self.sim.state is None:
            raise RuntimeError("call reset() before step()")
        command = self._command(self.command_for(action))
        config = self.config
        if config.push_interval is not None and self.steps > 0 and self.steps % config.push_interval == 0:
            angle = self.np_random.uniform(-np.pi, np.pi)
            force = (config.push_force * np.cos(angle), config.push_force * np.sin(angle), 0.0)
            self.push(force, config.push_duration)
        state = self.sim.step(command)
        self.steps += 1
        fell = bool(state.position[2] < config.fall_height)
        reward, task_done, info = self._reward(state, command, fell)
        info.update(self._info(state))
        info["fell"] = fell
        truncated = self.steps >= config.horizon and not (fell or task_done)
        return self.observation(state), float(reward), bool(fell or task_done), bool(truncated), info

    def push(self, force: tuple[float, float, float], duration: float) -> None:
        """Push the torso with ``force`` (N, world frame) for ``duration`` seconds from the next step on."""
        self.sim.push(force, duration)

    def _info(self, state: TorsoState) -> dict[str, Any]:
        return {"position": state.position.copy(), "yaw": state.yaw, "velocity": state.velocity.copy(),
                "tilt": state.tilt}

    def render(self):
        if self.render_mode == "rgb_array":
            return self.sim.render()
        return None

    def close(self) -> None:
        self.sim.close()
