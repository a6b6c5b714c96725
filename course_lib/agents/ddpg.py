"""Deep Deterministic Policy Gradient (Lillicrap et al. 2016, "Continuous control with deep reinforcement
learning"), as in Algorithm 5 and Table A.2 of the humanoid control thesis (Silvestr Stanko, bachelor's thesis
"Neural networks for humanoid robot control", Czech Technical University in Prague, 2016; 003 in the course's
references).

The whole algorithm, read top to bottom:

1. act with the deterministic actor plus exploration noise, ``a_t = mu(s_t | theta^mu) + N_t``, clipped to the
   bounds (:meth:`DDPG.act`; Ornstein-Uhlenbeck, Gaussian or no noise from :mod:`course_lib.noise`);
2. store the transition in the replay memory (uniform, or proportional prioritised on a sum tree);
3. once ``critic_learning_starts`` steps are stored, every step: draw a minibatch and move the critic towards

   .. math:: y_i = r_i + \\gamma^{k_i} (1 - \\text{terminated}_i) \\, Q'(s'_i, \\mu'(s'_i)), \\qquad
             L_Q = \\frac{1}{N} \\sum_i w_i (y_i - Q(s_i, a_i))^2 + \\lambda_{L2} \\overline{W_Q^2}

   (:func:`critic_target`, :func:`critic_loss`); a terminal state is grounded (value 0), a time-limit
   truncation still bootstraps;
4. once ``actor_learning_starts`` steps are stored, move the actor up the critic on the same minibatch,
   :math:`\\nabla_{\\theta^\\mu} J \\approx \\frac1N \\sum_i w_i \\nabla_a Q(s_i, a)|_{a = \\mu(s_i)}
   \\nabla_{\\theta^\\mu} \\mu(s_i)` (:func:`actor_loss`: the loss ``-mean_i w_i Q(s_i, mu(s_i))`` has this
   gradient);
5. soft-update both target networks, ``theta' <- tau theta + (1 - tau) theta'``
   (:func:`course_lib.nets.update_target` with ``tau``).

``w_i`` are the prioritised-replay importance weights (all 1 with uniform replay); the actor uses the same
batch and weights as the critic, as in the thesis.

**TD3** (Fujimoto, van Hoof & Meger 2018, "Addressing function approximation error in actor-critic methods")
is DDPG with three changes against the critic's overestimation, each a :class:`DDPGConfig` field
(:mod:`course_lib.agents.ddpg_config`) that is off by default (so that the defaults are DDPG exactly):

- *clipped double Q* (``twin_critics``): two critics learn towards one target that takes the smaller of the two
  target critics, ``y = r + gamma^k (1 - terminated) min_j Q'_j(s', a')`` (:func:`clipped_double_q`); the actor
  climbs the first critic;
- *target policy smoothing* (``target_noise``, ``target_noise_clip``): the target's action is the target
  actor's plus clipped Gaussian noise, ``a' = clip(mu'(s') + clip(eps, -c, c), low, high)``,
  ``eps ~ N(0, target_noise^2)`` (:func:`smoothed_target_action`), so that a narrow peak of Q' is not
  exploited;
- *delayed actor updates* (``policy_delay`` = d): the actor and both target networks move once every d
  critic steps.
"""

from __future__ import annotations

import copy
from typing import Sequence

import numpy as np
import torch
from torch import nn

from course_lib.agents.ddpg_config import DDPGConfig
from course_lib.nets import RecurrentNet, mlp, update_target
from course_lib.noise import GaussianNoise, OrnsteinUhlenbeckNoise
from course_lib.replay import PrioritizedReplayBuffer, ReplayBuffer
from course_lib.schedules import linear_schedule
from course_lib.checkpoints import Checkpointed
from course_lib.contract import Transition, obs_batch, with_overrides

CHECKPOINT_FORMAT = "course_lib.ddpg/2"


# ------------------------------------------------------------------------------------------------------------
# The equations, as functions


def critic_target(
    rewards: torch.Tensor, next_q: torch.Tensor, terminated: torch.Tensor, gamma: float | torch.Tensor
) -> torch.Tensor:
    """The critic's regression target :math:`y = r + \\gamma (1 - \\text{terminated}) Q'(s', \\mu'(s'))`.

    Args:
        rewards: shape ``(B,)``.
        next_q: ``Q'(s', mu'(s'))`` from the target critic and target actor, shape ``(B,)``.
        terminated: 1 where ``s'`` is terminal (a truncation is not), shape ``(B,)``.
        gamma: the discount, or per-transition discounts ``gamma ** elapsed`` of shape ``(B,)``.
    """
    return rewards + gamma * (1.0 - terminated.to(rewards.dtype)) * next_q


def clipped_double_q(next_q1: torch.Tensor, next_q2: torch.Tensor) -> torch.Tensor:
    """TD3's clipped double Q: :math:`\\min(Q'_1(s', a'), Q'_2(s', a'))`, elementwise, shape ``(B,)``."""
    return torch.minimum(next_q1, next_q2)


def smoothed_target_action(
    target_action: torch.Tensor,
    std: float,
    clip: float,
    low: torch.Tensor,
    high: torch.Tensor,
    generator: torch.Generator | None = None,
) -> torch.Tensor:
    """TD3's target policy smoothing: :math:`a' = \\mathrm{clip}(\\mu'(s') + \\mathrm{clip}(\\epsilon, -c, c),
    \\text{low}, \\text{high})` with :math:`\\epsilon \\sim N(0, \\text{std}^2)` drawn per element from
    ``generator``; ``target_action`` has shape ``(B, action_dim)``."""
    eps = torch.randn(target_action.shape, generator=generator, dtype=target_action.dtype) * std
    return torch.clamp(target_action + eps.clamp(-clip, clip), low, high)


def critic_loss(q: torch.Tensor, targets: torch.Tensor, weights: torch.Tensor | None = None) -> torch.Tensor:
    """The (importance-weighted) squared TD error :math:`\\frac1N \\sum_i w_i (y_i - Q(s_i, a_i))^2`."""
    squared = (targets - q).pow(2)
    return squared.mean() if weights is None else (weights * squared).mean()


def actor_loss(q_of_actor: torch.Tensor, weights: torch.Tensor | None = None) -> torch.Tensor:
    """``-mean_i w_i Q(s_i, mu(s_i))``: descending it moves the actor along the deterministic policy gradient
    :math:`\\nabla_a Q(s, a)|_{a = \\mu(s)} \\nabla_\\theta \\mu(s)` (Silver et al. 2014)."""
    return -(q_of_actor.mean() if weights is None else (weights * q_of_actor).mean())


def l2_penalty(net: nn.Module) -> torch.Tensor:
    """The mean squared weight of ``net``'s weight matrices (biases excluded), :math:`\\frac1n \\sum_j w_j^2`.

    Times ``critic_l2`` it is the critic's regularisation of the thesis' Table A.2, whose value 1e-2 "is
    divided between [the] critic's parameters": the course reads that as one coefficient spread over the ``n``
    weights, rather than Lillicrap et al.'s weight decay of 1e-2 on each weight, which at the thesis' reward
    scale (a few hundredths per step) would outweigh the TD error.
    """
    weights = [layer.weight for layer in net.modules() if isinstance(layer, nn.Linear)]
    return sum(w.pow(2).sum() for w in weights) / sum(w.numel() for w in weights)


# ------------------------------------------------------------------------------------------------------------
# The networks


class Actor(nn.Module):
    """``mu(s)``: an MLP with ReLU hidden units and a tanh output scaled to the action bounds,
    ``a = low + (tanh(x) + 1) (high - low) / 2``.

    With ``frames`` = k > 1 the observation is a window of k frames (oldest first) and the network is a
    :class:`~course_lib.nets.RecurrentNet`: a GRU of ``hidden[0]`` units over the frames, then the MLP head
    (the thesis' recurrent actor, BPTT over k steps).
    """

    def __init__(
        self,
        obs_dim: int,
        action_low: Sequence[float],
        action_high: Sequence[float],
        hidden: Sequence[int] = (50, 50),
        frames: int = 1,
    ):
        super().__init__()
        low, high = (
            np.asarray(action_low, np.float32).reshape(-1),
            np.asarray(action_high, np.float32).reshape(-1),
        )
        if (
            low.shape != high.shape
            or not np.all(low < high)
            or not np.all(np.isfinite(low) & np.isfinite(high))
        ):
            raise ValueError(f"need finite action bounds with low < high, got {low} and {high}")
        if frames < 1 or obs_dim % frames:
            raise ValueError(f"frames must be a positive divisor of obs_dim {obs_dim}, got {frames}")
        self.obs_dim = int(obs_dim)
        self.register_buffer("low", torch.from_numpy(low))
        self.register_buffer("high", torch.from_numpy(high))
        if frames == 1:
            self.net = mlp([obs_dim, *hidden, len(low)], output_activation=nn.Tanh)
            _small_last_layer(self.net)
        else:
            self.net = RecurrentNet(obs_dim // frames, frames, hidden, len(low), output_activation=nn.Tanh)
            _small_last_layer(self.net.head)

    def forward(self, obs: torch.Tensor) -> torch.Tensor:
        return self.low + (self.net(obs) + 1.0) * (self.high - self.low) / 2.0


class Critic(nn.Module):
    """``Q(s, a)``: an MLP with ReLU hidden units on the concatenated observation and action, output
    ``(B,)``."""

    def __init__(self, obs_dim: int, action_dim: int, hidden: Sequence[int] = (100, 100)):
        super().__init__()
        self.net = mlp([obs_dim + action_dim, *hidden, 1])
        _small_last_layer(self.net)

    def forward(self, obs: torch.Tensor, actions: torch.Tensor) -> torch.Tensor:
        return self.net(torch.cat([obs, actions], dim=-1)).squeeze(-1)


# ------------------------------------------------------------------------------------------------------------
# The agent


class DDPG(Checkpointed):
    """DDPG with the options of :class:`DDPGConfig`, for flat observations and a continuous (Box) action.

    An :class:`~course_lib.training.Agent`: train it with :func:`course_lib.training.train` (one gradient step
    of each network per environment step once its learning has started), or drive it by hand.

    Args:
        obs_dim: length of the observation vector.
        action_low, action_high: the action bounds (the environment's ``action_space.low`` and ``.high``).
        config: a :class:`DDPGConfig`; keyword ``overrides`` replace single fields of it.
        seed: seeds the initialisation, the noise and the replay sampling (no global random state is used).

    ``save``, ``load`` and ``from_checkpoint`` come from :class:`~course_lib.checkpoints.Checkpointed` (the
    networks, both optimisers and the counters; not the replay memory).
    """

    batched = True
    checkpoint_format = CHECKPOINT_FORMAT
    config_class = DDPGConfig
    checkpoint_parts = ("actor", "critic", "actor_target", "critic_target", "actor_optimizer", "critic_optimizer",
                        "critic2", "critic2_target")
    checkpoint_counters = ("env_steps", "critic_updates", "actor_updates")

    def __init__(
        self,
        obs_dim: int,
        action_low,
        action_high,
        config: DDPGConfig | None = None,
        seed: int = 0,
        **overrides,
    ):
        self.config = cfg = with_overrides(DDPGConfig, config, overrides)
        self.obs_dim, self.seed = int(obs_dim), int(seed)
        self.rng = np.random.default_rng(seed)
        with torch.random.fork_rng(devices=[]):  # seeded initialisation that leaves torch's global RNG alone
            torch.manual_seed(seed)
            self.actor = Actor(obs_dim, action_low, action_high, cfg.actor_hidden, cfg.actor_frames)
            self.critic = Critic(obs_dim, len(self.actor.low), cfg.critic_hidden)
            # TD3's second critic, drawn after the others so that they are DDPG's own
            self.critic2 = Critic(obs_dim, len(self.actor.low), cfg.critic_hidden) if cfg.twin_critics else None
        self.action_dim = len(self.actor.low)
        self.actor_target = copy.deepcopy(self.actor).requires_grad_(False)
        self.critic_target = copy.deepcopy(self.critic).requires_grad_(False)
        self.critic2_target = None if self.critic2 is None else copy.deepcopy(self.critic2).requires_grad_(False)
        make = torch.optim.Adam if cfg.optimizer == "adam" else torch.optim.SGD
        self.actor_optimizer = make(self.actor.parameters(), lr=cfg.actor_lr)
        self.critic_optimizer = make(
            [p for net in self.critics() for p in net.parameters()], lr=cfg.critic_lr
        )
        # target policy smoothing's own generator, so that it leaves the noise and the replay sampling alone
        self.target_noise_generator = torch.Generator().manual_seed(self.seed)
        buffer_kwargs = dict(
            obs_shape=(self.obs_dim,), action_shape=(self.action_dim,), action_dtype=np.float32, seed=self.rng
        )
        if cfg.prioritized:
            self.buffer: ReplayBuffer = PrioritizedReplayBuffer(
                cfg.buffer_size, alpha=cfg.per_alpha, eps=cfg.per_eps, **buffer_kwargs
            )
        else:
            self.buffer = ReplayBuffer(cfg.buffer_size, **buffer_kwargs)
        self.noise: OrnsteinUhlenbeckNoise | GaussianNoise | None = None
        self.env_steps, self.critic_updates, self.actor_updates = 0, 0, 0
        self._due = 0

    def critics(self) -> list[Critic]:
        """The online critics: DDPG's one, and TD3's second with ``twin_critics``."""
        return [self.critic] if self.critic2 is None else [self.critic, self.critic2]

    # -- acting ----------------------------------------------------------------------------------------------

    def act(self, obs: np.ndarray, explore: bool = False) -> np.ndarray:
        """``mu(s)``, plus the exploration noise when ``explore=True``, clipped to the bounds; one observation
        or a batch ``(B, obs_dim)`` (one noise process per row)."""
        single = np.ndim(obs) == 1
        batch = obs_batch(obs, self.obs_dim)
        with torch.no_grad():
            actions = self.actor(torch.from_numpy(batch)).numpy()
        if explore and self.config.noise != "none":
            actions = np.clip(
                actions + self._noise(batch.shape[0]).sample(),
                self.actor.low.numpy(),
                self.actor.high.numpy(),
            ).astype(np.float32)
        return actions[0] if single else actions

    def q_values(self, obs: np.ndarray, actions: np.ndarray) -> np.ndarray:
        """The critic's ``Q(s, a)`` for a batch (the diagnostic of a critic that diverges)."""
        with torch.no_grad():
            return self.critic(
                torch.from_numpy(obs_batch(obs, self.obs_dim)),
                torch.as_tensor(np.asarray(actions, np.float32)).reshape(-1, self.action_dim),
            ).numpy()

    def _noise(self, rows: int) -> OrnsteinUhlenbeckNoise | GaussianNoise:
        cfg = self.config
        if self.noise is None or self.noise.shape[0] != rows:
            if cfg.noise == "ou":
                self.noise = OrnsteinUhlenbeckNoise(
                    self.action_dim,
                    rows,
                    cfg.noise_theta,
                    cfg.noise_sigma,
                    dt=cfg.noise_dt,
                    method=cfg.noise_method,
                    seed=self.rng,
                )
            else:
                self.noise = GaussianNoise(self.action_dim, rows, cfg.noise_sigma, seed=self.rng)
        return self.noise

    # -- learning --------------------------------------------------------------------------------------------

    def observe(self, transition: Transition) -> None:
        """Store one step of ``B`` environments in the replay memory and restart the noise of the rows whose
        episode ended."""
        obs, next_obs = obs_batch(transition.obs, self.obs_dim), obs_batch(transition.next_obs, self.obs_dim)
        k = obs.shape[0]
        rows = np.ones(k, bool) if transition.valid is None else np.asarray(transition.valid, bool)
        action = np.asarray(transition.action, np.float32).reshape(k, self.action_dim)
        reward, terminated, truncated = (
            np.asarray(x).reshape(k) for x in (transition.reward, transition.terminated, transition.truncated)
        )
        elapsed = np.broadcast_to(np.asarray(transition.elapsed, np.float32), (k,))
        if rows.any():
            self.buffer.add(
                obs[rows],
                action[rows],
                reward[rows],
                next_obs[rows],
                terminated[rows],
                truncated[rows],
                elapsed[rows],
            )
        if self.noise is not None and self.noise.shape[0] == k:
            self.noise.reset(rows & (terminated | truncated))
        before = self.env_steps
        self.env_steps += int(rows.sum())
        self._due += max(0, self.env_steps - max(before, self.config.critic_learning_starts - 1))

    def update(self) -> dict[str, float] | None:
        """One critic step (and, once the actor's learning has started, one actor step) per environment step
        since the last call; returns their mean losses, or None before the critic starts learning."""
        due, self._due = self._due, 0
        if due <= 0:
            return None
        stats = [self.learn() for _ in range(due)]
        return {key: float(np.mean([s[key] for s in stats if key in s])) for key in stats[-1]}

    def learn(self) -> dict[str, float]:
        """One minibatch: a critic step, an actor step once ``actor_learning_starts`` is reached, soft
        updates."""
        cfg = self.config
        if cfg.prioritized:
            beta = linear_schedule(self.env_steps, cfg.per_beta_start, 1.0, cfg.per_beta_steps)
            batch = self.buffer.sample(cfg.batch_size, beta)
        else:
            batch = self.buffer.sample(cfg.batch_size)
        data = batch.as_tensors()
        weights = data["weights"] if cfg.prioritized else None
        stats = self.critic_step(data, weights)
        if self.critic_updates % cfg.policy_delay:  # TD3's delay: actor and targets wait for the d-th step
            return stats
        if self.env_steps >= cfg.actor_learning_starts:
            stats["actor_loss"] = self.actor_step(data, weights)
        update_target(self.critic, self.critic_target, cfg.tau)
        if self.critic2 is not None:
            update_target(self.critic2, self.critic2_target, cfg.tau)
        update_target(self.actor, self.actor_target, cfg.tau)
        return stats

    def critic_step(self, data: dict[str, torch.Tensor], weights: torch.Tensor | None) -> dict[str, float]:
        """One gradient step of the critic (both critics with ``twin_critics``) towards :func:`critic_target`;
        updates the priorities under PER (from the first critic's errors)."""
        cfg = self.config
        with torch.no_grad():
            next_action = self.actor_target(data["next_obs"])
            if cfg.target_noise > 0:
                next_action = smoothed_target_action(next_action, cfg.target_noise, cfg.target_noise_clip,
                                                     self.actor.low, self.actor.high, self.target_noise_generator)
            next_q = self.critic_target(data["next_obs"], next_action)
            if self.critic2_target is not None:
                next_q = clipped_double_q(next_q, self.critic2_target(data["next_obs"], next_action))
            y = critic_target(data["rewards"], next_q, data["terminated"], cfg.gamma ** data["elapsed"])
        q = self.critic(data["obs"], data["actions"])
        loss = critic_loss(q, y, weights)
        if self.critic2 is not None:
            loss = loss + critic_loss(self.critic2(data["obs"], data["actions"]), y, weights)
        if cfg.critic_l2 > 0:  # (with critic_l2 = 0 the penalty would only cost time)
            loss = loss + cfg.critic_l2 * sum(l2_penalty(net) for net in self.critics())
        self.critic_optimizer.zero_grad()
        loss.backward()
        self.critic_optimizer.step()
        self.critic_updates += 1
        if cfg.prioritized:
            self.buffer.update_priorities(data["indices"].numpy(), (y - q).detach().numpy())
        return {"critic_loss": loss.item(), "q_mean": q.mean().item()}

    def actor_step(self, data: dict[str, torch.Tensor], weights: torch.Tensor | None) -> float:
        """One gradient step of the actor along the critic's action gradient (:func:`actor_loss`)."""
        # the critic passes dQ/da on to the actor; its own weights need no gradients here
        self.critic.requires_grad_(False)
        loss = actor_loss(self.critic(data["obs"], self.actor(data["obs"])), weights)
        self.critic.requires_grad_(True)
        self.actor_optimizer.zero_grad()
        loss.backward()
        self.actor_optimizer.step()
        self.actor_updates += 1
        return loss.item()

    def checkpoint_arguments(self) -> dict:
        return {"obs_dim": self.obs_dim, "action_low": self.actor.low.tolist(),
                "action_high": self.actor.high.tolist()}


def _small_last_layer(net: nn.Sequential) -> None:
    """The last layer's weights and biases drawn from U(-3e-3, 3e-3), so the first outputs are near zero
    (Lillicrap et al. 2016)."""
    last = [layer for layer in net if isinstance(layer, nn.Linear)][-1]
    nn.init.uniform_(last.weight, -3e-3, 3e-3)
    nn.init.uniform_(last.bias, -3e-3, 3e-3)


__all__ = [
    "Actor",
    "Critic",
    "DDPG",
    "DDPGConfig",
    "actor_loss",
    "clipped_double_q",
    "critic_loss",
    "critic_target",
    "l2_penalty",
    "smoothed_target_action",
]
