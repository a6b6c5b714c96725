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
        # finished_only trains nothing: a cache that lacks a run fails the comparison instead
        maker.EXPERIMENT.make(tmp_path, backend="local", cache_dir=maker.results_file().parent / "runs", progress=False,
                              finished_only=True)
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


def _fake(values: dict[str, list[float]]) -> dict:
    """A results file whose runs' curves are constant at the given values (one per run)."""
    return {"runs": {name: [{"eval_steps": [1, 2], "eval_returns": [v, v]} for v in vs] for name, vs in values.items()}}


def test_the_ablation_claims_are_read_off_the_nature_table():
    claims = [dqn_ablation.paper_claim(a, b) for a, b in dqn_ablation.FINDINGS]
    assert [(c.direction, c.significant, n) for c, n in claims] == [("higher", False, 5), ("higher", False, 4),
                                                                   ("higher", False, 5)]  # Seaquest: 822.6 < 1003.0


def test_the_ablation_comparison_judges_each_finding_with_holm():
    runs = _fake({"replay + target": [400, 380, 420, 390], "replay, no target": [10, 9, 11, 10],
                  "no replay, target": [300, 250, 320, 280], "neither": [10, 10, 9, 11]})
    rows = dqn_ablation.comparison(runs)
    assert [r["verdict"].verdict for r in rows] == ["agrees", "opposite", "agrees"]
    assert all("(Holm)" in r["verdict"].reason for r in rows) and rows[1]["paper"] == "in 4 of 5 games"


def test_the_rainbow_comparison_uses_the_area_under_each_curve():
    base = [260.0, 270.0, 250.0, 280.0]
    runs = _fake({"all four": base, "DQN": [140, 150, 130, 145], "all but PER": [255, 265, 262, 270],
                  "all but n-step": [140, 130, 135, 150], "all but dueling": [300, 310, 305, 295],
                  "all but Double": [255, 268, 252, 276]})
    verdicts = {r["finding"]: r["verdict"].verdict for r in dqn_rainbow.comparison(runs)}
    assert verdicts["the combination beats plain DQN"] == "agrees"
    assert verdicts["removing dueling hurts"] == "opposite"  # all four lower than without dueling, significantly
    assert verdicts["removing Double changes little"] == "agrees"


@pytest.mark.parametrize("maker", [dqn_ablation, dqn_rainbow])
def test_the_committed_results_get_a_verdict_for_every_finding(maker):
    rows = maker.comparison(maker.load(maker.results_file()))
    assert len(rows) == len(maker.FINDINGS) and all(r["verdict"].p is not None for r in rows)
