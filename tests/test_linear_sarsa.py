"""Semi-gradient Sarsa with tile coding on Mountain Car (course_lib.agents.linear_sarsa)."""

import numpy as np
import pytest

from course_lib.agents import linear_sarsa


def test_sarsa_update_by_hand():
    w = np.zeros((3, 4))
    w[1] = [1.0, 2.0, 0.0, 0.0]
    w[2] = [0.0, 0.0, 3.0, 1.0]
    phi, next_phi = np.array([1.0, 1.0, 0, 0]), np.array([0, 0, 1.0, 1.0])
    delta = linear_sarsa.sarsa_update(w, phi, 1, -1.0, next_phi, 2, False, alpha=0.1, gamma=0.5)
    assert delta == pytest.approx(-1.0 + 0.5 * 4.0 - 3.0)
    np.testing.assert_allclose(w[1], [1.0 - 0.2, 2.0 - 0.2, 0, 0])
    np.testing.assert_allclose(w[2], [0, 0, 3.0, 1.0])  # other actions' rows are untouched
    delta = linear_sarsa.sarsa_update(w, phi, 1, -1.0, next_phi, 2, True, alpha=0.1, gamma=0.5)
    assert delta == pytest.approx(-1.0 - 2.6)  # no bootstrapping from a terminal state


def test_sarsa_mountain_car_runs_reproducibly():
    first = linear_sarsa.sarsa_mountain_car(episodes=3, seed=4, snapshot_episodes=(2,))
    second = linear_sarsa.sarsa_mountain_car(episodes=3, seed=4)
    np.testing.assert_array_equal(first.steps, second.steps)
    assert np.all(first.steps > 0) and not first.truncated.any()
    # the lifted limit: the first, exploratory episode is longer than gymnasium's 200 steps
    assert first.steps[0] > 200
    assert set(first.snapshots) == {2} and np.any(first.weights != 0)
    capped = linear_sarsa.sarsa_mountain_car(episodes=1, max_episode_steps=50, seed=4)
    assert capped.steps[0] == 50 and capped.truncated[0]


def test_cost_to_go_is_minus_the_best_action_value():
    result = linear_sarsa.sarsa_mountain_car(episodes=1, seed=0)
    positions, velocities = np.linspace(-1.2, 0.5, 5), np.linspace(-0.07, 0.07, 4)
    surface = linear_sarsa.cost_to_go(result.weights, result.coder, positions, velocities)
    assert surface.shape == (5, 4)
    state = np.array([positions[2], velocities[1]])
    assert surface[2, 1] == pytest.approx(-np.max(result.weights @ result.coder.features(state)))
