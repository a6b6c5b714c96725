"""Deep Q-networks (Mnih et al. 2015, "Human-level control through deep reinforcement learning") and the
variants the course studies.

The whole algorithm, read top to bottom:

1. act epsilon-greedily with the online network ``Q(s, .; theta)`` (:meth:`DQN.act`, with epsilon from
   :mod:`course_lib.schedules`);
2. store the transition in the replay memory (:mod:`course_lib.replay`);
3. every ``train_freq`` environment steps, take ``gradient_steps`` gradient steps, each on a minibatch:

   .. math:: y_j = r_j + \\gamma^{k_j} (1 - \\text{terminated}_j) \\max_{a'} Q(s'_j, a'; \\theta^-), \\qquad
             L(\\theta) = \\text{mean}_j \\; \\ell(y_j - Q(s_j, a_j; \\theta)),

   with ``ell`` the Huber loss (the paper's error clipping) or the squared error, ``k_j`` the number of steps
   the transition spans (1, or n for n-step returns) and ``theta^-`` the target network's weights
   (:func:`td_target`, :func:`td_loss`, :meth:`DQN.gradient_step`);
4. refresh the target network: a hard copy every ``C`` gradient steps, or a soft update
   ``theta^- <- tau theta + (1 - tau) theta^-`` after each one (:func:`course_lib.nets.update_target`).

Options (each off by default where the 2015 agent lacks it), all fields of :class:`DQNConfig`
(:mod:`course_lib.agents.dqn_config`):

=====================  ===============================================================================
``replay``             False: no memory; each update uses only the transitions added since the last one
``target_update``      ``"hard"`` (copy every ``target_update_interval`` gradient steps), ``"soft"`` (tau),
                       ``"none"`` (bootstrap from the online network itself)
``double``             Double DQN (van Hasselt, Guez & Silver 2016): :func:`double_td_target`
``dueling``            dueling head (Wang et al. 2016): :func:`course_lib.nets.dueling_aggregate`
``prioritized``        proportional prioritised replay (Schaul et al. 2016) with annealed ``beta``
``n_step``             n-step returns (:class:`course_lib.replay.NStepAggregator`)
``loss``               ``"huber"`` or ``"mse"``
``optimizer``          ``"adam"``, ``"rmsprop"`` or ``"centered_rmsprop"`` (the DeepMind variant of RMSProp)
``epsilon_schedule``   ``"linear"`` (Mnih et al.), ``"exponential"`` (the Flappy Bird thesis, eq. 2.25) or
                       ``"constant"``
``random_warmup``      uniformly random actions until ``learning_starts`` (Stable-Baselines3's behaviour)
=====================  ===============================================================================

Transitions may span several time steps (``elapsed``): the bootstrap is then discounted by
``gamma ** elapsed``, which is what a semi-Markov decision process such as keepaway needs.
:func:`course_lib.training.train` runs the agent on a gymnasium environment or vector environment.
"""

from __future__ import annotations

import copy

import numpy as np
import torch
import torch.nn.functional as F
from torch import nn

from course_lib.agents.dqn_config import DQNConfig
from course_lib.nets import QNetwork, update_target
from course_lib.replay import Batch, NStepAggregator, PrioritizedReplayBuffer, ReplayBuffer
from course_lib.schedules import exponential_schedule, linear_schedule
from course_lib.checkpoints import Checkpointed
from course_lib.contract import Transition, obs_batch, with_overrides

CHECKPOINT_FORMAT = "course_lib.dqn/2"


# ------------------------------------------------------------------------------------------------------------
# The pieces of the algorithm, as functions a learner can read (and write in the exercises)


def td_target(
    rewards: torch.Tensor, next_q_values: torch.Tensor, terminated: torch.Tensor, gamma: float | torch.Tensor
) -> torch.Tensor:
    """The DQN target :math:`y = r + \\gamma (1 - \\text{terminated}) \\max_{a'} Q(s', a'; \\theta^-)`.

    Args:
        rewards: ``r``, shape ``(B,)``.
        next_q_values: ``Q(s', .)`` from the target network (or the online one without a target network),
            shape ``(B, n_actions)``.
        terminated: 1 (or True) where ``s'`` is terminal, shape ``(B,)``; a time-limit truncation is *not*
            terminal and must not be passed here.
        gamma: the discount, a float or a ``(B,)`` tensor of per-transition discounts ``gamma ** elapsed``.

    Returns:
        ``y``, shape ``(B,)``.
    """
    not_terminal = 1.0 - terminated.to(rewards.dtype)
    return rewards + gamma * not_terminal * next_q_values.max(dim=1).values


def double_td_target(
    rewards: torch.Tensor,
    next_q_online: torch.Tensor,
    next_q_target: torch.Tensor,
    terminated: torch.Tensor,
    gamma: float | torch.Tensor,
) -> torch.Tensor:
    """The Double DQN target (van Hasselt et al. 2016): the online network chooses, the target network
    evaluates,

    .. math:: y = r + \\gamma (1 - d) \\, Q\\big(s', \\arg\\max_{a'} Q(s', a'; \\theta); \\theta^-\\big)

    with ``d = terminated``.

    Decoupling the choice of the action from its evaluation removes most of the upward bias of ``max``.
    Arguments as in :func:`td_target`; ``next_q_online`` and ``next_q_target`` both have shape
    ``(B, n_actions)``.
    """
    best = next_q_online.argmax(dim=1, keepdim=True)
    not_terminal = 1.0 - terminated.to(rewards.dtype)
    return rewards + gamma * not_terminal * next_q_target.gather(1, best).squeeze(1)


def td_loss(
    q_values: torch.Tensor,
    actions: torch.Tensor,
    targets: torch.Tensor,
    weights: torch.Tensor | None = None,
    huber: bool = True,
) -> tuple[torch.Tensor, torch.Tensor]:
    """The DQN loss of a minibatch and its TD errors:

    .. math:: \\delta_j = y_j - Q(s_j, a_j; \\theta), \\qquad L = \\frac{1}{B} \\sum_j w_j \\ell(\\delta_j),

    with ``ell`` the Huber loss (``delta^2 / 2`` for ``|delta| <= 1``, ``|delta| - 1/2`` beyond: its gradient
    is the TD error clipped to [-1, 1], as in Mnih et al.) or the squared error ``delta^2``.

    Args:
        q_values: ``Q(s, .; theta)`` of the online network, shape ``(B, n_actions)``, with gradients.
        actions: the actions taken, int64 of shape ``(B,)``.
        targets: ``y``, shape ``(B,)``, computed without gradients (:func:`td_target`).
        weights: importance-sampling weights ``w``, shape ``(B,)``, or None for all ones.
        huber: Huber loss (default) or squared error.

    Returns:
        The scalar loss and the TD errors ``delta`` (shape ``(B,)``, without gradients: they only set
        priorities).
    """
    q_taken = q_values.gather(1, actions.unsqueeze(1)).squeeze(1)  # Q(s_j, a_j; theta)
    loss_fn = F.smooth_l1_loss if huber else F.mse_loss
    if weights is None:
        loss = loss_fn(q_taken, targets)
    else:
        loss = (weights * loss_fn(q_taken, targets, reduction="none")).mean()
    return loss, targets - q_taken.detach()


# ------------------------------------------------------------------------------------------------------------
# The agent


class DQN(Checkpointed):
    """A DQN agent with the options of :class:`DQNConfig`, for flat observations and discrete actions.

    It is an :class:`~course_lib.training.Agent`: train it with :func:`course_lib.training.train`, or drive it
    yourself (a semi-Markov task, a team of agents sharing one network)::

        action = agent.act(obs, explore=True)
        ...  # step the environment
        agent.observe(Transition(obs, action, reward, next_obs, terminated, truncated, elapsed=duration))
        agent.update()

    Args:
        obs_dim: length of the observation vector.
        n_actions: number of discrete actions.
        config: a :class:`DQNConfig`; keyword ``overrides`` replace single fields of it.
        seed: seeds the network initialisation, exploration and replay sampling (no global random state is
            used).

    ``save``, ``load`` and ``from_checkpoint`` come from :class:`~course_lib.checkpoints.Checkpointed` (the
    networks, the optimiser and the counters; not the replay memory).
    """

    batched = True  # act takes one observation or a batch
    checkpoint_format = CHECKPOINT_FORMAT
    config_class = DQNConfig
    checkpoint_parts = ("q_net", "target_net", "optimizer")
    checkpoint_counters = ("env_steps", "updates")
    checkpoint_fallbacks = {"target_net": "q_net"}  # a saved agent without a target network

    def __init__(
        self, obs_dim: int, n_actions: int, config: DQNConfig | None = None, seed: int = 0, **overrides
    ):
        self.config = cfg = with_overrides(DQNConfig, config, overrides)
        self.obs_dim, self.n_actions, self.seed = int(obs_dim), int(n_actions), int(seed)
        self.rng = np.random.default_rng(seed)
        with torch.random.fork_rng(devices=[]):  # seeded initialisation that leaves torch's global RNG alone
            torch.manual_seed(seed)
            self.q_net = QNetwork(self.obs_dim, self.n_actions, cfg.hidden, cfg.dueling)
        self.target_net: QNetwork | None = None  # theta^-, a frozen copy of the online network
        if cfg.target_update != "none":
            self.target_net = copy.deepcopy(self.q_net).requires_grad_(False)
        self.optimizer = self._make_optimizer()
        buffer_kwargs = dict(obs_shape=(self.obs_dim,), seed=self.rng)
        if not cfg.replay:
            self.buffer: ReplayBuffer = ReplayBuffer(cfg.batch_size, **buffer_kwargs)
        elif cfg.prioritized:
            self.buffer = PrioritizedReplayBuffer(
                cfg.buffer_size, alpha=cfg.per_alpha, eps=cfg.per_eps, **buffer_kwargs
            )
        else:
            self.buffer = ReplayBuffer(cfg.buffer_size, **buffer_kwargs)
        self.n_step: NStepAggregator | None = None
        self.env_steps = 0  # one-step transitions observed
        self.updates = 0  # gradient steps taken
        self._fresh = 0  # transitions stored since the last update (what learning without replay uses)
        self._due = 0  # learning phases due (one every train_freq environment steps after learning_starts)

    # -- acting ----------------------------------------------------------------------------------------------

    def epsilon(self, step: int | None = None) -> float:
        """The exploration rate of the configured schedule at environment step ``step`` (default: now)."""
        cfg, step = self.config, self.env_steps if step is None else step
        if cfg.epsilon_schedule == "linear":
            return linear_schedule(step, cfg.epsilon_start, cfg.epsilon_end, cfg.epsilon_steps)
        if cfg.epsilon_schedule == "exponential":
            return exponential_schedule(step, cfg.epsilon_start, cfg.epsilon_end, cfg.epsilon_steps)
        return cfg.epsilon_start

    def q_values(self, obs: np.ndarray) -> np.ndarray:
        """``Q(s, .)`` of the online network for observations ``(B, obs_dim)``: shape ``(B, n_actions)``."""
        obs = obs_batch(obs, self.obs_dim)
        with torch.inference_mode():
            return self.q_net(torch.from_numpy(obs)).numpy()

    def act(self, obs: np.ndarray, explore: bool = False) -> np.ndarray | int:
        """Greedy actions ``argmax_a Q(s, a)``, or with ``explore=True`` epsilon-greedy ones at the current
        :meth:`epsilon` (uniformly random before ``learning_starts`` when ``random_warmup`` is set).

        A batch ``(B, obs_dim)`` gives ``B`` actions; a single observation gives an int.
        """
        if not explore:
            return self.epsilon_greedy(obs, 0.0)
        warming_up = self.config.random_warmup and self.env_steps < self.config.learning_starts
        return self.epsilon_greedy(obs, 1.0 if warming_up else self.epsilon())

    def epsilon_greedy(self, obs: np.ndarray, epsilon: float) -> np.ndarray | int:
        """With probability ``epsilon`` a uniformly random action, otherwise ``argmax_a Q(s, a)``."""
        single = np.ndim(obs) == 1
        batch = obs_batch(obs, self.obs_dim)
        if epsilon <= 0.0:  # greedy: no random draw, so evaluating never disturbs the exploration stream
            greedy = self.q_values(batch).argmax(axis=1)
            return int(greedy[0]) if single else greedy
        explore = self.rng.random(batch.shape[0]) < epsilon
        actions = self.rng.integers(0, self.n_actions, size=batch.shape[0])
        if not explore.all():
            actions = np.where(explore, actions, self.q_values(batch).argmax(axis=1))
        return int(actions[0]) if single else actions

    # -- learning --------------------------------------------------------------------------------------------

    def observe(self, transition: Transition) -> None:
        """Store one step of ``B`` environments (a :class:`~course_lib.training.Transition`; a single
        transition may omit the leading axis) in the replay memory, through the n-step aggregator when
        ``n_step > 1``, and count the learning phases that fall due (run them with :meth:`update`)."""
        obs, next_obs = obs_batch(transition.obs, self.obs_dim), obs_batch(transition.next_obs, self.obs_dim)
        k, valid = obs.shape[0], transition.valid
        action, reward, terminated, truncated = (
            np.asarray(x).reshape(k)
            for x in (transition.action, transition.reward, transition.terminated, transition.truncated)
        )
        elapsed = np.broadcast_to(np.asarray(transition.elapsed, dtype=np.float32), (k,))
        if self.config.n_step > 1:
            if self.n_step is None or self.n_step.n_envs != k:
                self.n_step = NStepAggregator(self.config.n_step, self.config.gamma, n_envs=k)
            ready = self.n_step.push(obs, action, reward, next_obs, terminated, truncated, elapsed, valid)
            if ready is not None:
                self.buffer.add(**ready)
                self._fresh += len(ready["reward"])
        else:
            if valid is not None:
                obs, action, reward, next_obs = obs[valid], action[valid], reward[valid], next_obs[valid]
                terminated, truncated, elapsed = terminated[valid], truncated[valid], elapsed[valid]
            if obs.shape[0]:
                self.buffer.add(obs, action, reward, next_obs, terminated, truncated, elapsed)
                self._fresh += obs.shape[0]
        before = self.env_steps
        self.env_steps += k if valid is None else int(np.count_nonzero(valid))
        cfg = self.config
        if self.env_steps >= cfg.learning_starts and len(self.buffer) > 0:
            self._due += (
                self.env_steps // cfg.train_freq - max(before, cfg.learning_starts - 1) // cfg.train_freq
            )

    def update(self) -> dict[str, float] | None:
        """Run the learning phases that are due (:meth:`learn`); returns ``{"loss": mean loss}``, or None when
        none was due."""
        due, self._due = self._due, 0
        return self.learn(due) if due > 0 else None

    def learn(self, phases: int = 1) -> dict[str, float] | None:
        """Learn now, whatever the schedule: ``phases`` learning phases of ``gradient_steps`` gradient steps
        each, every step on a fresh minibatch; returns ``{"loss": their mean loss}``, or None when there is
        nothing to learn from."""
        gradient_steps = phases * self.config.gradient_steps
        if gradient_steps <= 0 or len(self.buffer) == 0 or (not self.config.replay and self._fresh == 0):
            return None
        if self._targets_stay_frozen():
            losses = self._learn_between_target_copies(gradient_steps)
        else:
            losses = [self.gradient_step(self._minibatch()) for _ in range(gradient_steps)]
        self._fresh = 0
        return {"loss": float(np.mean(losses))}

    # -- a speed-up with the same steps -----------------------------------------------------------------------

    def _targets_stay_frozen(self) -> bool:
        """True when the targets ``y`` of a minibatch cannot change until the next hard copy of the target
        network: plain (not Double) targets from a hard-copied target network, with uniform replay."""
        cfg = self.config
        return cfg.replay and cfg.target_update == "hard" and not cfg.double and not cfg.prioritized

    def _learn_between_target_copies(self, gradient_steps: int) -> list[float]:
        """The same gradient steps as ``gradient_step(self._minibatch())`` one after the other, but with the
        targets of all minibatches up to the next target copy computed in one pass of the frozen network
        (between two copies DQN is plain regression, as in neural fitted Q-iteration).

        The minibatches come from one draw of ``k * batch_size`` indices, which is the same random stream as
        ``k`` draws of ``batch_size``, so the steps are those of the step-by-step path; a target computed in a
        larger matrix product may differ in the last bit of a float32 (max |dw| 4e-9 in one small test, 0 on
        the DQN benchmark's and lessons 04-05's settings). On the DQN benchmark (128 gradient steps per burst)
        it saves about a fifth of the CPU time.
        """
        cfg, losses = self.config, []
        while len(losses) < gradient_steps:
            until_copy = cfg.target_update_interval - self.updates % cfg.target_update_interval
            k = min(gradient_steps - len(losses), until_copy)
            stacked = self.buffer.sample(cfg.batch_size * k).as_tensors()
            with torch.no_grad():
                y = self.targets(stacked)
            for i in range(k):
                rows = slice(i * cfg.batch_size, (i + 1) * cfg.batch_size)
                losses.append(
                    self.gradient_step({key: value[rows] for key, value in stacked.items()}, y[rows])
                )
        return losses

    def _minibatch(self) -> dict[str, torch.Tensor]:
        """A uniform or prioritised sample of the memory, or the fresh transitions when there is no replay."""
        cfg = self.config
        if not cfg.replay:
            return self.buffer.latest(min(self._fresh, len(self.buffer))).as_tensors()
        if cfg.prioritized:
            beta = linear_schedule(self.env_steps, cfg.per_beta_start, 1.0, cfg.per_beta_steps)
            return self.buffer.sample(cfg.batch_size, beta).as_tensors()
        return self.buffer.sample(cfg.batch_size).as_tensors()

    def targets(self, batch: Batch | dict[str, torch.Tensor]) -> torch.Tensor:
        """The TD targets ``y`` of a batch (a :class:`~course_lib.replay.Batch` or its tensors), bootstrapped
        from the target network (from the online network when there is none). Call it under
        ``torch.no_grad()``."""
        if isinstance(batch, Batch):
            batch = batch.as_tensors()
        # gamma^k, with k = 1 for one step, n for an n-step transition, the duration of an SMDP's macro-action
        discount = self.config.gamma ** batch["elapsed"]
        bootstrap_net = self.target_net if self.target_net is not None else self.q_net
        next_q = bootstrap_net(batch["next_obs"])  # Q(s', . ; theta^-)
        if self.config.double:
            return double_td_target(
                batch["rewards"], self.q_net(batch["next_obs"]), next_q, batch["terminated"], discount
            )
        return td_target(batch["rewards"], next_q, batch["terminated"], discount)

    def gradient_step(self, batch: Batch | dict[str, torch.Tensor], y: torch.Tensor | None = None) -> float:
        """One step of gradient descent on the TD loss of a minibatch, then the target-network refresh that is
        due; returns the loss. ``y`` are the minibatch's targets if already computed (default:
        :meth:`targets`)."""
        cfg = self.config
        if isinstance(batch, Batch):
            batch = batch.as_tensors()
        if y is None:
            with torch.no_grad():
                y = self.targets(batch)
        weights = batch["weights"] if cfg.prioritized else None  # importance-sampling correction
        loss, td_error = td_loss(
            self.q_net(batch["obs"]), batch["actions"], y, weights, huber=cfg.loss == "huber"
        )
        self.optimizer.zero_grad()
        loss.backward()
        if cfg.max_grad_norm is not None:
            nn.utils.clip_grad_norm_(self.q_net.parameters(), cfg.max_grad_norm)
        self.optimizer.step()
        self.updates += 1
        if cfg.prioritized:
            self.buffer.update_priorities(batch["indices"].numpy(), td_error.numpy())
        if cfg.target_update == "soft":
            update_target(self.q_net, self.target_net, cfg.tau)
        elif cfg.target_update == "hard" and self.updates % cfg.target_update_interval == 0:
            update_target(self.q_net, self.target_net, 1.0)
        return loss.item()

    def _make_optimizer(self) -> torch.optim.Optimizer:
        cfg, params = self.config, self.q_net.parameters()
        if cfg.optimizer == "adam":
            return torch.optim.Adam(params, lr=cfg.learning_rate, eps=cfg.optimizer_eps, fused=True)
        return torch.optim.RMSprop(
            params,
            lr=cfg.learning_rate,
            alpha=cfg.rmsprop_rho,
            eps=cfg.optimizer_eps,
            centered=cfg.optimizer == "centered_rmsprop",
        )

    def set_learning_rate(self, learning_rate: float) -> None:
        """Change the optimiser's step size (for a learning-rate schedule driven from outside)."""
        if learning_rate <= 0:
            raise ValueError(f"learning_rate must be positive, got {learning_rate}")
        for group in self.optimizer.param_groups:
            group["lr"] = learning_rate

    def checkpoint_arguments(self) -> dict:
        return {"obs_dim": self.obs_dim, "n_actions": self.n_actions}


__all__ = ["DQN", "DQNConfig", "double_td_target", "td_loss", "td_target", "update_target"]
