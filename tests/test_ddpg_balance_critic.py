"""The critic-precision measurement of the torque balance: a tiny fit scores itself in the task's units, and the
committed file matches its maker and cache."""

import numpy as np
import pytest

from course_lib.results import ddpg_balance_critic as critic


def test_the_fall_data_hold_discounted_returns_of_whole_episodes():
    obs, actions, g, episodes = critic.fall_data(1, 300)
    assert obs.shape == (len(g), 27) and actions.shape == (len(g), 12) and len(g) >= 300
    assert np.all(np.abs(actions) <= 1) and np.all(np.diff(episodes) >= 0)
    last = g[episodes == episodes[0]][-1]
    assert last == pytest.approx(0.01 * (1 - 0.1 * np.abs(actions[episodes == episodes[0]][-1]).mean()) - 0.1, abs=1e-5)


def test_a_tiny_fit_is_scored_in_the_task_units():
    small, large = (critic.fit(c, 1e-3, 1, steps=20, data_steps=300) for c in (1.0, 100.0))
    assert small["g_std"] == large["g_std"] and small["held_out"] == large["held_out"] > 0
    assert small["relative_rmse"] == pytest.approx(small["rmse"] / small["g_std"], rel=1e-2)


def test_committed_file_matches_its_maker_and_cache():
    if not critic.EXPERIMENT.file("critic.json").exists():
        pytest.skip("ddpg_balance_critic not made yet")
    (cells,) = critic.EXPERIMENT.finished()
    committed = critic.load()["cells"]
    assert list(committed) == list(critic.CELLS) == list(cells)
    for name, (run,) in cells.items():
        assert committed[name]["rmse"] == run["rmse"] and committed[name]["reward_scale"] == critic.CELLS[name][0]
