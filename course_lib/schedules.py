"""Values that change over training: exploration rates, step sizes, the prioritised-replay exponent beta.

Each schedule is a plain function of the step count, so an agent reads its current value with one call.
"""

from __future__ import annotations

import math


def linear_schedule(step: int, start: float, end: float, duration: int) -> float:
    """A linearly annealed value: ``start`` at step 0, ``end`` from step ``duration`` on,

    .. math:: v_t = v_0 + \\min(t / T, 1) \\, (v_\\infty - v_0).

    Mnih et al. (2015) anneal epsilon from 1 to 0.1 over the first million frames.
    """
    if duration <= 0:
        return end
    fraction = min(max(step, 0) / duration, 1.0)
    return start + fraction * (end - start)


def exponential_schedule(step: int, start: float, end: float, decay: float) -> float:
    """An exponentially decaying value, the Flappy Bird thesis' eq. 2.25:

    .. math:: \\epsilon_t = \\epsilon_\\infty + (\\epsilon_0 - \\epsilon_\\infty) e^{-t / \\epsilon_{decay}}.
    """
    if decay <= 0:
        raise ValueError(f"decay must be positive, got {decay}")
    return end + (start - end) * math.exp(-max(step, 0) / decay)


__all__ = ["exponential_schedule", "linear_schedule"]
