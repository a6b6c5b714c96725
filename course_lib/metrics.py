"""Measures of learning: running means and confidence intervals over seeds (returns are in :mod:`course_lib.returns`),
and the Flappy Bird thesis' LVI and DSP with the tests it compares configurations with (ANOVA, Welch)."""

from __future__ import annotations

import numpy as np
from scipy import stats


def moving_average(values: np.ndarray, window: int) -> np.ndarray:
    """Trailing mean over the last ``window`` entries along the last axis (shorter windows at the start)."""
    values = np.asarray(values, dtype=float)
    if window < 1:
        raise ValueError(f"window must be at least 1, got {window}")
    cumsum = np.cumsum(values, axis=-1)
    shifted = np.concatenate([np.zeros(values.shape[:-1] + (window,)), cumsum[..., :-window]], axis=-1)
    counts = np.minimum(np.arange(1, values.shape[-1] + 1), window)
    return (cumsum - shifted[..., : values.shape[-1]]) / counts


def mean_ci(runs: np.ndarray, confidence: float = 0.95) -> tuple[np.ndarray, np.ndarray]:
    """Mean over runs (axis 0) and the half-width of its Student-t confidence interval: mean +- t s / sqrt(n)."""
    runs = np.asarray(runs, dtype=float)
    n = runs.shape[0]
    mean = runs.mean(axis=0)
    if n < 2:
        return mean, np.zeros_like(mean)
    half = stats.t.ppf(0.5 + confidence / 2, n - 1) * runs.std(axis=0, ddof=1) / np.sqrt(n)
    return mean, half


# ------------------------------------------------------------------------------------------------------------
# The Flappy Bird thesis' measures of learning (its chapter 3.2), on the durations (frames) of training games

MAX_DURATION = 1517  # frames of a game capped at 20 pipes: the thesis' maximum duration


def running_mean(durations: np.ndarray, window: int = 50) -> np.ndarray:
    """The thesis' running mean: the mean of the last ``window`` games, ``nan`` for the first ``window - 1``
    games (which have no full window; :func:`moving_average` shortens the window there instead)."""
    out = moving_average(durations, window)
    out[..., : window - 1] = np.nan
    return out


def cumulative_mean(durations: np.ndarray) -> np.ndarray:
    """The thesis' "average duration" curve (eq. 3.1): ``y_i = (d_1 + ... + d_i) / i`` along the last axis."""
    durations = np.asarray(durations, dtype=float)
    return np.cumsum(durations, axis=-1) / np.arange(1, durations.shape[-1] + 1)


def _crossing(durations: np.ndarray, threshold: float, window: int) -> int | None:
    """Index of the first game whose running mean reaches ``threshold``, or None."""
    hits = np.flatnonzero(running_mean(durations, window) >= threshold)
    return int(hits[0]) if hits.size else None


def lvi(
    durations: np.ndarray,
    fraction: float,
    window: int = 50,
    max_duration: float = MAX_DURATION,
    normalized: bool = False,
) -> float:
    """Learning Velocity Index LVI_X (thesis section 3.2.2): the number of training games played until the
    running mean of the durations first reaches ``X = fraction`` of the maximum duration,

    .. math:: \\mathrm{LVI}_X = \\min\\{\\, i : \\bar d_i \\ge X \\, d_{ref} \\,\\}, \\qquad
              \\bar d_i = \\frac{1}{w} \\sum_{j = i - w + 1}^{i} d_j,

    with ``d_ref = max_duration`` (1517), or with ``normalized=True`` the run's own asymptote, the final value of
    its average-duration curve (the mean of all its durations), so that a run that learns as fast as another
    but to a lower level gets the same normalised LVI (thesis Figures 3.7 and 3.8). ``nan`` if never reached.
    """
    durations = _durations(durations)
    if not 0.0 < fraction <= 1.0:
        raise ValueError(f"fraction must lie in (0, 1], got {fraction}")
    reference = float(np.mean(durations)) if normalized else float(max_duration)
    crossing = _crossing(durations, fraction * reference, window)
    return float("nan") if crossing is None else float(crossing + 1)


def dsp(
    durations: np.ndarray, fraction: float, window: int = 50, max_duration: float = MAX_DURATION
) -> float:
    """Duration Surpass Proportion DSP_X (thesis section 3.2.3): from the game where the running mean first
    reaches ``X max_duration`` (that game included, as in the thesis' code) to the end of training, the share of
    games whose duration reaches ``X max_duration``,

    .. math:: \\mathrm{DSP}_X = \\frac{\\#\\{\\, i \\ge \\mathrm{LVI}_X : d_i \\ge X d_{max} \\,\\}}
                                    {\\#\\{\\, i \\ge \\mathrm{LVI}_X \\,\\}}.

    ``nan`` if the running mean never reaches the threshold.
    """
    durations = _durations(durations)
    if not 0.0 < fraction <= 1.0:
        raise ValueError(f"fraction must lie in (0, 1], got {fraction}")
    threshold = fraction * max_duration
    crossing = _crossing(durations, threshold, window)
    return float("nan") if crossing is None else float(np.mean(durations[crossing:] >= threshold))


def _durations(durations: np.ndarray) -> np.ndarray:
    durations = np.asarray(durations, dtype=float)
    if durations.ndim != 1 or durations.size == 0:
        raise ValueError(f"expected a non-empty 1-D array of game durations, got shape {durations.shape}")
    return durations


def anova(*groups: np.ndarray) -> tuple[float, float]:
    """One-way ANOVA (``scipy.stats.f_oneway``) of ``k >= 2`` groups: ``F`` = between-group mean square /
    within-group mean square, and its p-value for H0 "all group means are equal". The thesis tests at
    alpha = 0.05."""
    if len(groups) < 2 or any(np.size(g) < 2 for g in groups):
        raise ValueError(
            f"anova needs at least 2 groups of at least 2 values, got sizes {[np.size(g) for g in groups]}"
        )
    result = stats.f_oneway(*[np.asarray(g, dtype=float) for g in groups])
    return float(result.statistic), float(result.pvalue)


def welch_t_test(a: np.ndarray, b: np.ndarray) -> tuple[float, float]:
    """Welch's two-sample t-test (unequal variances): ``t = (mean_a - mean_b) / sqrt(s_a^2 / n_a + s_b^2 / n_b)``
    and its two-sided p-value (``scipy.stats.ttest_ind(equal_var=False)``)."""
    if np.size(a) < 2 or np.size(b) < 2:
        raise ValueError(
            f"welch_t_test needs two samples of at least 2 values, got {np.size(a)} and {np.size(b)}"
        )
    result = stats.ttest_ind(np.asarray(a, dtype=float), np.asarray(b, dtype=float), equal_var=False)
    return float(result.statistic), float(result.pvalue)
