"""Schedules by hand."""

import numpy as np
import pytest

from course_lib.schedules import exponential_schedule, linear_schedule


def test_linear_schedule_clamps_at_both_ends():
    assert linear_schedule(0, 1.0, 0.1, 100) == 1.0
    assert linear_schedule(50, 1.0, 0.1, 100) == pytest.approx(0.55)
    assert linear_schedule(500, 1.0, 0.1, 100) == pytest.approx(0.1)
    assert linear_schedule(-5, 1.0, 0.1, 100) == 1.0 and linear_schedule(3, 1.0, 0.1, 0) == 0.1


def test_exponential_schedule_is_eq_2_25():
    assert exponential_schedule(2500, 0.9, 0.001, 2500) == pytest.approx(0.001 + 0.899 * np.exp(-1))
    with pytest.raises(ValueError, match="decay"):
        exponential_schedule(1, 1.0, 0.0, 0)
