"""The settings of :class:`course_lib.agents.dqn.DQN`: :class:`DQNConfig`, each option of the agent a field with
its default (Mnih et al. 2015's agent where the course's small tasks allow), checked when it is made."""

from __future__ import annotations

from dataclasses import dataclass


@dataclass
class DQNConfig:
    """Hyper-parameters of :class:`DQN`. Defaults follow Mnih et al. (2015) in spirit, at small-task sizes.

    Network and optimisation:
        hidden: hidden layer widths of the MLP (default ``(64, 64)``).
        dueling: dueling head ``Q = V + A - mean A`` (default False).
        optimizer: ``"adam"`` (default), ``"rmsprop"`` or ``"centered_rmsprop"``. The 2015 agent used the
            centered ("DeepMind") RMSProp; torch adds ``optimizer_eps`` outside the square root.
        learning_rate: step size (default 1e-3).
        optimizer_eps: the optimiser's numerical-stability constant (default 1e-8).
        rmsprop_rho: decay of RMSProp's moving averages (default 0.95).
        loss: ``"huber"`` (default; quadratic for |error| < 1, linear beyond: the paper's error clipping) or
            ``"mse"``.
        max_grad_norm: clip the gradient's global norm to this value, or None (default) for no clipping.

    Returns and targets:
        gamma: discount factor (default 0.99).
        n_step: number of rewards summed before bootstrapping (default 1).
        double: Double DQN target (default False).
        target_update: ``"hard"`` (default), ``"soft"`` or ``"none"``.
        target_update_interval: C, gradient steps between hard copies (default 500).
        tau: soft-update rate (default 0.005).

    Replay:
        replay: use a replay memory (default True). Without it each update uses only the transitions added
            since the previous update (the latest step of each environment), then forgets them.
        buffer_size: replay capacity N (default 100 000).
        batch_size: minibatch size (default 64).
        learning_starts: environment steps collected before the first update (default 1000).
        train_freq: environment steps between two learning phases (default 1).
        gradient_steps: gradient steps per learning phase (default 1); ``gradient_steps / train_freq`` is the
            number of updates per environment step.
        prioritized: proportional prioritised replay (default False), with ``per_alpha`` (0.6),
            ``per_beta_start`` (0.4, annealed linearly to 1 over ``per_beta_steps`` = 100 000 environment
            steps) and ``per_eps`` (1e-6).

    Exploration:
        epsilon_schedule: ``"linear"`` (default), ``"exponential"`` or ``"constant"``.
        epsilon_start, epsilon_end: initial and final epsilon (defaults 1.0 and 0.05).
        epsilon_steps: the schedule's time scale in environment steps (default 10 000): the step at which the
            linear schedule reaches ``epsilon_end``, or the exponential schedule's decay constant.
        random_warmup: act uniformly at random for the first ``learning_starts`` steps, then follow the
            schedule from where it has got to (Stable-Baselines3's behaviour); default False, epsilon-greedy
            from the first step.
    """

    hidden: tuple[int, ...] = (64, 64)
    dueling: bool = False
    optimizer: str = "adam"
    learning_rate: float = 1e-3
    optimizer_eps: float = 1e-8
    rmsprop_rho: float = 0.95
    loss: str = "huber"
    max_grad_norm: float | None = None
    gamma: float = 0.99
    n_step: int = 1
    double: bool = False
    target_update: str = "hard"
    target_update_interval: int = 500
    tau: float = 0.005
    replay: bool = True
    buffer_size: int = 100_000
    batch_size: int = 64
    learning_starts: int = 1000
    train_freq: int = 1
    gradient_steps: int = 1
    prioritized: bool = False
    per_alpha: float = 0.6
    per_beta_start: float = 0.4
    per_beta_steps: int = 100_000
    per_eps: float = 1e-6
    epsilon_schedule: str = "linear"
    epsilon_start: float = 1.0
    epsilon_end: float = 0.05
    epsilon_steps: int = 10_000
    random_warmup: bool = False

    def __post_init__(self) -> None:
        self.hidden = tuple(int(h) for h in self.hidden)
        choices = {
            "optimizer": ("adam", "rmsprop", "centered_rmsprop"),
            "loss": ("huber", "mse"),
            "target_update": ("hard", "soft", "none"),
            "epsilon_schedule": ("linear", "exponential", "constant"),
        }
        for name, allowed in choices.items():
            if getattr(self, name) not in allowed:
                raise ValueError(f"{name} must be one of {allowed}, got {getattr(self, name)!r}")
        positive = (
            "learning_rate",
            "buffer_size",
            "batch_size",
            "train_freq",
            "gradient_steps",
            "n_step",
            "target_update_interval",
            "per_beta_steps",
        )
        for name in positive:
            if getattr(self, name) <= 0:
                raise ValueError(f"{name} must be positive, got {getattr(self, name)}")
        if not 0.0 <= self.gamma <= 1.0 or not 0.0 < self.tau <= 1.0:
            raise ValueError(
                f"need gamma in [0, 1] and tau in (0, 1], got gamma={self.gamma}, tau={self.tau}"
            )
        if self.double and self.target_update == "none":
            raise ValueError(
                "double=True needs a target network: with target_update='none' it equals plain DQN"
            )
        if self.prioritized and not self.replay:
            raise ValueError("prioritized=True needs replay=True")


__all__ = ["DQNConfig"]
