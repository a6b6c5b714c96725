"""The committed DQN result files still match the makers that wrote them, and the grid helpers work."""

import json

import numpy as np
import pytest

from course_lib.results import dqn_ablation, dqn_rainbow


@pytest.mark.parametrize("maker", [dqn_ablation, dqn_rainbow])
def test_committed_results_match_their_maker(maker):
    if not maker.results_file().exists():
        pytest.skip(f"{maker.results_file()} not made yet")
    results = maker.load(maker.results_file())
    assert results["configs"] == json.loads(json.dumps(maker.configs())), "configs changed: re-make them"
    assert results["steps"] == maker.STEPS and len(results["seeds"]) == maker.SEEDS >= 5
    for name, runs in results["runs"].items():
        assert len(runs) == maker.SEEDS
        steps, returns = maker.curves(results, name)
        assert steps[-1] == maker.STEPS and returns.shape == (maker.SEEDS, len(steps))
        assert np.all((returns >= 0) & (returns <= 500))
    assert maker.results_file().with_name("README.md").read_text().startswith("# Results:")


def test_committed_runs_are_cached_and_reassemble_to_the_committed_file(tmp_path):
    """`make` on a fresh clone finds every committed run in the cache and writes the same file again."""
    for maker in (dqn_ablation, dqn_rainbow):
        maker.make(tmp_path, backend="local", cache_dir=maker.results_file().parent / "runs", progress=False)
        assert (tmp_path / maker.results_file().name).read_bytes() == maker.results_file().read_bytes()


def test_grid_summary_and_value_check_on_a_tiny_run(tmp_path):
    tiny = dqn_ablation.configs(learning_starts=50, epsilon_steps=100, hidden=(8,))
    results = dqn_ablation.run_grid({"replay + target": tiny["replay + target"]}, [0, 1], 200, tmp_path,
                                    eval_every=100, eval_episodes=2, backend="local", progress=False)
    (row,) = dqn_ablation.summary(results)
    assert row["seeds"] == 2 and 8 <= row["best"] <= 500 and row["final"] <= row["best"]
    assert row["actual"] > 0
    steps, returns = dqn_ablation.curves(results, "replay + target")
    np.testing.assert_array_equal(steps, [100, 200])
