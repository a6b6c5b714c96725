"""Checks of lesson 08 (DDPG)'s actor-critic: the critic's target with terminations, truncations and multi-step
transitions, the weighted critic loss, the actor's loss and the soft update of both target networks; the
exploration noise and the replay's weights are checked in :mod:`course_lib.grading.lesson08_noise_replay`.

The references are the library's own functions: :func:`course_lib.agents.ddpg.critic_target`,
:func:`~course_lib.agents.ddpg.critic_loss`, :func:`~course_lib.agents.ddpg.actor_loss`,
:func:`course_lib.nets.update_target`; no check restates a formula, only the mistakes it diagnoses.
"""

from __future__ import annotations

import itertools

import numpy as np
import torch

from course_lib import nets
from course_lib.agents import ddpg
from course_lib.grading.expect import (
    CheckFailed,
    as_array,
    expect,
    expect_close,
    expect_finite,
    expect_no_mistake,
    expect_scalar_loss,
)
from course_lib.grading.registry import exercise


def critic_target_from_flags(rewards, next_q, terminated, truncated, elapsed, gamma):
    """y = r + gamma^elapsed (1 - terminated) Q'(s', mu'(s')); a truncation still bootstraps."""
    return ddpg.critic_target(rewards, next_q, terminated, gamma**elapsed)


def soft_update_both(actor, actor_target, critic, critic_target, tau):
    """theta' <- tau theta + (1 - tau) theta' for the actor's and the critic's target networks, in place."""
    nets.update_target(actor, actor_target, tau)
    nets.update_target(critic, critic_target, tau)


def _tensor(array, dtype=torch.float32, grad: bool = False) -> torch.Tensor:
    return torch.tensor(np.asarray(array), dtype=dtype, requires_grad=grad)


# ------------------------------------------------------------------------------------------------------------


def _target_cases(rng):
    cases = [
        (
            np.array([1.0, 0.5, -1.0, 2.0]),
            np.array([10.0, 4.0, 3.0, -2.0]),
            np.array([False, True, False, False]),
            np.array([False, False, True, False]),
            np.array([1.0, 1.0, 1.0, 3.0]),
            0.9,
        )
    ]
    for _ in range(8):
        b = int(rng.integers(1, 11))
        terminated = rng.random(b) < 0.3
        elapsed = np.where(rng.random(b) < 0.6, 1.0, rng.integers(1, 5, size=b).astype(float))
        cases.append(
            (
                rng.normal(size=b),
                rng.normal(size=b) * 5,
                terminated,
                (rng.random(b) < 0.3) & ~terminated,
                elapsed,
                float(rng.uniform(0.8, 0.999)),
            )
        )
    return cases


@exercise("08.critic_target", points=2, reference=critic_target_from_flags,
          also={"course_lib.agents.dqn.td_target": None})
def critic_target(fn, rng):
    """y = r + gamma^elapsed (1 - terminated) Q'(s', mu'(s')), bootstrapping through truncations."""
    for rewards, next_q, terminated, truncated, elapsed, gamma in _target_cases(rng):
        out = fn(
            _tensor(rewards),
            _tensor(next_q),
            _tensor(terminated, torch.bool),
            _tensor(truncated, torch.bool),
            _tensor(elapsed),
            gamma,
        )
        if out is None:
            raise CheckFailed("your function returned None: return the tensor of targets y.")
        expect(
            isinstance(out, torch.Tensor) and out.is_floating_point(),
            f"y should be a float torch tensor (the critic's loss subtracts it from Q), got "
            f"{type(out).__name__}: compute it with torch operations on the inputs.",
        )
        got = as_array(out, "y")
        want = rewards + gamma**elapsed * (1 - terminated) * next_q
        expect(
            got.shape == want.shape,
            f"y should have one target per transition, shape {want.shape}, got {got.shape}.",
        )
        expect_finite(got, "y")
        discount = gamma**elapsed
        expect_no_mistake(
            got,
            want,
            [
                (
                    rewards + discount * (1 - (terminated | truncated)) * next_q,
                    (
                        "treated a truncation as a terminal state: a time limit does not end the task, so s' "
                        "keeps its value; mask with terminated only."
                    ),
                ),
                (
                    rewards + discount * next_q,
                    "bootstrapped from terminal states: multiply Q'(s', mu'(s')) by (1 - terminated).",
                ),
                (
                    rewards + discount * terminated * next_q,
                    "inverted the terminal mask: bootstrap only where terminated is False.",
                ),
                (
                    (1 - terminated) * (rewards + discount * next_q),
                    "dropped the reward on terminal transitions: y = r there, not 0.",
                ),
                (
                    rewards + gamma * (1 - terminated) * next_q,
                    (
                        "discounted by gamma once; a transition that spans `elapsed` steps is discounted by "
                        "gamma ** elapsed."
                    ),
                ),
                (
                    rewards + gamma * elapsed * (1 - terminated) * next_q,
                    "multiplied gamma by elapsed; raise it to the power: gamma ** elapsed.",
                ),
                (rewards + (1 - terminated) * next_q, "forgot the discount."),
            ],
            "y",
        )
        expect_close(
            got,
            want,
            "y",
            hint="y = r + gamma ** elapsed * (1 - terminated) * next_q (the flags are bool tensors: "
            "convert them with .float() before arithmetic).",
        )


# ------------------------------------------------------------------------------------------------------------


def _loss_cases(rng, fixed):
    cases = list(fixed)
    for _ in range(6):
        b = int(rng.integers(2, 13))
        weights = None if rng.random() < 0.3 else rng.uniform(0.1, 1.0, size=b)
        cases.append((rng.normal(size=b) * 2, rng.normal(size=b) * 2, weights))
    return cases


def _expect_gradient(q: torch.Tensor, want: np.ndarray, hint: str) -> None:
    expect(
        q.grad is not None,
        "no gradient reached the Q-values: compute the loss with torch operations on them.",
    )
    expect_close(q.grad.numpy(), want, "the gradient with respect to the Q-values", hint=hint)


@exercise("08.critic_loss", points=2, reference=ddpg.critic_loss)
def critic_loss(fn, rng):
    """The importance-weighted squared TD error mean_i w_i (y_i - Q_i)^2 (weights None: plain mean)."""
    fixed = [
        (np.array([1.0, 2.0, 0.5]), np.array([2.5, 2.0, -0.5]), np.array([1.0, 0.5, 0.25])),
        (np.array([1.0, -1.0]), np.array([0.0, 1.0]), None),
    ]
    for q, y, weights in _loss_cases(rng, fixed):
        q_tensor = _tensor(q, grad=True)
        w = np.ones_like(q) if weights is None else weights
        loss = fn(q_tensor, _tensor(y), None if weights is None else _tensor(weights))
        got = expect_scalar_loss(loss, "the critic's loss", "q")
        errors = y - q
        want = np.mean(w * errors**2)
        expect_no_mistake(
            got,
            want,
            [
                (np.mean(errors**2), "ignored the importance weights: multiply each squared error by w_i."),
                (
                    np.mean((w * errors) ** 2),
                    (
                        "weighted inside the square, (w_i (y_i - Q_i))^2; weigh the squared error: "
                        "w_i (y_i - Q_i)^2."
                    ),
                ),
                (np.sum(w * errors**2), "summed over the batch; average (mean over the N transitions)."),
                (
                    np.sum(w * errors**2) / np.sum(w),
                    (
                        "divided by the sum of the weights; the weights correct the sampling, so take the "
                        "plain mean over the N transitions of w_i (y_i - Q_i)^2."
                    ),
                ),
                (0.5 * want, "halved the loss; it is mean_i w_i (y_i - Q_i)^2 without the 1/2."),
                (np.mean(w * np.abs(errors)), "used the absolute error; the critic's loss squares it."),
            ],
            "the critic's loss",
        )
        expect_close(
            got, want, "the critic's loss", hint="mean_i w_i (y_i - Q_i)^2; with weights None, w_i = 1."
        )
        loss.backward()
        _expect_gradient(
            q_tensor, -2 * w * errors / len(q), "compute mean(w * (targets - q) ** 2) with torch."
        )


@exercise("08.actor_loss", points=1, reference=ddpg.actor_loss)
def actor_loss(fn, rng):
    """-mean_i w_i Q(s_i, mu(s_i)), differentiable in the Q-values (weights None: plain mean)."""
    fixed = [
        (np.array([1.0, 3.0, 2.0]), None, np.array([1.0, 0.5, 0.25])),
        (np.array([2.0, -1.0]), None, None),
    ]
    for q, _, weights in _loss_cases(rng, fixed):
        q_tensor = _tensor(q, grad=True)
        w = np.ones_like(q) if weights is None else weights
        loss = fn(q_tensor, None if weights is None else _tensor(weights))
        got = expect_scalar_loss(loss, "the actor's loss", "q_of_actor")
        want = -np.mean(w * q)
        expect_no_mistake(
            got,
            want,
            [
                (
                    -want,
                    (
                        "forgot the minus sign: the actor climbs Q, and an optimiser descends its loss, so "
                        "the loss is MINUS the mean of w_i Q(s_i, mu(s_i))."
                    ),
                ),
                (-np.mean(q), "ignored the importance weights: multiply each Q(s_i, mu(s_i)) by w_i."),
                (-np.sum(w * q), "summed over the batch; average (mean over the N transitions)."),
                (
                    -np.sum(w * q) / np.sum(w),
                    (
                        "divided by the sum of the weights; take the plain mean over the N transitions "
                        "of w_i Q_i."
                    ),
                ),
            ],
            "the actor's loss",
        )
        expect_close(got, want, "the actor's loss", hint="-mean_i w_i Q_i; with weights None, w_i = 1.")
        loss.backward()
        _expect_gradient(q_tensor, -w / len(q), "compute -mean(w * q_of_actor) with torch.")


# ------------------------------------------------------------------------------------------------------------


def _random_net(rng, sizes, out_activation=None) -> torch.nn.Sequential:
    layers: list[torch.nn.Module] = []
    for i, (n_in, n_out) in enumerate(itertools.pairwise(sizes)):
        layers.append(torch.nn.Linear(n_in, n_out))
        if i < len(sizes) - 2:
            layers.append(torch.nn.ReLU())
    if out_activation is not None:
        layers.append(out_activation)
    net = torch.nn.Sequential(*layers)
    with torch.no_grad():
        for p in net.parameters():
            p.copy_(_tensor(rng.normal(size=tuple(p.shape))))
    return net


def _params(net) -> list[torch.Tensor]:
    return [p.detach().clone() for p in net.parameters()]


def _same(a, b) -> bool:
    return all(torch.allclose(x, y, atol=1e-6) for x, y in zip(a, b))


def _mix(online, target, tau) -> list[torch.Tensor]:
    return [tau * o + (1 - tau) * t for o, t in zip(online, target)]


@exercise("08.soft_update", points=2, reference=soft_update_both,
          also={"course_lib.nets.update_target": None})
def soft_update(fn, rng):
    """In place, for the actor's and the critic's target networks: theta' <- tau theta + (1 - tau) theta'."""
    for tau in (0.25, 1.0, 0.01, 0.5, float(rng.uniform(0.05, 0.95))):
        nets = {
            "actor": _random_net(rng, (3, 8, 2), torch.nn.Tanh()),
            "actor_target": _random_net(rng, (3, 8, 2), torch.nn.Tanh()),
            "critic": _random_net(rng, (5, 8, 8, 1)),
            "critic_target": _random_net(rng, (5, 8, 8, 1)),
        }
        before = {name: _params(net) for name, net in nets.items()}
        returned = fn(nets["actor"], nets["actor_target"], nets["critic"], nets["critic_target"], tau)
        after = {name: _params(net) for name, net in nets.items()}
        expect(
            _same(after["actor"], before["actor"]) and _same(after["critic"], before["critic"]),
            "an online network changed: only the target networks move (towards the online ones).",
        )
        want = {
            name: _mix(before[name.removesuffix("_target")], before[name], tau)
            for name in ("actor_target", "critic_target")
        }
        moved = {name: not _same(after[name], before[name]) for name in want}
        if not any(moved.values()):
            gave_nets = isinstance(returned, torch.nn.Module) or (
                isinstance(returned, (tuple, list)) and any(isinstance(r, torch.nn.Module) for r in returned)
            )
            raise CheckFailed(
                (
                    "you returned new networks, but the agent keeps its own target networks: "
                    if gave_nets
                    else "the target networks did not change: "
                )
                + "update their parameters in place (p.mul_(...).add_(...) or p.copy_(...) under "
                "torch.no_grad()); assigning to the argument's name does not change the caller's network."
            )
        for name, other in (("actor_target", "critic_target"), ("critic_target", "actor_target")):
            if not moved[name] and _same(after[other], want[other]):
                raise CheckFailed(
                    f"only the {other.split('_')[0]}'s target moved: update both target networks."
                )
        for name, mixed in want.items():
            online = before[name.removesuffix("_target")]
            if tau != 0.5 and _same(after[name], _mix(before[name], online, tau)):
                raise CheckFailed("tau weighs the wrong network: the ONLINE parameters get weight tau.")
            if tau < 1 and _same(after[name], online):
                raise CheckFailed(
                    "you copied the online networks whatever tau is; a soft update moves the targets only a "
                    "fraction tau of the way."
                )
            for got, w in zip(after[name], mixed):
                expect_close(
                    got.numpy(),
                    w.numpy(),
                    f"the {name.replace('_', ' ')}'s parameters",
                    hint="theta' = tau * theta + (1 - tau) * theta', for every parameter of both targets.",
                )
