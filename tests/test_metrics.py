import numpy as np
import pytest
from scipy import stats

from course_lib.metrics import (
    MAX_DURATION,
    anova,
    cumulative_mean,
    dsp,
    lvi,
    mean_ci,
    moving_average,
    running_mean,
    welch_t_test,
)


def test_moving_average_uses_shorter_windows_at_the_start():
    np.testing.assert_allclose(moving_average(np.array([2.0, 4.0, 6.0, 8.0]), 2), [2, 3, 5, 7])
    rows = moving_average(np.array([[1.0, 1.0, 4.0], [0.0, 3.0, 3.0]]), 3)
    np.testing.assert_allclose(rows, [[1, 1, 2], [0, 1.5, 2]])


def test_mean_ci_matches_the_t_interval():
    runs = np.array([[1.0], [2.0], [3.0], [4.0]])
    mean, half = mean_ci(runs)
    assert mean[0] == pytest.approx(2.5)
    assert half[0] == pytest.approx(3.182446 * np.std([1, 2, 3, 4], ddof=1) / 2, rel=1e-5)
    assert mean_ci(np.array([[5.0]]))[1][0] == 0.0


# Hand-made training curves: 10 failed games, then 10 solved ones (1517 frames).
STEP = np.array([0.0] * 10 + [MAX_DURATION] * 10)


def test_running_mean_has_no_value_before_a_full_window_and_cumulative_mean_is_eq_3_1():
    rm = running_mean(np.array([1.0, 2.0, 3.0, 4.0, 5.0]), 3)
    assert np.isnan(rm[:2]).all()
    np.testing.assert_allclose(rm[2:], [2, 3, 4])
    np.testing.assert_allclose(cumulative_mean([2.0, 4.0, 9.0]), [2, 3, 5])


def test_lvi_counts_the_games_until_the_running_mean_reaches_the_threshold():
    # window 5: after game k >= 11 (1-based) the window holds k - 10 solved games; the mean reaches
    # 0.5 * 1517 with 3 of 5 solved, at game 13, and 1517 itself with 5 of 5, at game 15
    assert lvi(STEP, 0.5, window=5) == 13
    assert lvi(STEP, 1.0, window=5) == 15
    assert lvi(STEP, 0.19, window=5) == 11  # one solved game in the window: 1517 / 5 >= 0.19 * 1517
    assert np.isnan(lvi(np.full(30, 100.0), 0.5, window=5))  # never reached


def test_normalised_lvi_is_the_same_for_a_curve_and_its_scaled_copy():
    # thesis Figures 3.7 and 3.8: a configuration at 0.7 of another's durations has a larger LVI_X but the
    # same normalised LVI
    rng = np.random.default_rng(0)
    curve = np.minimum(MAX_DURATION, np.linspace(0, 1600, 300) + rng.normal(0, 60, 300)).clip(0)
    scaled = 0.7 * curve
    assert lvi(scaled, 0.5, window=20) > lvi(curve, 0.5, window=20)
    for fraction in (0.3, 0.6, 0.9):
        assert lvi(scaled, fraction, window=20, normalized=True) == lvi(
            curve, fraction, window=20, normalized=True
        )
    # the reference is the run's mean duration: 758.5 for STEP, so X = 1 is reached with 3 of 5 solved
    assert lvi(STEP, 1.0, window=5, normalized=True) == 13


def test_dsp_is_the_share_of_long_games_from_the_crossing_on():
    assert dsp(STEP, 0.5, window=5) == 1.0  # from game 13 on, every game is solved
    mixed = np.array([0.0] * 5 + [MAX_DURATION, MAX_DURATION, 0.0, MAX_DURATION, MAX_DURATION, 0.0, 0.0])
    # window 3: the running mean first reaches 0.6 * 1517 at game 7 (1-based: 1517, 1517, 0 -> 2/3 * 1517)
    assert lvi(mixed, 0.6, window=3) == 7
    assert dsp(mixed, 0.6, window=3) == pytest.approx(3 / 6)  # games 7..12: 1517, 0, 1517, 1517, 0, 0
    assert np.isnan(dsp(np.full(20, 10.0), 0.5, window=5))
    with pytest.raises(ValueError, match="fraction"):
        dsp(STEP, 1.5)
    with pytest.raises(ValueError, match="1-D"):
        lvi(np.zeros((2, 3)), 0.5)


def test_anova_and_welch_match_their_hand_computed_statistics():
    a, b, c = np.array([1.0, 2.0, 3.0]), np.array([2.0, 3.0, 4.0]), np.array([6.0, 7.0, 8.0])
    # grand mean 4, group means 2, 3, 7: between SS = 3 (4 + 1 + 9) = 42 on 2 df, within SS = 6 on 6 df
    f, p = anova(a, b, c)
    assert f == pytest.approx((42 / 2) / (6 / 6))
    assert p == pytest.approx(stats.f.sf(21.0, 2, 6))
    t, p2 = welch_t_test(a, c)
    assert t == pytest.approx((2 - 7) / np.sqrt(1 / 3 + 1 / 3))  # both variances are 1
    assert 0 < p2 < 0.01
    assert anova(a, a + 0.0)[1] == pytest.approx(1.0)
    with pytest.raises(ValueError, match="at least 2 groups"):
        anova(a)
    with pytest.raises(ValueError, match="at least 2 values"):
        welch_t_test(a, np.array([1.0]))
