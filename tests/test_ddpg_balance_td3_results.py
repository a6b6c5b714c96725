"""Lesson 08's TD3 against DDPG on the cart-pole balance: the committed file matches its maker and cache, and a
tiny run measures what the lesson reads."""

import numpy as np
import pytest

from course_lib.results import ddpg_balance_td3


def test_committed_results_match_their_maker_and_cache():
    if not ddpg_balance_td3.results_file().exists():
        pytest.skip(f"{ddpg_balance_td3.results_file()} not made yet")
    results = ddpg_balance_td3.load()
    assert results["steps"] == ddpg_balance_td3.STEPS and results["seeds"] == list(range(ddpg_balance_td3.SEEDS))
    assert results["settings"] == ddpg_balance_td3.SETTINGS and list(results["runs"]) == list(ddpg_balance_td3.VARIANTS)
    (again,) = ddpg_balance_td3.EXPERIMENT.finished()  # the committed cache alone
    assert again == results["runs"]
    for name in results["runs"]:
        seconds = ddpg_balance_td3.measured(results, name, "seconds")
        assert all(0 < s <= 20 for s in seconds)
        bias = np.array(ddpg_balance_td3.measured(results, name, "q")) - ddpg_balance_td3.measured(results, name, "return")
        np.testing.assert_allclose(ddpg_balance_td3.measured(results, name, "bias"), bias, atol=2e-4)


def test_a_tiny_run_measures_the_balance_time_and_the_bias(monkeypatch):
    monkeypatch.setattr(ddpg_balance_td3, "SETTINGS", dict(critic_learning_starts=50, actor_learning_starts=50))
    monkeypatch.setattr(ddpg_balance_td3, "UPRIGHT_EPISODES", 2)
    monkeypatch.setattr(ddpg_balance_td3, "BIAS_EPISODES", 1)
    run = ddpg_balance_td3.run_one(ddpg_balance_td3.VARIANTS["TD3"], seed=0, steps=100)
    assert set(run) == {"seconds", "q", "return", "bias"} and 0 < run["seconds"] <= 20
    assert run["bias"] == pytest.approx(run["q"] - run["return"], abs=2e-4)
