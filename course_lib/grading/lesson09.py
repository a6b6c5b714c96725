"""Checks of lesson 09 (PPO): the Gaussian log-probability, the REINFORCE loss, GAE over a rollout with a
truncation and a termination, PPO's clipped surrogate loss and the approximate KL divergence; TRPO's two pieces
are checked in :mod:`course_lib.grading.lesson09_trpo`."""

from __future__ import annotations

import math

import numpy as np
import torch

from course_lib.agents import ppo, reinforce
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

LOG_2PI = math.log(2.0 * math.pi)


def _tensor(array, grad: bool = False) -> torch.Tensor:
    return torch.tensor(np.asarray(array, dtype=np.float64), requires_grad=grad)


def _pair(out, first: str, second: str) -> tuple:
    if not isinstance(out, (tuple, list)) or len(out) != 2:
        raise CheckFailed(f"return a pair ({first}, {second}).")
    return out[0], out[1]


# ------------------------------------------------------------------------------------------------------------


def _log_prob_cases(rng):
    cases = [
        (np.array([[0.0]]), np.array([0.0]), np.array([[1.0]])),
        (np.array([[1.0, -1.0], [0.5, 2.0]]), np.array([0.5, -0.3]), np.array([[1.5, 0.0], [0.0, 2.0]])),
    ]
    for _ in range(8):
        batch, dim = int(rng.integers(1, 7)), int(rng.integers(1, 5))
        log_std = (
            rng.normal(scale=0.6, size=dim)
            if rng.random() < 0.6
            else rng.normal(scale=0.6, size=(batch, dim))
        )
        cases.append((rng.normal(size=(batch, dim)), log_std, rng.normal(size=(batch, dim)) * 1.5))
    return cases


@exercise("09.gaussian_log_prob", points=2, reference=ppo.gaussian_log_prob)
def gaussian_log_prob(fn, rng):
    """log N(a; mu, diag sigma^2) summed over the action dimensions, differentiable in mu and log sigma."""
    for mean, log_std, actions in _log_prob_cases(rng):
        batch, dim = mean.shape
        m, s = _tensor(mean, grad=True), _tensor(log_std, grad=True)
        out = fn(m, s, _tensor(actions))
        if out is None:
            raise CheckFailed("your function returned None: return the tensor of log-probabilities.")
        sigma = np.exp(log_std)
        per_dim = (
            -((actions - mean) ** 2) / (2 * sigma**2) - np.broadcast_to(log_std, mean.shape) - 0.5 * LOG_2PI
        )
        want = per_dim.sum(axis=-1)
        got = as_array(out, "the log-probability")
        if got.shape == (batch, dim) and got.shape != want.shape:
            raise CheckFailed(
                "you returned one log-density per action dimension, shape (B, action_dim): the "
                "dimensions are independent, so sum them (over the last axis) to get shape (B,)."
            )
        if got.shape != want.shape:
            raise CheckFailed(
                f"the log-probability should have one entry per row of the batch, shape {want.shape}, "
                f"got {got.shape}."
            )
        expect_finite(got, "the log-probability")
        log_std_sum = np.broadcast_to(log_std, mean.shape).sum(axis=-1)
        expect_no_mistake(
            got,
            want,
            [
                (
                    -want,
                    "returned the negative log-likelihood: log pi is the log-density itself, not minus it.",
                ),
                (want + log_std_sum, "forgot the -log sigma term (the density's normalisation 1 / sigma)."),
                (want + 0.5 * dim * LOG_2PI, "forgot the constant -1/2 log(2 pi) of each dimension."),
                (
                    (
                        -((actions - mean) ** 2) / (2 * sigma)
                        - np.broadcast_to(log_std, mean.shape)
                        - 0.5 * LOG_2PI
                    ).sum(-1),
                    (
                        "divided the squared distance by sigma; divide it by sigma^2 "
                        "(that is, by exp(2 log_std))."
                    ),
                ),
                (
                    (
                        -((actions - mean) ** 2) / sigma**2
                        - np.broadcast_to(log_std, mean.shape)
                        - 0.5 * LOG_2PI
                    ).sum(-1),
                    "dropped the 1/2 of the squared term: -(a - mu)^2 / (2 sigma^2).",
                ),
            ],
            "the log-probability",
        )
        expect_close(
            got,
            want,
            "the log-probability",
            hint="sum over dimensions of -(a - mu)^2 / (2 sigma^2) - log sigma - log(2 pi) / 2.",
        )
        expect(
            isinstance(out, torch.Tensor) and out.requires_grad,
            "return a torch tensor computed with torch operations from mean and log_std, so that gradients "
            "flow back into the policy (no numpy, no .detach()).",
        )
        out.sum().backward()
        expect(
            m.grad is not None and s.grad is not None,
            "no gradient reached mean or log_std: compute with torch operations on them.",
        )
        expect_close(
            m.grad.numpy(),
            (actions - mean) / sigma**2,
            "the gradient with respect to the mean",
            hint="compute with torch operations on mean, log_std and actions.",
        )


# ------------------------------------------------------------------------------------------------------------


@exercise("09.reinforce_loss", points=1, reference=reinforce.reinforce_loss)
def reinforce_loss(fn, rng):
    """-mean (G - b) log pi, with the weights G - b kept out of the gradient; baseline None means none."""
    cases = [
        (np.array([-1.0, -2.0]), np.array([3.0, 1.0]), None),
        (np.array([-0.5, -1.5, -1.0]), np.array([2.0, 4.0, 0.0]), 1.0),
    ]
    for _ in range(6):
        n = int(rng.integers(2, 9))
        baseline = [None, float(rng.normal()), rng.normal(size=n)][int(rng.integers(3))]
        cases.append((rng.normal(size=n) - 1.0, rng.normal(size=n) * 3 + 1.0, baseline))
    for log_probs, returns, baseline in cases:
        lp, g = _tensor(log_probs, grad=True), _tensor(returns, grad=True)
        b = None if baseline is None else _tensor(baseline, grad=True)
        if isinstance(baseline, float):
            b = baseline
        got = expect_scalar_loss(fn(lp, g, b), "the loss", "log_probs")
        weights = returns - (0.0 if baseline is None else np.asarray(baseline))
        want = -np.mean(weights * log_probs)
        plus = returns + (0.0 if baseline is None else np.asarray(baseline))
        expect_no_mistake(
            np.array(got),
            np.array(want),
            [
                (
                    -want,
                    (
                        "forgot the minus sign: the loss is minimised, so it is MINUS the mean "
                        "of (G - b) log pi."
                    ),
                ),
                (-np.sum(weights * log_probs), "summed over the samples; average them (mean)."),
                (-np.mean(plus * log_probs), "added the baseline; subtract it: the weight is G - b."),
                (-np.mean(returns * log_probs), "ignored the baseline: the weight is G - b."),
            ],
            "the loss",
        )
        expect_close(got, want, "the loss", hint="the mean over samples of -(G - b) * log pi.")
        fn(lp, g, b).backward()
        expect(lp.grad is not None, "no gradient reached log_probs: compute the loss with torch operations.")
        leaked = [
            name
            for name, t in (("returns", g), ("baseline", b))
            if isinstance(t, torch.Tensor) and t.grad is not None and float(t.grad.abs().sum()) > 0
        ]
        expect(
            not leaked,
            f"a gradient flowed into {' and '.join(leaked)}: the weights G - b are constants of the "
            "policy's loss, so .detach() them.",
        )
        expect_close(
            lp.grad.numpy(),
            -weights / len(returns),
            "the gradient with respect to log_probs",
            hint="the loss should be -mean((G - b) * log_probs).",
        )


# ------------------------------------------------------------------------------------------------------------


def _gae_variants(rewards, values, next_values, terminated, truncated, gamma, lam):
    """The right answer and the advantages of the usual mistakes."""

    def run(next_v, dones, discount):
        deltas = rewards + gamma * next_v - values
        out, running = np.zeros_like(deltas), 0.0
        for t in reversed(range(len(deltas))):
            running = deltas[t] + discount * (1.0 - dones[t]) * running
            out[t] = running
        return out

    masked = np.where(terminated, 0.0, next_values)
    ends = terminated | truncated
    return run(masked, ends, gamma * lam), [
        (
            run(next_values, ends, gamma * lam),
            "bootstrapped from the state after a termination: there "
            "V(s_{t+1}) counts as 0 (use (1 - terminated) in delta_t).",
        ),
        (
            run(masked, terminated, gamma * lam),
            "let the advantage run past a truncation into the next episode: "
            "cut the running sum wherever terminated OR truncated.",
        ),
        (
            run(np.where(ends, 0.0, next_values), ends, gamma * lam),
            "treated a truncation as a termination: a time limit does not make the state worthless, so "
            "delta_t still bootstraps from next_values there.",
        ),
        (
            run(masked, np.zeros_like(ends), gamma * lam),
            "never cut the running sum: an advantage stops at the end "
            "of its episode (terminated or truncated).",
        ),
        (run(masked, ends, gamma), "discounted the running sum by gamma alone: it is gamma * lambda."),
        (run(masked, ends, lam), "discounted the running sum by lambda alone: it is gamma * lambda."),
    ]


def _gae_cases(rng):
    hand = (
        np.array([1.0, 2.0, 3.0, 4.0, 5.0]),
        np.array([0.5, 1.0, 1.5, 2.0, 2.5]),
        np.array([1.0, 10.0, 2.0, 99.0, 7.0]),
        np.array([False, False, False, True, False]),
        np.array([False, True, False, False, False]),
        0.9,
        0.5,
    )
    cases = [hand]
    for _ in range(10):
        t = int(rng.integers(2, 13))
        terminated = rng.random(t) < 0.2
        truncated = (rng.random(t) < 0.2) & ~terminated
        cases.append(
            (
                rng.normal(size=t),
                rng.normal(size=t),
                rng.normal(size=t) * 3,
                terminated,
                truncated,
                float(rng.uniform(0.8, 0.99)),
                float(rng.choice([0.0, 0.5, 0.95, 1.0, rng.uniform(0.3, 0.9)])),
            )
        )
    return cases


@exercise("09.gae", points=3, reference=ppo.gae)
def gae(fn, rng):
    """GAE(lambda) advantages and returns over a rollout with truncations and terminations."""
    for rewards, values, next_values, terminated, truncated, gamma, lam in _gae_cases(rng):
        args = (rewards.copy(), values.copy(), next_values.copy(), terminated.copy(), truncated.copy())
        advantages, returns = _pair(fn(*args, gamma, lam), "advantages", "returns")
        want, mistakes = _gae_variants(rewards, values, next_values, terminated, truncated, gamma, lam)
        got = as_array(advantages, "advantages")
        expect(
            got.shape == want.shape,
            f"advantages should have one entry per step, shape {want.shape}, got {got.shape}.",
        )
        expect_finite(got, "advantages")
        expect_no_mistake(got, want, mistakes, "an advantage")
        expect_close(
            got,
            want,
            "advantages",
            hint="delta_t = r_t + gamma (1 - terminated_t) next_values_t - "
            "values_t; A_t = delta_t + gamma lambda (1 - done_t) A_{t+1}.",
        )
        got_returns = as_array(returns, "returns")
        if got_returns.shape == want.shape and np.allclose(got_returns, want) and not np.allclose(values, 0):
            raise CheckFailed("returns equal the advantages: the value targets are advantages + values.")
        expect_close(got_returns, want + values, "returns", hint="the value targets are R_t = A_t + V(s_t).")


# ------------------------------------------------------------------------------------------------------------


def _surrogate(ratio, adv, clip_range, combine=np.minimum):
    if clip_range is None:
        return -np.mean(ratio * adv)
    return -np.mean(combine(ratio * adv, np.clip(ratio, 1 - clip_range, 1 + clip_range) * adv))


@exercise("09.clipped_surrogate_loss", points=2, reference=ppo.clipped_surrogate_loss)
def clipped_surrogate_loss(fn, rng):
    """-mean min(rho A, clip(rho, 1 - eps, 1 + eps) A) and the share of |rho - 1| > eps (None: unclipped)."""
    cases = [(np.log([1.5, 0.5, 0.5, 1.5, 1.1]), np.zeros(5), np.array([1.0, 1.0, -1.0, -1.0, 2.0]), 0.2)]
    for clip_range in (0.2, 0.1, 0.3, None, 0.2):
        n = int(rng.integers(3, 10))
        old = rng.normal(size=n) - 1.0
        cases.append((old + rng.normal(scale=0.4, size=n), old, rng.normal(size=n), clip_range))
    for new, old, adv, clip_range in cases:
        lp = _tensor(new, grad=True)
        loss, fraction = _pair(fn(lp, _tensor(old), _tensor(adv), clip_range), "loss", "clip_fraction")
        got = expect_scalar_loss(loss, "the loss", "log_prob")
        ratio = np.exp(new - old)
        want = _surrogate(ratio, adv, clip_range)
        eps = 0.2 if clip_range is None else clip_range
        expect_no_mistake(
            np.array(got),
            np.array(want),
            [
                (-want, "forgot the minus sign: return the NEGATED objective, a loss to minimise."),
                (
                    _surrogate(ratio, adv, clip_range, np.maximum),
                    "took the maximum of the two terms; PPO takes the minimum, the pessimistic one.",
                ),
                (
                    -np.mean(np.clip(ratio, 1 - eps, 1 + eps) * adv),
                    "used the clipped term alone; take the minimum of the unclipped and the clipped terms.",
                ),
                (
                    _surrogate(new - old, adv, clip_range),
                    "used the difference of log-probabilities as the ratio; "
                    "rho = exp(log_prob - old_log_prob).",
                ),
                (
                    _surrogate(1 / ratio, adv, clip_range),
                    "inverted the ratio: rho = pi_new / pi_old = exp(log_prob - old_log_prob).",
                ),
                (len(adv) * want, "summed over the samples; average them (mean)."),
            ],
            "the loss",
        )
        expect_close(
            got,
            want,
            "the loss",
            hint=(
                "-mean(min(rho * A, clamp(rho, 1 - eps, 1 + eps) * A)); with clip_range None, -mean(rho * A)."
            ),
        )
        loss.backward()
        grad = -(ratio * adv) / len(adv)
        if clip_range is not None:
            grad = np.where(ratio * adv <= np.clip(ratio, 1 - eps, 1 + eps) * adv, grad, 0.0)
        expect(lp.grad is not None, "no gradient reached log_prob: compute the loss with torch operations.")
        expect_close(
            lp.grad.numpy(),
            grad,
            "the gradient with respect to log_prob",
            hint="the clipped term has no gradient where it is the smaller one: compute it with "
            "torch.clamp and torch.min.",
        )
        want_fraction = 0.0 if clip_range is None else float(np.mean(np.abs(ratio - 1) > clip_range))
        got_fraction = as_array(fraction, "the clip fraction")
        expect(got_fraction.size == 1, "the clip fraction should be one number.")
        if (
            clip_range is not None
            and np.isclose(float(got_fraction), np.mean(ratio - 1 > clip_range))
            and not np.isclose(want_fraction, np.mean(ratio - 1 > clip_range))
        ):
            raise CheckFailed("the clip fraction counted only ratios above 1 + eps; count |rho - 1| > eps.")
        expect_close(
            float(got_fraction),
            want_fraction,
            "the clip fraction",
            hint="the fraction (a mean, not a count) of samples with |rho - 1| > eps; 0 without clipping.",
        )


# ------------------------------------------------------------------------------------------------------------


@exercise("09.approx_kl", points=1, reference=ppo.approx_kl)
def approx_kl(fn, rng):
    """mean((rho - 1) - log rho): an estimate of KL(pi_old || pi_theta) that is never negative."""
    cases = [(np.log([1.5, 0.6, 1.0]), np.zeros(3))]
    for scale in (0.05, 0.3, 1.0, 0.5):
        n = int(rng.integers(3, 12))
        old = rng.normal(size=n) - 1.0
        cases.append((old + rng.normal(scale=scale, size=n) + 0.1, old))
    for new, old in cases:
        out = fn(_tensor(new), _tensor(old))
        got = as_array(out, "the KL estimate")
        expect(got.size == 1, f"the KL estimate should be one number (a mean), got shape {got.shape}.")
        got = np.asarray(float(expect_finite(got, "the KL estimate").reshape(())))
        log_ratio = new - old
        ratio = np.exp(log_ratio)
        want = np.array(np.mean(ratio - 1 - log_ratio))
        expect_no_mistake(
            got,
            want,
            [
                (
                    np.mean(-log_ratio),
                    "used the plain estimator mean(log pi_old - log pi_theta): it is unbiased "
                    "too but can come out negative; use mean((rho - 1) - log rho).",
                ),
                (np.mean(log_ratio), "used mean(log rho); the estimator is mean((rho - 1) - log rho)."),
                (np.mean(ratio - 1 + log_ratio), "added log rho; subtract it: mean((rho - 1) - log rho)."),
                (
                    np.mean(1 / ratio - 1 + log_ratio),
                    "inverted the ratio: rho = exp(log_prob - old_log_prob).",
                ),
                (np.sum(ratio - 1 - log_ratio), "summed over the samples; average them (mean)."),
            ],
            "the KL estimate",
        )
        expect_close(
            got,
            want,
            "the KL estimate",
            hint="mean over samples of (rho - 1) - log rho, rho = exp(log_prob - old_log_prob).",
        )
