"""The settings of :class:`course_lib.agents.ddpg.DDPG`: :class:`DDPGConfig`, each option of the agent a field with
its default (the humanoid control thesis' Table A.2; TD3's changes off), checked when it is made."""

from __future__ import annotations

from dataclasses import dataclass

from course_lib.noise import METHODS


@dataclass
class DDPGConfig:
    """Hyper-parameters of :class:`DDPG`; defaults from the thesis' Table A.2 (actor 50-50 and critic 100-100
    from its Figure 5.7).

    Args:
        actor_hidden, critic_hidden: hidden widths (``(50, 50)``, ``(100, 100)``); ``()`` is a linear network.
        actor_frames: 1 (default) for a feed-forward actor; k > 1 for a recurrent actor reading the
            observation as a window of k frames (see :class:`Actor`; the critic stays an MLP on the whole
            window).
        actor_lr, critic_lr: step sizes beta = 1e-4 and alpha = 1e-3.
        optimizer: ``"adam"`` (default) or ``"sgd"`` (plain stochastic gradient descent, for the thesis'
            comparison).
        gamma: discount (0.99); tau: soft-update rate of both target networks (1e-3).
        critic_l2: weight of the critic's L2 penalty (1e-2; the thesis' "critic regularization").
        batch_size: 64; buffer_size: 1e6.
        critic_learning_starts, actor_learning_starts: steps before each network starts learning (1e4 and
        3e4).
        prioritized: proportional prioritised replay (default False) with ``per_alpha`` 0.6,
            ``per_beta_start`` 0.4 annealed to 1 over ``per_beta_steps`` (1e6) steps and ``per_eps`` 1e-6.
        noise: ``"ou"`` (default), ``"gaussian"`` or ``"none"``; ``noise_sigma`` 0.2, ``noise_theta`` 0.15
            (OU), ``noise_dt`` 0.01 (OU; the environment's step in seconds), in units of the action;
            ``noise_method`` ``"exact"`` or ``"euler"`` (OU, see
            :class:`course_lib.noise.OrnsteinUhlenbeckNoise`).
        twin_critics, target_noise, target_noise_clip, policy_delay: TD3's three changes (see the module's
            docstring), off by default: ``twin_critics`` False (True: clipped double Q over two critics),
            ``target_noise`` 0 (the std of target policy smoothing; TD3 uses 0.2) clipped at
            ``target_noise_clip`` (0.5), ``policy_delay`` 1 (TD3: 2 critic steps per actor step).
    """

    actor_hidden: tuple[int, ...] = (50, 50)
    critic_hidden: tuple[int, ...] = (100, 100)
    actor_frames: int = 1
    actor_lr: float = 1e-4
    critic_lr: float = 1e-3
    optimizer: str = "adam"
    gamma: float = 0.99
    tau: float = 1e-3
    critic_l2: float = 1e-2
    batch_size: int = 64
    buffer_size: int = 1_000_000
    critic_learning_starts: int = 10_000
    actor_learning_starts: int = 30_000
    prioritized: bool = False
    per_alpha: float = 0.6
    per_beta_start: float = 0.4
    per_beta_steps: int = 1_000_000
    per_eps: float = 1e-6
    noise: str = "ou"
    noise_sigma: float = 0.2
    noise_theta: float = 0.15
    noise_dt: float = 0.01
    noise_method: str = "exact"
    twin_critics: bool = False
    target_noise: float = 0.0
    target_noise_clip: float = 0.5
    policy_delay: int = 1

    def __post_init__(self) -> None:
        self.actor_hidden = tuple(int(h) for h in self.actor_hidden)
        self.critic_hidden = tuple(int(h) for h in self.critic_hidden)
        choices = (
            ("optimizer", ("adam", "sgd")),
            ("noise", ("ou", "gaussian", "none")),
            ("noise_method", METHODS),
        )
        for name, allowed in choices:
            if getattr(self, name) not in allowed:
                raise ValueError(f"{name} must be one of {allowed}, got {getattr(self, name)!r}")
        for name in ("actor_lr", "critic_lr", "batch_size", "buffer_size", "per_beta_steps"):
            if getattr(self, name) <= 0:
                raise ValueError(f"{name} must be positive, got {getattr(self, name)}")
        if self.policy_delay < 1 or self.target_noise < 0 or self.target_noise_clip < 0:
            raise ValueError(
                f"need policy_delay >= 1, target_noise >= 0 and target_noise_clip >= 0; got "
                f"{self.policy_delay}, {self.target_noise}, {self.target_noise_clip}"
            )
        if not 0.0 <= self.gamma <= 1.0 or not 0.0 < self.tau <= 1.0 or self.critic_l2 < 0:
            raise ValueError(
                f"need gamma in [0, 1], tau in (0, 1] and critic_l2 >= 0; got {self.gamma}, "
                f"{self.tau}, {self.critic_l2}"
            )


__all__ = ["DDPGConfig"]
