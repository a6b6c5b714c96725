"""Lesson 07b's grid: the committed runs match their maker's settings; a tiny grid assembles, summarises and is
judged by the comparison rule."""

import json

import numpy as np
import pytest

from course_lib.results import walk_imitation


def test_the_committed_runs_are_the_grids_runs():
    runs_dir = walk_imitation.results_file().with_name("runs")
    if not runs_dir.exists():
        pytest.skip(f"{runs_dir} not made yet")
    results = walk_imitation.finished()
    files = sorted(runs_dir.glob("*.json"))
    assert sum(len(r) for r in results["runs"].values()) == len(files), "a committed run is not one of the grid's"
    for key, runs in results["runs"].items():
        for run in runs:
            assert len(run["steps"]) == walk_imitation.PLAYBACKS and all(0 < s <= 1000 for s in run["steps"])
            assert all(fell == (s < 1000) or s == 1000 for s, fell in zip(run["steps"], run["fell"]))
            assert len(run["losses"]) == 100 and run["losses"][-1] < run["losses"][0]
    for path in files:
        record = json.loads(path.read_text())
        assert record["timing"]["cpu"] > 0 and record["params"]["epochs"] == 1000


def test_a_tiny_grid_is_summarised_and_judged(tmp_path):
    cells = walk_imitation.cells(("{10}", "{rnn, 10}"))
    results = walk_imitation.run_grid(cells, [0, 1], epochs=12, playbacks=2, n_steps=40, cache_dir=tmp_path,
                                      backend="local", progress=False)
    assert sorted(p.name for p in tmp_path.glob("*.json")) == [
        "net-10-positions-seed-0.json", "net-10-positions-seed-1.json", "net-rnn-10-positions-seed-0.json",
        "net-rnn-10-positions-seed-1.json"]
    per = walk_imitation.per_net(results, "positions")
    assert set(per) == {"{10}", "{rnn, 10}"}
    for v in per.values():
        assert v["time"].shape == (2,) and np.all((v["time"] > 0) & (v["time"] <= 40 * 0.016 + 1e-9))
        assert v["walked"].dtype == bool and np.all(v["rmse"] > 0)
    share, stable = walk_imitation.findings(results, "positions")
    assert share["verdict"].verdict in ("agrees", "not reproduced")
    assert "{rnn, 10}" in stable["finding"] and stable["verdict"].p is not None
    assert stable["finding"].endswith(", {10}")  # judged against the steadiest rival, here the only one
    again = walk_imitation.run_grid(cells, [0, 1], epochs=12, playbacks=2, n_steps=40, cache_dir=tmp_path,
                                    backend="local", progress=False)
    assert json.dumps(again) == json.dumps(results)  # every run found in the cache, the same file
    with pytest.raises(ValueError, match="target"):
        walk_imitation.run_one("{10}", "speeds", 0, epochs=1, playbacks=1, n_steps=5)
