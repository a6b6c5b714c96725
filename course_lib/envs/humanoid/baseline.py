"""The race's two yardsticks: the open-loop "go straight" controller that the humanoid racing thesis compares its
learned policy with, and a hand-written closed-loop steering reference that shows what steering is worth."""

from __future__ import annotations

import numpy as np


class GoStraightPolicy:
    """Always command full speed ahead, ignoring the observation: u = (u_x, 0, 0).

    Because every footstep of the walking engine carries a little placement noise and a per-walk bias, this
    open-loop walk drifts and turns, so on the 18 m race track it sometimes leaves the track before the
    finish.

    It follows the course's policy contract (``course_lib.training.Policy``): ``act(obs, explore=False)``, with
    ``explore`` ignored (a fixed policy); ``batched = True``: given a batch of observations with a leading axis,
    it returns one action per row.

    Its action is the command itself, which is what an environment made with ``normalized_actions=False``
    (the classes' default) takes; for the registered ``course/HumanoidRace-v0``, whose actions are normalized,
    use :meth:`for_env`, which asks the environment for the action of the command.

    Args:
        forward_speed: the constant u_x in m/s (default 0.8, the engine's maximum).
        action_dim: 3 for ``course/HumanoidRace-v0`` (u_x, u_y, u_theta), 1 for
            ``course/HumanoidWalkSpeed-v0``.
    """

    batched = True

    def __init__(self, forward_speed: float = 0.8, action_dim: int = 3) -> None:
        if action_dim not in (1, 3):
            raise ValueError(f"action_dim must be 1 or 3, got {action_dim}")
        self.action = np.zeros(action_dim, dtype=np.float32)
        self.action[0] = forward_speed

    @classmethod
    def for_env(cls, env, forward_speed: float | None = None) -> GoStraightPolicy:
        """The policy for ``env`` (a humanoid task, wrapped or not): its action commands ``forward_speed``
        (default: the engine's maximum u_x) and nothing else, in the environment's action convention."""
        task = env.unwrapped
        command = np.zeros(len(task.command_low))
        command[0] = task.command_high[0] if forward_speed is None else forward_speed
        policy = cls(float(command[0]), len(command))
        policy.action = task.action_for(command)
        return policy

    def act(self, obs: np.ndarray, explore: bool = False) -> np.ndarray:
        """The constant action, whatever the observation: shape ``(action_dim,)`` for one observation (1-D),
        ``(B, action_dim)`` for a batch ``(B, obs_dim)``."""
        obs = np.asarray(obs)
        if obs.ndim not in (1, 2):
            raise ValueError(f"obs must be one observation (obs_dim,) or a batch (B, obs_dim), got shape "
                             f"{obs.shape}")
        return np.tile(self.action, (len(obs), 1)) if obs.ndim == 2 else self.action.copy()


class SteeringPolicy:
    """A hand-written closed-loop reference for the race, not a learned policy: full speed ahead, and turn
    against the heading error and the lateral offset,

        u = (u_x_max, 0, -k_yaw yaw - k_y y), clipped to the engine's limits (u_theta within +-0.8 rad/s).

    A fixed policy of the course's contract (``course_lib.training.Policy``, ``batched = True``): ``act(obs)``
    reads y (index 1) and the yaw (index 3) of one race observation (7,) or a batch (B, 7) and ignores
    ``explore``. Made with :meth:`for_env` it reads the environment's observations as they come (scaled or
    not) and answers in its action convention (normalized or not); made directly, it reads physical
    observations and returns commands, what ``HumanoidRaceEnv()`` takes.

    Args:
        low, high: the command limits (``env.unwrapped.command_low`` and ``command_high``).
        yaw_gain: k_yaw in (rad/s) per rad (default 1.5); lateral_gain: k_y in (rad/s) per m (default 0.8).
    """

    batched = True

    def __init__(self, low, high, yaw_gain: float = 1.5, lateral_gain: float = 0.8) -> None:
        self.low, self.high = np.asarray(low, np.float64), np.asarray(high, np.float64)
        if self.low.shape != (3,) or self.high.shape != (3,):
            raise ValueError(f"low and high must be the race's 3 command limits, got shapes {self.low.shape} and "
                             f"{self.high.shape}")
        self.yaw_gain, self.lateral_gain = float(yaw_gain), float(lateral_gain)
        self._env = None

    @classmethod
    def for_env(cls, env, **gains) -> SteeringPolicy:
        """The policy for a race environment (wrapped or not), in its observation and action conventions."""
        task = env.unwrapped
        policy = cls(task.command_low, task.command_high, **gains)
        policy._env = task
        return policy

    def act(self, obs: np.ndarray, explore: bool = False) -> np.ndarray:
        obs = np.asarray(obs, dtype=np.float64)
        if obs.ndim not in (1, 2) or obs.shape[-1] != 7:
            raise ValueError(f"obs must be one race observation (7,) or a batch (B, 7), got shape {obs.shape}")
        task = self._env
        if task is not None and task.scale_observations:
            obs = task.obs_low + (obs + 1.0) * (task.obs_high - task.obs_low) / 2.0
        y, yaw = obs[..., 1], obs[..., 3]
        turn = -self.yaw_gain * yaw - self.lateral_gain * y
        command = np.clip(np.stack([np.full_like(y, self.high[0]), np.zeros_like(y), turn], axis=-1),
                          self.low, self.high)
        return (command if task is None else task.action_for(command)).astype(np.float32)
