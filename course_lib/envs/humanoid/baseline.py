"""The open-loop "go straight" controller that the humanoid racing thesis compares its learned policy with."""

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
