"""Measures of learning: running means and confidence intervals over seeds (returns are in :mod:`course_lib.returns`)."""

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
