"""Checks of lesson 04 (DQN): the TD target with its terminal mask, the Huber TD loss, the linear epsilon
schedule, and the hard / soft target-network update."""

from __future__ import annotations

import numpy as np
import torch

from course_lib import schedules
from course_lib.agents import dqn
from course_lib.grading.expect import CheckFailed, as_array, expect, expect_close, expect_finite
from course_lib.grading.registry import exercise


def _tensor(array) -> torch.Tensor:
    return torch.as_tensor(np.asarray(array, dtype=np.float32))


def _target_cases(rng):
    """(rewards, next_q_values, terminated as 0/1 floats, gamma): fixed cases, then random ones."""
    cases = [
        (np.array([1.0, 0.0]), np.array([[2.0, 5.0], [3.0, 1.0]]), np.array([0.0, 1.0]), 0.9),
        (np.array([0.5, -1.0, 2.0]), np.array([[1.0, 4.0], [-2.0, -3.0], [0.0, 0.0]]), np.zeros(3), 0.5),
    ]
    for _ in range(8):
        batch, n_actions = int(rng.integers(1, 9)), int(rng.integers(2, 6))
        cases.append(
            (
                rng.normal(size=batch),
                rng.normal(size=(batch, n_actions)) * 3,
                (rng.random(batch) < 0.4).astype(float),
                float(rng.uniform(0.5, 1.0)),
            )
        )
    return cases


@exercise("04.td_target", points=2, reference=dqn.td_target)
def td_target(fn, rng):
    """y = r + gamma (1 - terminated) max_a' Q(s', a') for a batch."""
    for rewards, next_q, terminated, gamma in _target_cases(rng):
        got = fn(_tensor(rewards), _tensor(next_q), _tensor(terminated), gamma)
        if got is None:
            raise CheckFailed("your function returned None: return the tensor of targets y.")
        if not isinstance(got, torch.Tensor):
            raise CheckFailed(f"y should be a torch tensor (td_loss subtracts it from tensors), but your function "
                              f"returned a {type(got).__name__}: compute it with torch operations on the inputs.")
        if got.dtype != torch.float32:
            raise CheckFailed(f"y should keep the inputs' dtype torch.float32, got {got.dtype}: do not go through "
                              "numpy or build it with float64 tensors, or the loss cannot be back-propagated.")
        got = as_array(got, "y")
        want = rewards + gamma * (1 - terminated) * next_q.max(axis=1)
        if got.shape != want.shape:
            raise CheckFailed(
                f"y should have one target per transition, shape {want.shape}, got {got.shape}. "
                "Take the max over the actions (dim=1), not over the batch."
            )
        expect_finite(got, "y")
        if np.allclose(got, want, atol=1e-5):
            continue
        best = next_q.max(axis=1)
        mistakes = [
            (
                rewards + gamma * best,
                "bootstrapped from terminal states: multiply the bootstrap term by (1 - terminated).",
            ),
            (
                rewards + gamma * terminated * best,
                "inverted the terminal mask: bootstrap only where terminated is 0.",
            ),
            (rewards + (1 - terminated) * best, "forgot the discount gamma."),
            (
                rewards + gamma * (1 - terminated) * next_q.mean(axis=1),
                "used the mean over actions; Q-learning bootstraps from the best action, max_a' Q(s', a').",
            ),
            (
                (1 - terminated) * (rewards + gamma * best),
                "dropped the reward on terminal transitions: y = r there, not 0.",
            ),
        ]
        if len(rewards) <= next_q.shape[1]:
            wrong_dim = rewards + gamma * (1 - terminated) * next_q.max(axis=0)[: len(rewards)]
            mistakes.append(
                (wrong_dim, "took the max over the batch (dim=0); take it over the actions (dim=1).")
            )
        for value, hint in mistakes:
            if np.allclose(got, value, atol=1e-5) and not np.allclose(value, want, atol=1e-5):
                raise CheckFailed(f"y is off: it looks like you {hint}")
        expect_close(got, want, "y", hint="y = r + gamma (1 - terminated) max over actions of next_q_values.")


@exercise("04.td_loss", points=2, reference=dqn.td_loss)
def td_loss(fn, rng):
    """(Huber loss of y - Q(s, a) averaged over the batch, TD errors y - Q(s, a)), with gradients to Q."""
    fixed = [(np.array([[1.0, 2.0], [3.0, 4.0]]), np.array([1, 0]), np.array([2.5, 0.0]))]
    cases = fixed + [
        (rng.normal(size=(b, a)) * 2, rng.integers(0, a, size=b), rng.normal(size=b) * 2)
        for b, a in ((5, 3), (8, 2), (1, 4), (16, 6))
    ]
    for q, actions, y in cases:
        q_tensor = _tensor(q).requires_grad_(True)
        out = fn(q_tensor, torch.as_tensor(actions, dtype=torch.int64), _tensor(y))
        if not isinstance(out, (tuple, list)) or len(out) != 2:
            raise CheckFailed("return a pair (loss, td_errors).")
        loss, delta = out
        expect(
            isinstance(loss, torch.Tensor) and loss.requires_grad,
            "the loss must be a torch tensor that still depends on q_values (no .item(), .detach() or "
            "numpy), or loss.backward() cannot train the network.",
        )
        got_loss = as_array(loss, "the loss")
        expect(
            got_loss.size == 1,
            f"the loss should be one number (averaged over the batch), got shape {got_loss.shape}.",
        )
        taken = q[np.arange(len(actions)), actions]
        want_delta = y - taken
        expect(
            isinstance(delta, torch.Tensor),
            f"td_errors should be a torch tensor (the training code calls delta.abs().mean()), got "
            f"{type(delta).__name__}.",
        )
        got_delta = as_array(delta, "the TD errors")
        expect(
            got_delta.shape == want_delta.shape,
            f"td_errors should have shape {want_delta.shape}, got {got_delta.shape}.",
        )
        if np.allclose(got_delta, -want_delta, atol=1e-5) and not np.allclose(want_delta, 0):
            raise CheckFailed("the TD errors have the wrong sign: delta = y - Q(s, a).")
        if np.allclose(got_delta, y - q.max(axis=1), atol=1e-5) and not np.allclose(taken, q.max(axis=1)):
            raise CheckFailed(
                "the TD errors use max_a Q(s, a); use the Q-value of the action actually taken "
                "(gather along dim 1 with the actions)."
            )
        expect_close(got_delta, want_delta, "the TD errors", hint="delta = y - Q(s, a) for the action taken.")
        abs_delta = np.abs(want_delta)
        huber = np.where(abs_delta <= 1, 0.5 * want_delta**2, abs_delta - 0.5)
        # a mistake is named only when the answer is not the right one: on a case where a mistake's value
        # happens to lie within the tolerance of the right value, the right answer must still pass
        right = np.isclose(float(got_loss), huber.mean(), atol=1e-5)
        if not right and np.isclose(float(got_loss), np.mean(want_delta**2), atol=1e-5):
            raise CheckFailed(
                "that is the squared error; use the Huber loss (quadratic below |delta| = 1, "
                "linear above: torch.nn.functional.smooth_l1_loss)."
            )
        if not right and np.isclose(float(got_loss), huber.sum(), atol=1e-5) and len(y) > 1:
            raise CheckFailed("you summed the per-transition losses; average them over the batch.")
        expect_close(
            float(got_loss), huber.mean(), "the loss", hint="mean over the batch of the Huber loss of delta."
        )


@exercise("04.linear_schedule", points=1, reference=schedules.linear_schedule)
def linear_schedule(fn, rng):
    """start at step 0, linearly to end at step duration, then end for ever."""
    cases = [
        (0, 1.0, 0.1, 100),
        (50, 1.0, 0.1, 100),
        (100, 1.0, 0.1, 100),
        (250, 1.0, 0.1, 100),
        (10, 0.1, 0.5, 40),
    ]
    cases += [
        (
            int(rng.integers(0, 3000)),
            float(rng.uniform(0.5, 1)),
            float(rng.uniform(0, 0.2)),
            int(rng.integers(1, 2000)),
        )
        for _ in range(20)
    ]
    for step, start, end, duration in cases:
        got = as_array(fn(step, start, end, duration), "epsilon")
        expect(got.shape == (), f"the schedule should return one number, got shape {got.shape}.")
        want = schedules.linear_schedule(step, start, end, duration)
        if np.isclose(got, start + (end - start) * step / duration) and step > duration:
            raise CheckFailed("after `duration` steps epsilon must stay at `end`; yours keeps going past it.")
        expect_close(
            float(got),
            want,
            "epsilon",
            hint="epsilon goes in a straight line from `start` at step 0 to `end` at step `duration` and "
            "stays at `end` after it: check the direction and the clamp.",
        )


def _pair_of_nets(rng) -> tuple[torch.nn.Module, torch.nn.Module]:
    nets = []
    for _ in range(2):
        net = torch.nn.Sequential(torch.nn.Linear(3, 4), torch.nn.ReLU(), torch.nn.Linear(4, 2))
        with torch.no_grad():
            for p in net.parameters():
                p.copy_(_tensor(rng.normal(size=tuple(p.shape))))
        nets.append(net)
    return nets[0], nets[1]


@exercise("04.update_target", points=2, reference=dqn.update_target)
def update_target(fn, rng):
    """In place: theta_target <- tau theta_online + (1 - tau) theta_target (tau = 1: a hard copy)."""
    for tau in (0.25, 1.0, 0.5, 0.01, float(rng.uniform(0.05, 0.95))):
        online, target = _pair_of_nets(rng)
        online_before = [p.detach().clone() for p in online.parameters()]
        target_before = [p.detach().clone() for p in target.parameters()]
        fn(online, target, tau)
        for p, before in zip(online.parameters(), online_before):
            expect(
                torch.allclose(p.detach(), before),
                "the online network changed: only the target network moves (towards the online one).",
            )
        got = [p.detach() for p in target.parameters()]
        if all(torch.allclose(g, b) for g, b in zip(got, target_before)):
            raise CheckFailed(
                "the target network did not change: update its parameters in place "
                "(p.data.copy_(...) or p.mul_(...).add_(...) under torch.no_grad()); assigning a new "
                "module to the argument name does not change the caller's network."
            )
        want = [tau * o + (1 - tau) * t for o, t in zip(online_before, target_before)]
        swapped = [(1 - tau) * o + tau * t for o, t in zip(online_before, target_before)]
        if tau != 0.5 and all(torch.allclose(g, s, atol=1e-6) for g, s in zip(got, swapped)):
            raise CheckFailed("tau weighs the wrong network: the ONLINE parameters get weight tau.")
        if tau < 1 and all(torch.allclose(g, o, atol=1e-6) for g, o in zip(got, online_before)):
            raise CheckFailed(
                "you copied the online network whatever tau is; a soft update moves only a "
                "fraction tau of the way."
            )
        for g, w in zip(got, want):
            expect_close(
                g.numpy(),
                w.numpy(),
                "the target parameters",
                hint="theta_target = tau * theta_online + (1 - tau) * theta_target, for every parameter.",
            )
