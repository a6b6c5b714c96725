"""Lesson 09's ablation of PPO's switches: each cell flips exactly one switch of the lambda grid's default, the
expected claims cover the flipped cells, and the committed file matches its maker and reassembles from its
cache."""

import json

import pytest

from course_lib.agents.ppo import PPOConfig
from course_lib.results import ppo_ablation, ppo_pendulum


def test_each_cell_flips_one_switch_of_the_default():
    cells = ppo_ablation.configs()
    default = cells[ppo_ablation.DEFAULT]
    assert default == {**ppo_pendulum.BASE, "gae_lambda": 0.95}
    assert set(ppo_ablation.EXPECTED) == set(cells) - {ppo_ablation.DEFAULT}
    base = PPOConfig(**default)
    for name in ppo_ablation.EXPECTED:
        flipped = PPOConfig(**cells[name])
        changed = [key for key in vars(base) if getattr(base, key) != getattr(flipped, key)]
        assert len(changed) == 1, (name, changed)


def test_the_grid_runs_seed_by_seed_and_assembles_what_it_has():
    keys = list(ppo_ablation.grid_runs())
    assert len(keys) == len(ppo_ablation.CELLS) * ppo_ablation.SEEDS
    assert keys[: len(ppo_ablation.CELLS)] == [f"{name} seed=0" for name in ppo_ablation.CELLS]
    found = {f"{ppo_ablation.DEFAULT} seed=0": {"r": 0}, f"{ppo_ablation.DEFAULT} seed=2": {"r": 2},
             "value clipping on seed=1": {"r": 1}}
    results = ppo_ablation.assemble(found)
    assert results["seeds"] == {ppo_ablation.DEFAULT: [0, 2], "value clipping on": [1]}
    assert results["runs"][ppo_ablation.DEFAULT] == [{"r": 0}, {"r": 2}]
    assert list(results["configs"]) == [ppo_ablation.DEFAULT, "value clipping on"]


def test_committed_results_match_their_maker(tmp_path):
    if not ppo_ablation.results_file().exists():
        pytest.skip(f"{ppo_ablation.results_file()} not made yet")
    results = ppo_ablation.load()
    assert results["configs"] == json.loads(json.dumps(ppo_ablation.configs())), "configs changed: re-make them"
    assert results["seeds"] == {name: list(range(ppo_ablation.SEEDS)) for name in ppo_ablation.CELLS}
    for row in ppo_pendulum.summary(results):
        assert row["seeds"] == ppo_ablation.SEEDS and -2000 < row["final"] < 0
    assert ppo_ablation.finished()["runs"] == results["runs"]
    ppo_ablation.EXPERIMENT.make(
        tmp_path, backend="local", cache_dir=ppo_ablation.results_file().parent / "runs", progress=False,
        finished_only=True,  # trains nothing: a cache that lacks a run fails the comparison instead
    )
    assert (tmp_path / "ablation.json").read_bytes() == ppo_ablation.results_file().read_bytes()


def test_findings_judge_every_flipped_cell_on_both_measures():
    steps = list(range(5000, 25001, 5000))
    def run(level):
        return {"eval_steps": steps, "eval_returns": [level] * len(steps)}
    levels = {ppo_ablation.DEFAULT: [-200, -210, -190], "value clipping on": [-900, -950, -920],
              "entropy bonus 0.01": [-205, -195, -200], "advantage normalisation off": [-150, -160, -155],
              "observation normalisation on": [-400, -420, -410]}
    results = {"runs": {name: [run(x) for x in xs] for name, xs in levels.items()}}
    verdicts = {row["finding"]: row["verdict"].verdict for row in ppo_ablation.findings(results)}
    assert len(verdicts) == len(ppo_ablation.EXPECTED) * len(ppo_ablation.MEASURES)
    assert verdicts["value clipping on: final return"] == "agrees"
    assert verdicts["entropy bonus 0.01: mean return over the run"] == "agrees"
    assert verdicts["advantage normalisation off: final return"] == "opposite"
    assert verdicts["observation normalisation on: final return"] == "not reproduced"
    results["runs"]["entropy bonus 0.01"] = results["runs"]["entropy bonus 0.01"][:1]  # one seed: not judged
    assert "entropy bonus 0.01" not in ppo_ablation.judged(results)
    assert len(ppo_ablation.findings(results)) == 3 * len(ppo_ablation.MEASURES)


def test_the_default_cell_repeats_the_lambda_grids_runs():
    """The default cell and ppo_pendulum's lambda = 0.95 cell are the same runs made twice: the same results."""
    ablation = json.loads(ppo_ablation.results_file().read_text())
    pendulum = ppo_pendulum.load()
    mine, theirs = ablation["runs"][ppo_ablation.DEFAULT], pendulum["runs"]["lambda=0.95"]
    assert len(mine) == len(theirs) == ppo_ablation.SEEDS
    assert json.dumps(mine, sort_keys=True) == json.dumps(theirs, sort_keys=True)
