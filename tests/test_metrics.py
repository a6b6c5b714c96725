import numpy as np
import pytest

from course_lib.metrics import mean_ci, moving_average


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
