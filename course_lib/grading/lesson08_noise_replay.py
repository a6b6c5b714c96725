"""Checks of lesson 08 (DDPG)'s exploration and replay: one exact Ornstein-Uhlenbeck step and the
prioritised-replay importance weights; the actor-critic's checks are in :mod:`course_lib.grading.lesson08`.

The references are the library's own functions: :func:`course_lib.noise.ou_step` (what
:class:`~course_lib.noise.OrnsteinUhlenbeckNoise` samples with) and :func:`course_lib.replay.per_weights`
(through :func:`~course_lib.replay.importance_weights`, what :class:`~course_lib.replay.PrioritizedReplayBuffer`
weights with); no check restates a formula, only the mistakes it diagnoses.
"""

from __future__ import annotations

import numpy as np

from course_lib import noise, replay
from course_lib.grading.expect import as_array, expect, expect_close, expect_finite, expect_no_mistake
from course_lib.grading.registry import exercise


def _number_or_per_dimension(rng, low, high, dim):
    return rng.uniform(low, high, size=dim) if rng.random() < 0.4 else float(rng.uniform(low, high))


def _ou_cases(rng):
    cases = [
        (np.array([[1.0], [-2.0], [0.0]]), 0.3, 2.0, 0.5, 0.25, np.array([[0.3], [-1.2], [0.0]])),
        (np.array([[0.5, -0.2]]), 0.0, 0.15, 0.2, 0.01, np.array([[1.0, -0.5]])),  # the thesis' Table A.2
    ]
    for _ in range(8):
        n, d = int(rng.integers(1, 6)), int(rng.integers(1, 5))
        cases.append(
            (
                rng.normal(size=(n, d)),
                _number_or_per_dimension(rng, -1.0, 1.0, d),
                _number_or_per_dimension(rng, 0.1, 3.0, d),
                _number_or_per_dimension(rng, 0.05, 1.0, d),
                float(rng.choice([0.02, 0.1, 0.3, 0.5, 1.0])),
                rng.normal(size=(n, d)),
            )
        )
    return cases


@exercise("08.ou_step", points=2, reference=noise.ou_step)
def ou_step(fn, rng):
    """One exact Ornstein-Uhlenbeck step x' = mu + (x - mu) e^{-theta dt} + sigma sqrt((1 - e^{-2 theta dt})
    / (2 theta)) eps."""
    for x, mu, theta, sigma, dt, eps in _ou_cases(rng):
        x_before = x.copy()
        got = as_array(fn(x, mu, theta, sigma, dt, eps), "x'")
        expect(
            np.array_equal(x, x_before),
            "your function changed x in place; return the new value x' as a new array and leave x as it was.",
        )
        expect(got.shape == x.shape, f"x' should have the shape of x, {x.shape}, got {got.shape}.")
        expect_finite(got, "x'")
        want = noise.ou_step(x, mu, theta, sigma, dt, eps)
        theta_arr = np.asarray(theta)
        decay = np.exp(-theta_arr * dt)
        pulled = mu + (x - mu) * decay
        expect_no_mistake(
            got,
            want,
            [
                (
                    x + theta_arr * (mu - x) * dt + sigma * np.sqrt(dt) * eps,
                    (
                        "took the Euler-Maruyama step x + theta (mu - x) dt + sigma sqrt(dt) eps; it is only "
                        "close for a small theta dt. The exact step decays x - mu by e^{-theta dt}."
                    ),
                ),
                (
                    pulled + sigma * np.sqrt(dt) * eps,
                    (
                        "scaled the noise by sigma sqrt(dt) (the Euler step's); over a step of dt the exact "
                        "standard deviation is sigma sqrt((1 - e^{-2 theta dt}) / (2 theta))."
                    ),
                ),
                (
                    pulled + sigma * np.sqrt((1.0 - decay) / (2.0 * theta_arr)) * eps,
                    "used e^{-theta dt} inside the square root; the noise's variance has e^{-2 theta dt}.",
                ),
                (
                    pulled + sigma * np.sqrt((1.0 - decay**2) / theta_arr) * eps,
                    "divided by theta inside the square root; divide by 2 theta.",
                ),
                (
                    pulled + sigma * (1.0 - decay**2) / (2.0 * theta_arr) * eps,
                    (
                        "forgot the square root: (1 - e^{-2 theta dt}) / (2 theta) is the variance over "
                        "sigma^2, eps needs the standard deviation."
                    ),
                ),
                (
                    x * decay + sigma * np.sqrt((1.0 - decay**2) / (2.0 * theta_arr)) * eps,
                    (
                        "decayed x itself towards 0; the process is pulled towards mu: "
                        "mu + (x - mu) e^{-theta dt}."
                    ),
                ),
                (pulled, "left out the noise term sigma sqrt(...) eps."),
            ],
            "x'",
        )
        expect_close(
            got,
            want,
            "x'",
            hint="x' = mu + (x - mu) e^{-theta dt} + sigma sqrt((1 - e^{-2 theta dt}) / (2 theta)) eps, with "
            "numpy operations (mu, theta and sigma may be arrays, one per action dimension).",
        )


# ------------------------------------------------------------------------------------------------------------


def _weights_cases(rng):
    cases = [
        (np.array([1.0, 2.0, 4.0, 0.5]), np.array([2, 0, 2, 1]), 0.5, 1.0),  # the smallest p is not drawn
        (np.array([0.2, 1.0, 3.0]), np.array([0, 1, 2]), 1.0, 0.4),
    ]
    for _ in range(8):
        n = int(rng.integers(4, 21))
        priorities = rng.uniform(0.01, 3.0, size=n)
        pool = np.arange(n) if rng.random() < 0.5 else np.delete(np.arange(n), np.argmin(priorities))
        cases.append(
            (
                priorities,
                rng.choice(pool, size=int(rng.integers(1, 9))),
                float(rng.uniform(0.3, 1.0)),
                float(rng.uniform(0.2, 1.0)),
            )
        )
    return cases


@exercise("08.per_weights", points=2, reference=replay.per_weights,
          also={"course_lib.replay.importance_weights": None})
def per_weights_check(fn, rng):
    """w_i = (N P(i))^-beta / max_j (N P(j))^-beta, P(i) = p_i^alpha / sum_k p_k^alpha."""
    for priorities, indices, alpha, beta in _weights_cases(rng):
        got = as_array(fn(priorities.copy(), indices.copy(), alpha, beta), "the weights")
        want = replay.per_weights(priorities, indices, alpha, beta)
        expect(
            got.shape == want.shape,
            f"the weights should have one entry per sampled index, shape {want.shape}, got {got.shape}.",
        )
        expect_finite(got, "the weights")
        probs = priorities**alpha / np.sum(priorities**alpha)
        raw = (len(priorities) * probs) ** (-beta)
        expect_no_mistake(
            got,
            want,
            [
                (
                    replay.per_weights(priorities, indices, 1.0, beta),
                    "forgot the exponent alpha: P(i) = p_i^alpha / sum_k p_k^alpha.",
                ),
                (
                    raw[indices] / raw[indices].max(),
                    (
                        "divided by the largest weight in the batch; divide by the largest weight of any "
                        "stored transition, max_j (N P(j))^-beta (the one with the smallest P(j))."
                    ),
                ),
                (raw[indices], "forgot to normalise: divide by max_j (N P(j))^-beta so that every w_i <= 1."),
                (
                    (len(priorities) * probs[indices]) ** beta / raw.max(),
                    "used the exponent +beta; it is -beta, so rarely sampled transitions weigh more.",
                ),
                (
                    raw[indices] / raw.min(),
                    "divided by the smallest weight; divide by the largest, max_j (N P(j))^-beta.",
                ),
            ],
            "w",
        )
        expect_close(
            got,
            want,
            "the weights",
            hint="w_i = (N P(i))^-beta / max_j (N P(j))^-beta for the sampled indices, N = len(priorities).",
        )
