"""The course's one rule for comparing a result with a paper: every "agrees with the thesis" comes from here.

A source document makes a **claim** about two settings a and b (for example "replay holds the ball longer than
online learning, significantly"): its direction (``"higher"``: a > b, ``"lower"``: a < b, ``"none"``: no
difference) and whether the source called it significant. Our runs give a direction and a p-value, and
:func:`judge` turns the pair into one of five verdicts:

===================================  ====================================================================
verdict                              when
===================================  ====================================================================
``agrees``                           our direction is the claim's and significant (p < :data:`ALPHA`); or
                                     the source only reported a direction and ours is the same; or the
                                     claim is "no difference" and ours is not significant
``same direction, not significant``  the claim's direction, significant in the source, not significant here
                                     (the reason gives the smallest difference our runs could detect)
``opposite direction, not sig...``   the other direction, not significant
``opposite``                         the other direction, significant
``not reproduced``                   the claim is "no difference" and ours differ significantly; or a
                                     number differs from the source's by more than :data:`TOLERANCE`
===================================  ====================================================================

Three ways to get our direction and p-value, all judged by the same rule:

- :func:`compare_groups`: two groups of runs, Welch's t-test (unequal variances);
- :func:`compare_trend`: a monotone trend over an ordered setting (2, 3, 4, 8, 16 actions, say), Spearman's
  rank correlation over all runs;
- :func:`compare_anova`: a claim of "no difference" among several groups (the Flappy thesis' k <= 1, say),
  one-way ANOVA; it has no direction, so it judges only "none" claims;
- :func:`compare_value`: one of our numbers against the source's, agreeing within a relative :data:`TOLERANCE`;
- :func:`compare_new_run`: one new run against earlier runs of the same setting (a re-check after a change of
  code), inside or outside their prediction interval; :func:`compare_shift`: a systematic shift over many such
  re-checked settings, a one-sample t-test of the new-minus-old differences. Both judge a claim of "no change".

A table that tests several claims at once corrects its p-values for the number of tests with Holm's step-down
method (:func:`holm`); :func:`compare_table` does both, and :func:`compare_findings` labels each row with the
finding and what the source reports.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Sequence

import numpy as np
from scipy import stats

ALPHA = 0.05
"""Significance level of every comparison, the theses' alpha."""
TOLERANCE = 0.20
"""Relative tolerance of a numeric match: ours within 20 % of the source's number."""
POWER = 0.8
"""The power at which :func:`detectable_difference` reports the smallest difference a test could find."""

DIRECTIONS = ("higher", "lower", "none")
VERDICTS = ("agrees", "same direction, not significant", "opposite direction, not significant", "opposite",
            "not reproduced")


@dataclass(frozen=True)
class Claim:
    """What the source says of a against b: ``direction`` ("higher", "lower" or "none") and whether it called
    the difference ``significant`` (False for a direction read off a table or figure without a test)."""

    direction: str
    significant: bool = True

    def __post_init__(self) -> None:
        if self.direction not in DIRECTIONS:
            raise ValueError(f"a claim's direction is one of {DIRECTIONS}, got {self.direction!r}")


@dataclass(frozen=True)
class Sample:
    """Per-run results summarised: ``mean``, sample ``std`` (ddof = 1) and the number of runs ``n``; ``unit``
    names what was counted when it is not runs (the episodes of a fixed policy's mean, say)."""

    mean: float
    std: float
    n: int
    unit: str = "runs"

    @classmethod
    def of(cls, values: Sequence[float] | np.ndarray | "Sample") -> "Sample":
        """The summary of ``values`` (one number per run); a :class:`Sample` is returned as it is."""
        if isinstance(values, Sample):
            return values
        array = np.asarray(values, dtype=float)
        if array.ndim != 1 or array.size < 2 or not np.all(np.isfinite(array)):
            raise ValueError(f"expected a 1-D array of at least 2 finite per-run values, got {array!r}")
        return cls(float(array.mean()), float(array.std(ddof=1)), int(array.size))


@dataclass(frozen=True)
class Verdict:
    """The outcome of one comparison: the ``verdict`` (one of :data:`VERDICTS`), a ``reason`` with the numbers
    behind it, and the p-value used (Holm-adjusted in a table; None for a numeric match)."""

    verdict: str
    reason: str
    p: float | None = None

    @property
    def agrees(self) -> bool:
        return self.verdict == "agrees"

    def __str__(self) -> str:
        return f"{self.verdict} ({self.reason})"


def judge(claim: Claim, ours: str, p: float) -> str:
    """The rule: the verdict for the source's ``claim`` when our direction is ``ours`` ("higher", "lower" or
    "none" for exactly equal means) with p-value ``p``."""
    if ours not in DIRECTIONS:
        raise ValueError(f"our direction is one of {DIRECTIONS}, got {ours!r}")
    significant = p < ALPHA
    if claim.direction == "none":
        return "not reproduced" if significant else "agrees"
    if ours == claim.direction:
        return "agrees" if significant or not claim.significant else "same direction, not significant"
    return "opposite" if significant else "opposite direction, not significant"


def holm(pvalues: Sequence[float]) -> np.ndarray:
    """Holm's step-down correction of m p-values: sorted ascending, p_(i) becomes
    max_{j <= i} min(1, (m - j + 1) p_(j)); reject where the adjusted value is below alpha. It keeps the chance of
    any false "significant" in the table at alpha."""
    p = np.asarray(pvalues, dtype=float)
    if p.ndim != 1 or np.any((p < 0) | (p > 1)) or np.any(np.isnan(p)):
        raise ValueError(f"expected a 1-D array of p-values in [0, 1], got {p!r}")
    order = np.argsort(p)
    scaled = np.minimum(1.0, (len(p) - np.arange(len(p))) * p[order])
    adjusted = np.empty_like(p)
    adjusted[order] = np.maximum.accumulate(scaled)
    return adjusted


def welch(a: Sample, b: Sample) -> tuple[float, float]:
    """Welch's t-test from summaries: t = (mean_a - mean_b) / sqrt(s_a^2 / n_a + s_b^2 / n_b) and its two-sided
    p-value (1.0 when both samples are constant and equal, 0.0 when constant and different)."""
    if a.std == 0 and b.std == 0:
        return (0.0, 1.0) if a.mean == b.mean else (float(np.sign(a.mean - b.mean)) * np.inf, 0.0)
    result = stats.ttest_ind_from_stats(a.mean, a.std, a.n, b.mean, b.std, b.n, equal_var=False)
    return float(result.statistic), float(result.pvalue)


def detectable_difference(a: Sample, b: Sample, alpha: float = ALPHA, power: float = POWER) -> float:
    """The smallest difference of means Welch's test finds with probability ``power`` at these spreads and run
    counts: (t_{1 - alpha/2, nu} + t_{power, nu}) sqrt(s_a^2 / n_a + s_b^2 / n_b), with nu the
    Welch-Satterthwaite degrees of freedom."""
    va, vb = a.std ** 2 / a.n, b.std ** 2 / b.n
    if va + vb == 0:
        return 0.0
    nu = (va + vb) ** 2 / (va ** 2 / (a.n - 1) + vb ** 2 / (b.n - 1))
    return float((stats.t.ppf(1 - alpha / 2, nu) + stats.t.ppf(power, nu)) * np.sqrt(va + vb))


def _short(x: float, digits: int) -> str:
    """``x`` to ``digits`` significant digits without an exponent (110, not 1.1e+02)."""
    if x == 0 or not np.isfinite(x):
        return f"{x:g}"
    rounded = float(f"{x:.{digits}g}")
    return f"{rounded:.{max(digits - 1 - int(np.floor(np.log10(abs(rounded)))), 0)}f}"


def _direction(difference: float) -> str:
    return "higher" if difference > 0 else "lower" if difference < 0 else "none"


def compare_groups(claim: Claim, a, b, p: float | None = None) -> Verdict:
    """The claim about a against b judged on our runs (arrays of per-run values or :class:`Sample`), by Welch's
    t-test; ``p`` replaces the test's p-value (a table passes its Holm-adjusted one)."""
    sa, sb = Sample.of(a), Sample.of(b)
    raw = welch(sa, sb)[1]
    p = raw if p is None else p
    verdict = judge(claim, _direction(sa.mean - sb.mean), p)
    counts = f"{sa.n} and {sb.n} {sa.unit}" if sa.unit == sb.unit else f"{sa.n} {sa.unit} and {sb.n} {sb.unit}"
    reason = (f"{_short(sa.mean, 3)} +- {_short(sa.std, 2)} vs {_short(sb.mean, 3)} +- {_short(sb.std, 2)} "
              f"(mean +- std, {counts}), Welch p = {p:.3f}" + (" (Holm)" if p != raw else ""))
    if p >= ALPHA:
        reason += f"; the test could detect a difference of {_short(detectable_difference(sa, sb), 2)}"
    return Verdict(verdict, reason, p)


def trend(xs: Sequence[float], groups: Sequence) -> tuple[float, float]:
    """Spearman's rank correlation rho between the setting x and every run's value, over all runs of all
    groups (``groups[i]`` holds the runs at ``xs[i]``), and its two-sided p-value."""
    if len(xs) != len(groups) or len(xs) < 3:
        raise ValueError(f"a trend needs one group of runs per setting and at least 3 settings, got {len(xs)} "
                         f"settings and {len(groups)} groups")
    x = np.concatenate([np.full(len(g), x, dtype=float) for x, g in zip(xs, groups)])
    y = np.concatenate([np.asarray(g, dtype=float) for g in groups])
    if np.all(y == y[0]):
        return 0.0, 1.0
    result = stats.spearmanr(x, y)
    return float(result.statistic), float(result.pvalue)


def compare_trend(claim: Claim, xs: Sequence[float], groups: Sequence, p: float | None = None) -> Verdict:
    """A claim that the value rises ("higher") or falls ("lower") with the setting x, judged by Spearman's rho
    over all runs; ``p`` replaces the test's p-value as in :func:`compare_groups`."""
    rho, raw = trend(xs, groups)
    p = raw if p is None else p
    means = ", ".join(_short(float(np.mean(g)), 3) for g in groups)
    reason = (f"means {means} at {', '.join(f'{x:g}' for x in xs)}; Spearman rho = {rho:+.2f}, "
              f"p = {p:.3f}" + (" (Holm)" if p != raw else ""))
    return Verdict(judge(claim, _direction(rho), p), reason, p)


def anova_p(groups: Sequence) -> tuple[float, float]:
    """One-way ANOVA F and p over ``groups`` (each the per-run values of one setting, two runs or more);
    groups that are all constant give F = 0 and p = 1 when their means are equal, p = 0 when not."""
    arrays = [np.asarray(g, dtype=float) for g in groups]
    if len(arrays) < 2 or min(a.size for a in arrays) < 2:
        raise ValueError(f"an ANOVA needs at least 2 groups of at least 2 runs, got sizes {[a.size for a in arrays]}")
    if all(np.all(a == a[0]) for a in arrays):
        return (0.0, 1.0) if len({float(a[0]) for a in arrays}) == 1 else (float("inf"), 0.0)
    result = stats.f_oneway(*arrays)
    return float(result.statistic), float(result.pvalue)


def compare_anova(claim: Claim, groups: Sequence, p: float | None = None) -> Verdict:
    """A claim of no difference among several groups of runs, judged by one-way ANOVA (:func:`anova_p`); an
    ANOVA has no direction, so ``claim.direction`` must be "none". ``p`` replaces the test's p-value as in
    :func:`compare_groups`."""
    if claim.direction != "none":
        raise ValueError(f"an ANOVA judges only a claim of no difference, got direction {claim.direction!r}")
    f, raw = anova_p(groups)
    p = raw if p is None else p
    means = ", ".join(f"{np.mean(g):.3g}" for g in groups)
    reason = f"means {means} ({', '.join(str(len(g)) for g in groups)} runs), ANOVA F = {f:.2f}, p = {p:.3f}" + (
        " (Holm)" if p != raw else "")
    return Verdict(judge(claim, "none", p), reason, p)


def compare_value(ours: float, source: float, tolerance: float = TOLERANCE) -> Verdict:
    """One of our numbers against the source's: "agrees" when |ours - source| <= tolerance |source|."""
    if not (np.isfinite(ours) and np.isfinite(source)) or source == 0:
        raise ValueError(f"a numeric match needs finite numbers and a non-zero source value, got {ours}, {source}")
    off = (ours - source) / abs(source)
    verdict = "agrees" if abs(off) <= tolerance else "not reproduced"
    return Verdict(verdict, f"{_short(ours, 3)} vs {_short(source, 3)}: {off:+.0%} (tolerance {tolerance:.0%})")


def prediction_interval(runs, alpha: float = ALPHA) -> tuple[float, float]:
    """Where one more run of the same setting falls with probability 1 - ``alpha``, from ``runs`` (n per-run
    values, mean m, std s): m -+ t_{1 - alpha/2, n - 1} s sqrt(1 + 1/n)."""
    sample = Sample.of(runs)
    half = stats.t.ppf(1 - alpha / 2, sample.n - 1) * sample.std * np.sqrt(1 + 1 / sample.n)
    return sample.mean - half, sample.mean + half


def new_run_p(runs, new: float) -> float:
    """The two-sided p-value of one ``new`` run under "no change" from the earlier ``runs`` (n, mean m, std s):
    t = (new - m) / (s sqrt(1 + 1/n)) with n - 1 degrees of freedom; below :data:`ALPHA` exactly when the new
    run is outside :func:`prediction_interval`."""
    sample = Sample.of(runs)
    if not np.isfinite(new):
        raise ValueError(f"the new run must be a finite number, got {new}")
    scale = sample.std * np.sqrt(1 + 1 / sample.n)
    if scale == 0:
        return 1.0 if new == sample.mean else 0.0
    return float(2 * stats.t.sf(abs(new - sample.mean) / scale, sample.n - 1))


def compare_new_run(runs, new: float, p: float | None = None) -> Verdict:
    """The claim "no change" for one ``new`` run against the earlier ``runs`` of its setting (:func:`new_run_p`):
    "agrees" exactly when the new run is inside :func:`prediction_interval`; ``p`` replaces the test's p-value
    as in :func:`compare_groups` (several settings re-checked together pass their Holm-adjusted ones)."""
    sample = Sample.of(runs)
    raw = new_run_p(runs, new)
    p = raw if p is None else p
    low, high = prediction_interval(runs)
    where = "inside" if low <= new <= high else "outside"
    reason = (f"{_short(new, 3)} {where} {_short(low, 3)} .. {_short(high, 3)} (the 95 % prediction interval of "
              f"{sample.n} earlier runs, {_short(sample.mean, 3)} +- {_short(sample.std, 2)}), p = {p:.3f}"
              + (" (Holm)" if p != raw else ""))
    return Verdict(judge(Claim("none"), _direction(new - sample.mean), p), reason, p)


def detectable_shift(differences, alpha: float = ALPHA, power: float = POWER) -> float:
    """The smallest mean shift a one-sample t-test of m ``differences`` finds with probability ``power`` at their
    spread s: (t_{1 - alpha/2, m - 1} + t_{power, m - 1}) s / sqrt(m)."""
    sample = Sample.of(differences)
    return float((stats.t.ppf(1 - alpha / 2, sample.n - 1) + stats.t.ppf(power, sample.n - 1))
                 * sample.std / np.sqrt(sample.n))


def compare_shift(differences) -> Verdict:
    """The claim "no systematic change" over several re-checked settings, each giving one difference (its new
    run minus the mean of its earlier runs): a one-sample t-test of the mean difference against 0, two-sided; the
    reason gives the shift the test could detect (:func:`detectable_shift`) when it finds none."""
    sample = Sample.of(differences)
    if sample.std == 0:
        p = 1.0 if sample.mean == 0 else 0.0
    else:
        p = float(stats.ttest_1samp(np.asarray(differences, dtype=float), 0.0).pvalue)
    reason = (f"mean shift {sample.mean:+.3g} +- {_short(sample.std, 2)} (mean +- std over {sample.n} settings), "
              f"one-sample t p = {p:.3f}")
    if p >= ALPHA:
        reason += f"; the test could detect a shift of {_short(detectable_shift(differences), 2)}"
    return Verdict(judge(Claim("none"), _direction(sample.mean), p), reason, p)


def compare_table(rows: Sequence[tuple]) -> list[Verdict]:
    """Several claims tested together, each row ``(claim, a, b)`` for :func:`compare_groups`,
    ``(claim, xs, groups, "trend")`` for :func:`compare_trend` or ``(claim, groups, "anova")`` for
    :func:`compare_anova`; the p-values are Holm-corrected over the rows."""
    def kind(row: tuple) -> str:
        if len(row) == 4 and row[3] == "trend":
            return "trend"
        if len(row) == 3 and isinstance(row[2], str) and row[2] == "anova":
            return "anova"
        if len(row) == 3 and not isinstance(row[2], str):
            return "groups"
        raise ValueError(f"a row is (claim, a, b), (claim, xs, groups, 'trend') or (claim, groups, 'anova'), "
                         f"got {len(row)} items")

    def raw_p(row: tuple) -> float:
        return {"trend": lambda: trend(row[1], row[2])[1], "anova": lambda: anova_p(row[1])[1],
                "groups": lambda: welch(Sample.of(row[1]), Sample.of(row[2]))[1]}[kind(row)]()

    judges = {"trend": lambda row, p: compare_trend(*row[:3], p),
              "anova": lambda row, p: compare_anova(row[0], row[1], p),
              "groups": lambda row, p: compare_groups(*row, p)}
    raw = [raw_p(row) for row in rows]
    adjusted = holm(raw) if raw else []
    return [judges[kind(row)](row, p) for row, p in zip(rows, adjusted)]


def compare_findings(rows: Sequence[tuple[str, str, tuple]]) -> list[dict]:
    """A table of findings judged together: each row ``(finding, source, comparison)``, ``comparison`` a row of
    :func:`compare_table`; returns ``{"finding", "thesis", "verdict"}`` per row (``thesis``: what the source
    reports), the verdicts Holm-corrected over the rows."""
    verdicts = compare_table([comparison for _, _, comparison in rows])
    return [{"finding": finding, "thesis": source, "verdict": verdict}
            for (finding, source, _), verdict in zip(rows, verdicts)]


__all__ = ["ALPHA", "POWER", "TOLERANCE", "VERDICTS", "Claim", "Sample", "Verdict", "anova_p", "compare_anova",
           "compare_findings", "compare_groups", "compare_new_run", "compare_shift", "compare_table",
           "compare_trend", "compare_value", "detectable_difference", "detectable_shift", "holm", "judge",
           "new_run_p", "prediction_interval", "trend", "welch"]
