"""Checks of lesson 00 (welcome): the discounted return."""

from __future__ import annotations

import numpy as np

from course_lib.grading.expect import CheckFailed, expect_close, expect_finite
from course_lib.grading.registry import exercise
from course_lib.returns import discounted_return as reference_return


@exercise("00.discounted_return", points=1, reference=reference_return,
          also={"course_lib.returns.discounted_cumsum": None})
def discounted_return(fn, rng):
    """G_0 = sum_t gamma^t r_{t+1}, where rewards[t] is r_{t+1}."""
    cases = [(np.array([1.0, 1.0, 1.0]), 0.5), (np.array([0.0, 0.0, 10.0]), 0.9), (np.array([]), 0.9),
             (np.array([2.0, -1.0]), 1.0)]
    cases += [(rng.normal(size=rng.integers(1, 20)), float(rng.uniform(0.5, 1.0))) for _ in range(10)]
    for rewards, gamma in cases:
        got = expect_finite(fn(rewards.copy(), gamma), "the return")
        want = reference_return(rewards, gamma)
        if got.ndim != 0:
            raise CheckFailed(f"the return should be a single number, got an array of shape {got.shape}.")
        powers = gamma ** np.arange(len(rewards))
        backwards = np.sum(rewards[::-1] * powers)
        if len(rewards) > 1 and np.isclose(got, backwards) and not np.isclose(want, backwards):
            raise CheckFailed("you discounted from the end: the FIRST reward rewards[0] is r_1 and gets gamma**0 = 1, "
                              "the last one the highest power of gamma.")
        if len(rewards) > 1 and np.isclose(got, rewards.sum()) and not np.isclose(want, rewards.sum()):
            raise CheckFailed("your return is the plain sum of the rewards: multiply rewards[t] (that is r_{t+1}) by gamma**t.")
        if len(rewards) > 0 and np.isclose(got, np.sum(rewards * powers * gamma)) and not np.isclose(got, want):
            raise CheckFailed("every reward is discounted once too often: the first reward gets gamma**0 = 1.")
        expect_close(got, want, "the return", hint=f"(rewards={np.round(rewards, 2).tolist()}, gamma={gamma:.2f})")
