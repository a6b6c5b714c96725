"""Lesson 09's lambda ablation: the committed file matches its maker and reassembles from its cache; the
summary works on a tiny grid."""

import json

import numpy as np
import pytest

from course_lib.results import ppo_pendulum


def test_committed_results_match_their_maker(tmp_path):
    if not ppo_pendulum.results_file().exists():
        pytest.skip(f"{ppo_pendulum.results_file()} not made yet")
    results = ppo_pendulum.load()
    assert results["configs"] == json.loads(json.dumps(ppo_pendulum.configs())), (
        "configs changed: re-make them"
    )
    assert results["steps"] == ppo_pendulum.STEPS and len(results["seeds"]) == ppo_pendulum.SEEDS >= 5
    for name in ppo_pendulum.CELLS:
        steps, returns = ppo_pendulum.curves(results, name)
        assert steps[-1] == ppo_pendulum.STEPS and returns.shape == (ppo_pendulum.SEEDS, len(steps))
        assert np.all((returns <= 0) & (returns > -2000))  # Pendulum's 200 steps cost at most ~16.3 each
    assert ppo_pendulum.results_file().with_name("README.md").read_text().startswith("# Results:")
    # a fresh clone's `make` finds every run in the committed cache and writes the same file again
    ppo_pendulum.EXPERIMENT.make(
        tmp_path, backend="local", cache_dir=ppo_pendulum.results_file().parent / "runs", progress=False,
        finished_only=True,  # trains nothing: a cache that lacks a run fails the comparison instead
    )
    assert (tmp_path / "pendulum.json").read_bytes() == ppo_pendulum.results_file().read_bytes()


def test_summary_on_a_tiny_grid(tmp_path):
    cells = ppo_pendulum.configs(n_steps=64, batch_size=32, n_epochs=1)
    results = ppo_pendulum.run_grid(
        {"lambda=1": cells["lambda=1"]},
        [0, 1],
        256,
        tmp_path,
        eval_every=128,
        eval_episodes=1,
        backend="local",
        progress=False,
    )
    (row,) = ppo_pendulum.summary(results, last=2)
    assert row["seeds"] == 2 and -2000 < row["final"] < 0 and row["final_ci"] >= 0
    steps, _ = ppo_pendulum.curves(results, "lambda=1")
    np.testing.assert_array_equal(steps, [128, 256])
    assert len(results["runs"]["lambda=1"][0]["approx_kl"]) == 256 // 64
    assert sorted(p.name for p in tmp_path.glob("*.json")) == ["lambda-1-seed-0.json", "lambda-1-seed-1.json"]
