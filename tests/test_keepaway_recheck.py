"""The re-check of lesson 06's keepaway grid after the world-model revision: a tiny make runs one seed per cell
through keepaway_dqn's own grids, judges each new run against the old cell's prediction interval and the shift
over the cells, and writes the table into its README; the committed re-check repeats the grid's seed-0 runs'
parameters exactly."""

import json

import numpy as np
import pytest
from test_keepaway_results import tiny  # noqa: F401 (the grid's tiny cells and sizes, a fixture)

from course_lib import compare
from course_lib.results import keepaway_dqn, keepaway_dqn_recheck
from course_lib.results.__main__ import main
from course_lib.results.grid import _json_round_trip, cache_name

def old_grid(new: dict, offsets: dict[str, tuple[float, ...]]) -> dict:
    """A stand-in for the old grid: each cell's runs are the new run moved by its offsets, seed 0 first."""
    return dict(new, seeds=[0, 1, 2], champion_seeds=[0, 1, 2],
                runs={name: [dict(runs[0], final_hold=runs[0]["final_hold"] + d) for d in offsets[name]]
                      for name, runs in new["runs"].items()})


def test_a_tiny_recheck_judges_each_cell_and_the_shift_and_writes_its_table(tiny, tmp_path, monkeypatch):
    shifted = {"meta-state 2": (-1.0, 0.0, 1.0), "heterogeneous": (20.0, 21.0, 19.0)}
    holder = {}
    monkeypatch.setattr(keepaway_dqn_recheck, "old_results", lambda: holder["old"])
    new = keepaway_dqn.run_grid(**keepaway_dqn_recheck.settings(), cache_dir=tmp_path / "runs", progress=False)
    holder["old"] = old_grid(new, shifted)
    assert main(["make", "keepaway_dqn_recheck", "--out", str(tmp_path), "--local"]) == 0  # all from the cache
    assert sorted(p.name for p in (tmp_path / "runs").glob("*.json")) == sorted(
        f"{cache_name(k)}.json" for k in keepaway_dqn_recheck.EXPERIMENT.runs())
    assert len(list((tmp_path / "runs").glob("*seed-0.json"))) == 2  # one seed per cell, champion cells too
    checks = json.loads((tmp_path / "verdicts.json").read_text())
    rows = {row["cell"]: row for row in checks["cells"]}
    assert list(rows) == ["meta-state 2", "heterogeneous"] and checks["missing"] == []
    assert rows["meta-state 2"]["inside"] and rows["meta-state 2"]["verdict"] == "agrees"
    assert not rows["heterogeneous"]["inside"] and rows["heterogeneous"]["verdict"] == "not reproduced"
    assert checks["outside"] == ["heterogeneous"]
    raw = [row["p"] for row in checks["cells"]]
    assert [row["p_holm"] for row in checks["cells"]] == pytest.approx(list(compare.holm(raw)))
    assert "(Holm)" in rows["heterogeneous"]["reason"]
    assert rows["heterogeneous"]["old_same_seed"] == pytest.approx(rows["heterogeneous"]["new"] + 20.0)
    assert checks["remake_cpu"] == {"heterogeneous": round(rows["heterogeneous"]["cpu"] * 3)}
    assert all(b["identical"] for b in checks["benchmarks"].values())  # the same seeds, the same code
    readme = (tmp_path / "README.md").read_text()
    assert "| heterogeneous | 3 |" in readme and "**outside**" in readme and "to be re-made: heterogeneous" in readme
    # the cells all inside and the shift not significant: the grid stands
    holder["old"] = old_grid(new, {name: (-1.0, 0.0, 1.0) for name in tiny})
    calm = keepaway_dqn_recheck.checks(tmp_path / "runs")
    assert calm["remake_cpu"] == {} and calm["shift"]["verdict"] == "agrees"
    assert keepaway_dqn_recheck.reading(calm).endswith("the grid stands and is not re-made.")
    # a cell just outside its interval, not significant once corrected over the cells: named, not re-made
    edge = compare.prediction_interval(np.array([-1.0, 0.0, 1.0]))[1] + 0.01
    holder["old"] = old_grid(new, {"meta-state 2": (-1.0, 0.0, 1.0), "heterogeneous": (-edge - 1, -edge, -edge + 1)})
    near = keepaway_dqn_recheck.checks(tmp_path / "runs")
    assert near["outside"] == ["heterogeneous"] and near["remake_cpu"] == {}
    assert "No cell's change is significant after Holm over the 2 checked cells, nor" in keepaway_dqn_recheck.reading(near)


def test_a_recheck_in_progress_names_the_cells_still_missing(tiny, tmp_path, monkeypatch):
    monkeypatch.setattr(keepaway_dqn_recheck, "old_results", lambda: {"runs": {}, "benchmarks": {}})
    checks = keepaway_dqn_recheck.checks(tmp_path / "runs")
    assert checks["cells"] == [] and checks["missing"] == list(tiny) and checks["shift"] is None
    assert keepaway_dqn_recheck.reading(checks).startswith("0 of 2 cells re-checked. Not yet re-checked: meta-state 2")


def test_the_recheck_repeats_the_committed_grids_seed_0_runs_exactly():
    old = keepaway_dqn.EXPERIMENT.folder / "runs"
    runs = keepaway_dqn_recheck.EXPERIMENT.runs()
    assert len(runs) == len(keepaway_dqn.BENCHMARKS) + len(keepaway_dqn.CELLS)
    for key, params in runs.items():
        record = json.loads((old / f"{cache_name(key)}.json").read_text())
        assert record["params"] == _json_round_trip(params), key
