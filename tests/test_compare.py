"""The comparison rule: every verdict of the rule's table, Holm's correction, the detectable difference, trends
and numeric matches."""

import numpy as np
import pytest
from scipy import stats

from course_lib.compare import (
    ALPHA, TOLERANCE, Claim, Sample, anova_p, compare_anova, compare_findings, compare_groups, compare_new_run,
    compare_shift, compare_table, compare_trend, compare_value, detectable_difference, detectable_shift, holm, judge,
    new_run_p, prediction_interval, welch,
)

HIGH = np.array([10.0, 11.0, 12.0, 11.5])
LOW = np.array([5.0, 6.0, 5.5, 6.5])
NEAR = np.array([10.5, 11.0, 11.8, 12.2])


@pytest.mark.parametrize("claim, ours, p, expected", [
    (Claim("higher"), "higher", 0.01, "agrees"),
    (Claim("higher"), "higher", 0.20, "same direction, not significant"),
    (Claim("higher"), "lower", 0.20, "opposite direction, not significant"),
    (Claim("higher"), "lower", 0.01, "opposite"),
    (Claim("lower"), "lower", 0.01, "agrees"),
    (Claim("higher", significant=False), "higher", 0.20, "agrees"),
    (Claim("higher", significant=False), "lower", 0.01, "opposite"),
    (Claim("none"), "higher", 0.20, "agrees"),
    (Claim("none"), "lower", 0.01, "not reproduced"),
])
def test_the_rule_gives_each_verdict(claim, ours, p, expected):
    assert judge(claim, ours, p) == expected


def test_bad_directions_are_refused():
    with pytest.raises(ValueError, match="direction"):
        Claim("up")
    with pytest.raises(ValueError, match="direction"):
        judge(Claim("higher"), "up", 0.5)


def test_two_groups_agree_when_apart_in_the_claimed_direction():
    verdict = compare_groups(Claim("higher"), HIGH, LOW)
    assert verdict.agrees and verdict.p < ALPHA
    assert verdict.p == pytest.approx(stats.ttest_ind(HIGH, LOW, equal_var=False).pvalue)
    assert compare_groups(Claim("lower"), HIGH, LOW).verdict == "opposite"


def test_close_groups_report_what_the_test_could_detect():
    verdict = compare_groups(Claim("higher"), NEAR, HIGH)
    assert verdict.verdict == "same direction, not significant"
    assert "could detect a difference of" in verdict.reason
    assert compare_groups(Claim("none"), NEAR, HIGH).agrees


def test_welch_from_summaries_equals_scipy_on_the_runs():
    t, p = welch(Sample.of(HIGH), Sample.of(LOW))
    reference = stats.ttest_ind(HIGH, LOW, equal_var=False)
    assert (t, p) == pytest.approx((reference.statistic, reference.pvalue))


def test_constant_samples_do_not_give_nan():
    assert welch(Sample.of([3.0, 3.0]), Sample.of([3.0, 3.0])) == (0.0, 1.0)
    assert welch(Sample.of([4.0, 4.0]), Sample.of([3.0, 3.0]))[1] == 0.0


def test_samples_need_two_finite_runs():
    with pytest.raises(ValueError, match="at least 2 finite"):
        Sample.of([1.0])
    with pytest.raises(ValueError, match="at least 2 finite"):
        Sample.of([1.0, np.nan])


@pytest.mark.slow
def test_the_detectable_difference_is_found_with_the_stated_power():
    a, b = Sample(0.0, 1.0, 4), Sample(0.0, 1.0, 4)
    delta = detectable_difference(a, b)
    rng = np.random.default_rng(0)
    found = np.mean([stats.ttest_ind(rng.normal(delta, 1, 4), rng.normal(0, 1, 4), equal_var=False).pvalue < ALPHA
                     for _ in range(4000)])
    assert 0.72 < found < 0.88  # the normal-approximation formula at power 0.8, for 4 runs a side
    assert detectable_difference(Sample(0, 1, 20), Sample(0, 1, 20)) < delta  # more runs detect smaller gaps


def test_holm_matches_its_definition():
    p = np.array([0.01, 0.04, 0.03, 0.005])
    # sorted 0.005, 0.01, 0.03, 0.04 scaled by 4, 3, 2, 1: 0.02, 0.03, 0.06, 0.04 -> running max 0.02, 0.03, 0.06, 0.06
    assert holm(p) == pytest.approx([0.03, 0.06, 0.06, 0.02])
    assert holm([0.5]) == pytest.approx([0.5])
    with pytest.raises(ValueError, match="p-values"):
        holm([1.5])


def test_a_table_corrects_its_p_values_and_can_lose_significance():
    rng = np.random.default_rng(1)
    borderline = (Claim("higher"), HIGH, HIGH - 2.0)
    alone = compare_groups(*borderline)
    table = compare_table([borderline] + [(Claim("none"), rng.normal(0, 1, 4), rng.normal(0, 1, 4))
                                          for _ in range(4)])
    assert alone.p < table[0].p and "(Holm)" in table[0].reason
    assert alone.agrees and not table[0].agrees


def test_a_trend_follows_spearman_over_all_runs():
    groups = [np.array([1.0, 2.0]), np.array([2.5, 3.0]), np.array([4.0, 3.5])]
    verdict = compare_trend(Claim("higher"), [2, 4, 8], groups)
    rho, p = stats.spearmanr([2, 2, 4, 4, 8, 8], np.concatenate(groups))
    assert verdict.p == pytest.approx(p) and verdict.agrees
    assert compare_trend(Claim("lower"), [2, 4, 8], groups).verdict == "opposite"
    table = compare_table([(Claim("higher"), [2, 4, 8], groups, "trend")])
    assert table[0].p == pytest.approx(p)
    with pytest.raises(ValueError, match="trend"):
        compare_trend(Claim("higher"), [2, 4], groups[:2])


def test_a_bad_table_row_is_refused():
    with pytest.raises(ValueError, match="row is"):
        compare_table([(Claim("higher"), HIGH, LOW, "other")])


def test_numbers_match_within_the_one_tolerance():
    assert compare_value(0.47, 0.58).agrees and compare_value(0.59, 0.71).agrees  # -19 % and -17 %
    assert not compare_value(0.40, 0.58).agrees  # -31 %
    assert compare_value(1 + TOLERANCE, 1.0).agrees and not compare_value(1 + TOLERANCE + 1e-9, 1.0).agrees
    with pytest.raises(ValueError, match="non-zero"):
        compare_value(1.0, 0.0)


def test_a_sample_of_other_units_is_named_in_the_reason():
    policy = Sample(11.2, 7.1, 1000, unit="episodes")
    verdict = compare_groups(Claim("higher"), [16.0, 17.5, 18.0, 15.2], policy)
    assert "4 runs and 1000 episodes" in verdict.reason and verdict.agrees
    assert "4 and 4 runs" in compare_groups(Claim("higher"), HIGH, LOW).reason


def test_reasons_print_plain_numbers():
    verdict = compare_groups(Claim("higher"), [260.0, 270.0, 250.0, 280.0], [255.0, 265.0, 262.0, 150.0])
    assert "265 +- 13 vs 233 +- 55" in verdict.reason and verdict.reason.endswith("detect a difference of 110")
    assert compare_value(0.47, 0.58).reason == "0.470 vs 0.580: -19% (tolerance 20%)"


def test_an_anova_judges_a_claim_of_no_difference_among_groups():
    groups = [np.array([1.0, 2.0, 1.5]), np.array([1.2, 1.9, 1.4]), np.array([1.1, 2.1, 1.6])]
    verdict = compare_anova(Claim("none"), groups)
    assert verdict.agrees and verdict.p == pytest.approx(stats.f_oneway(*groups).pvalue)
    apart = groups[:2] + [groups[2] + 10.0]
    assert compare_anova(Claim("none"), apart).verdict == "not reproduced"
    assert anova_p([[2.0, 2.0], [2.0, 2.0]]) == (0.0, 1.0) and anova_p([[2.0, 2.0], [3.0, 3.0]])[1] == 0.0
    with pytest.raises(ValueError, match="no difference"):
        compare_anova(Claim("higher"), groups)
    with pytest.raises(ValueError, match="at least 2 groups"):
        anova_p([[1.0, 2.0]])
    table = compare_table([(Claim("none"), apart, "anova"), (Claim("higher"), HIGH, LOW)])
    assert table[0].verdict == "not reproduced" and "(Holm)" in table[0].reason
    assert table[0].p == pytest.approx(min(1.0, 2 * min(stats.f_oneway(*apart).pvalue,
                                                         stats.ttest_ind(HIGH, LOW, equal_var=False).pvalue)))


def test_findings_are_labelled_rows_of_one_table():
    rows = [("a beats b", "a > b", (Claim("higher"), HIGH, LOW)), ("c like d", "no difference", (Claim("none"), NEAR, HIGH))]
    found = compare_findings(rows)
    assert [row["finding"] for row in found] == ["a beats b", "c like d"] and found[1]["thesis"] == "no difference"
    assert [row["verdict"] for row in found] == compare_table([row[2] for row in rows])


def test_the_prediction_interval_covers_one_new_run_at_its_level():
    low, high = prediction_interval(HIGH)
    half = stats.t.ppf(0.975, 3) * HIGH.std(ddof=1) * np.sqrt(1 + 1 / 4)
    assert (low, high) == pytest.approx((HIGH.mean() - half, HIGH.mean() + half))
    rng = np.random.default_rng(0)
    inside = []
    for _ in range(4000):
        old, new = rng.normal(0, 1, 4), rng.normal(0, 1)
        a, b = prediction_interval(old)
        inside.append(a <= new <= b)
    assert 0.94 < np.mean(inside) < 0.96  # exact for normal runs, whatever their mean and spread


def test_a_new_run_agrees_exactly_when_inside_its_interval():
    low, high = prediction_interval(HIGH)
    for new, where in [(HIGH.mean(), "inside"), (high - 1e-6, "inside"), (high + 1e-6, "outside"),
                       (low - 1.0, "outside")]:
        verdict = compare_new_run(HIGH, new)
        assert verdict.agrees == (where == "inside") and f" {where} " in verdict.reason
        assert verdict.verdict in ("agrees", "not reproduced")
    assert compare_new_run(HIGH, high).p == pytest.approx(ALPHA)  # the interval's edge is the test's level
    assert new_run_p(HIGH, high + 1e-6) < ALPHA
    corrected = compare_new_run(HIGH, high + 1e-6, p=0.4)  # a table's Holm-adjusted p-value decides
    assert corrected.agrees and " outside " in corrected.reason and "p = 0.400 (Holm)" in corrected.reason
    assert compare_new_run([2.0, 2.0], 2.0).p == 1.0 and compare_new_run([2.0, 2.0], 2.5).p == 0.0
    with pytest.raises(ValueError, match="finite"):
        compare_new_run(HIGH, float("nan"))


def test_a_shift_is_a_one_sample_t_test_and_names_what_it_could_detect():
    rng = np.random.default_rng(2)
    noise = rng.normal(0, 1, 16)
    calm, moved = compare_shift(noise), compare_shift(noise + 2.0)
    assert calm.p == pytest.approx(stats.ttest_1samp(noise, 0.0).pvalue) and calm.agrees
    assert "could detect a shift of" in calm.reason
    assert moved.verdict == "not reproduced" and moved.p < ALPHA
    assert f"mean shift {(noise + 2.0).mean():+.3g} +- {noise.std(ddof=1):.2g}" in moved.reason
    assert compare_shift([0.0, 0.0]).p == 1.0


@pytest.mark.slow
def test_the_detectable_shift_is_found_with_the_stated_power():
    differences = np.linspace(-1.6, 1.6, 16)
    delta, spread = detectable_shift(differences), differences.std(ddof=1)
    rng = np.random.default_rng(0)
    found = np.mean([stats.ttest_1samp(rng.normal(delta, spread, 16), 0.0).pvalue < ALPHA for _ in range(4000)])
    assert 0.76 < found < 0.84  # (t_{0.975} + t_{0.8}) s / sqrt(m), close to exact for 16 settings
