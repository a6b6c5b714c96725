"""Discounted returns and tail sums by hand."""

import numpy as np
import pytest

from course_lib.returns import discounted_cumsum, discounted_return


def test_discounted_return_by_hand():
    assert discounted_return(np.array([1.0, 2.0, 4.0]), 0.5) == pytest.approx(1 + 1 + 1)
    assert discounted_return(np.array([]), 0.9) == 0.0
    # semi-Markov: steps of durations 2 and 3, so the rewards are discounted by gamma^0, gamma^2, gamma^5
    assert discounted_return([1.0, 1.0, 1.0], 0.5, elapsed=[2, 3, 1]) == pytest.approx(1 + 0.25 + 0.5**5)
    with pytest.raises(ValueError, match="gamma"):
        discounted_return(np.array([1.0]), 1.5)
    with pytest.raises(ValueError, match="1-D"):
        discounted_return(np.ones((2, 2)), 0.5)
    with pytest.raises(ValueError, match="elapsed"):
        discounted_return([1.0, 2.0], 0.5, elapsed=[1.0])


def test_discounted_cumsum_gives_every_tail_return_and_stops_at_zero_discounts():
    rewards = np.array([1.0, 2.0, 4.0])
    np.testing.assert_allclose(discounted_cumsum(rewards, 0.5), [3.0, 4.0, 4.0])
    assert discounted_cumsum(rewards, 0.5)[0] == pytest.approx(discounted_return(rewards, 0.5))
    # an episode boundary after step 1: d_1 = 0 cuts the sum there
    np.testing.assert_allclose(discounted_cumsum(rewards, [0.5, 0.0, 0.5]), [2.0, 2.0, 4.0])
    columns = discounted_cumsum(np.stack([rewards, 2 * rewards], axis=1), 0.5)
    np.testing.assert_allclose(columns[:, 1], 2 * columns[:, 0])
    with pytest.raises(ValueError, match="shape"):
        discounted_cumsum(np.ones((2, 2, 2)), 0.5)
