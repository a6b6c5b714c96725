"""The experiment protocol (course_lib.results.protocol): a grid's run order and keys, a maker's sizes and files,
the generated README with the lab report, the shared History and summary conversions; and every
maker's committed files regenerate byte for byte from its committed cache."""

import dataclasses
import json
import pkgutil
import re

import numpy as np
import pytest

from course_lib.metrics import mean_ci
from course_lib.results import RESULTS_DIR, grid
from course_lib.results.__main__ import _module, main, makers
from course_lib.results.grid import Grid
from course_lib.results.protocol import Experiment, history_lists, summary_rows, write_readme
from course_lib.training import History


def square(x: int, seed: int) -> dict:
    return {"square": x * x, "seed": seed}


def _params(name, x, seed):
    return {"x": x, "seed": seed}


def test_a_grid_orders_its_runs_cell_by_cell_or_seed_by_seed_and_groups_finished_cells():
    cells = {"a": 2, "b": 3}
    by_cell = Grid(square, cells, [0, 1], _params)
    assert list(by_cell.runs()) == ["a seed=0", "a seed=1", "b seed=0", "b seed=1"]
    by_seed = Grid(square, cells, [0, 1], _params, key="{name}/session={seed}", by_seed=True)
    assert list(by_seed.runs()) == ["a/session=0", "b/session=0", "a/session=1", "b/session=1"]
    assert by_seed.runs()["b/session=1"] == {"x": 3, "seed": 1}
    finished = {key: square(**params) for key, params in by_seed.runs().items() if key != "b/session=1"}
    assert by_seed.by_cell(finished) == {"a": [{"square": 4, "seed": 0}, {"square": 4, "seed": 1}]}
    with pytest.raises(ValueError, match="no \\{seed\\}"):
        Grid(square, cells, [0, 1], _params, key="only {name}").runs()


def tiny_experiment(root) -> Experiment:
    def files(first: dict, second: dict, scale: int) -> dict:
        return {"out.json": {"first": first, "second": second, "scale": scale}, "blob.bin": bytes([scale])}

    return Experiment(
        "tiny",
        grids=lambda scale: [Grid(square, {"a": scale}, [0, 1], _params),
                             Grid(square, {"b": 10 * scale}, [0], _params, key="single {name}")],
        summarize=files,
        records=lambda scale: {"scale": scale},
        report="**Measured** on nothing.",
        sizes={"scale": 2},
        root=root,
    )


def test_an_experiment_runs_its_grids_in_order_writes_its_files_and_resumes_from_its_cache(tmp_path):
    experiment = tiny_experiment(tmp_path)
    assert list(experiment.runs()) == ["a seed=0", "a seed=1", "single b"]
    recorded = experiment.make(progress=False)
    out = json.loads((experiment.folder / "out.json").read_text())
    assert out == {"first": {"a": [{"square": 4, "seed": 0}, {"square": 4, "seed": 1}]},
                   "second": {"b": [{"square": 400, "seed": 0}]}, "scale": 2}
    assert (experiment.folder / "blob.bin").read_bytes() == b"\x02"
    assert recorded["scale"] == 2 and recorded["runs"].startswith("3 runs")
    assert re.fullmatch(r"\d{4}-\d\d-\d\d \d\d:\d\d \.\. \d{4}-\d\d-\d\d \d\d:\d\d UTC", recorded["runs finished"])
    assert experiment.finished() == [out["first"], out["second"]]
    smaller = experiment.make(tmp_path / "other", scale=1, progress=False)  # a size given instead of the default
    assert smaller["scale"] == 1 and json.loads((tmp_path / "other" / "out.json").read_text())["scale"] == 1
    with pytest.raises(TypeError, match="takes sizes"):
        experiment.make(tmp_path / "bad", steps=5)


def test_a_snapshot_writes_the_files_of_the_finished_cells_and_runs_nothing(tmp_path):
    experiment = tiny_experiment(tmp_path)
    first = experiment.grids(scale=2)[0]
    grid.run_grid(square, first.runs(), experiment.folder / "runs", progress=False)  # the second grid not yet
    files = experiment.files()  # what the cache has finished, written nowhere
    assert files["out.json"]["second"] == {} and not (experiment.folder / "out.json").exists()
    recorded = experiment.make(finished_only=True)
    out = json.loads((experiment.folder / "out.json").read_text())
    assert out["first"] == {"a": [{"square": 4, "seed": 0}, {"square": 4, "seed": 1}]} and out["second"] == {}
    assert out == files["out.json"] and experiment.files(scale=1)["out.json"]["scale"] == 1
    assert recorded["runs"].startswith("2 runs") and not (experiment.folder / "runs" / "single-b.json").exists()


def test_a_report_may_be_computed_from_the_written_files(tmp_path):
    experiment = tiny_experiment(tmp_path)
    assert experiment.lab_report() == "**Measured** on nothing."
    computed = dataclasses.replace(experiment, report=lambda out: "scale {scale}".format(
        **json.loads((out / "out.json").read_text())))
    computed.make(progress=False)
    assert computed.lab_report() == "scale 2"


def test_the_readme_records_the_command_times_and_the_lab_report(tmp_path):
    text = write_readme(tmp_path, "python -m course_lib.results make tiny", 12.4, {"seeds": "0..1"},
                        "**Cost.** nothing", cpu=3.2)
    lines = text.splitlines()
    assert lines[0] == f"# Results: {tmp_path.name}"
    assert lines[2] == "- command: `python -m course_lib.results make tiny`"
    assert "- wall time of this command: 12 s, 3 s CPU in its process" in text and "- seeds: 0..1" in text
    assert text.endswith("\n**Cost.** nothing\n") and (tmp_path / "README.md").read_text() == text


def test_history_lists_and_summary_rows():
    history = History(
        episode_returns=np.array([1.23456, 2.0]), episode_lengths=np.array([3, 4]),
        episode_end_steps=np.array([3, 7]), update_steps=np.array([4]), metrics={"kl": np.array([0.0123456])},
        eval_steps=np.array([5]), eval_returns=np.array([9.87654]), wall_time=0.0, cpu_time=0.0, eval_time=0.0,
        total_steps=7)
    lists = history_lists(history, "episode_returns", "episode_end_steps", "kl", digits={"episode_returns": 2,
                                                                                           "kl": 3})
    assert lists == {"episode_returns": [1.23, 2.0], "episode_end_steps": [3, 7], "kl": [0.012]}
    assert list(lists) == ["episode_returns", "episode_end_steps", "kl"]
    assert type(lists["episode_end_steps"][0]) is int  # JSON integers, not floats
    runs = {"cell": [{"eval_returns": [1.0, 3.0], "q": 2.0}, {"eval_returns": [2.0, 6.0], "q": 4.0}]}
    (row,) = summary_rows(runs, {"best": lambda rs: [max(r["eval_returns"]) for r in rs]}, means=("q",))
    mean, half = mean_ci(np.array([3.0, 6.0]))
    assert row == {"name": "cell", "best": mean, "best_ci": half, "q": 3.0, "seeds": 2}


MAKERS = {"ddpg_balance", "ddpg_balance_controllers", "ddpg_balance_critic", "ddpg_balance_probes", "ddpg_balance_td3",
          "ddpg_swingup", "dqn_ablation", "dqn_rainbow", "flappy_actions", "flappy_jump", "flappy_pipes",
          "humanoid_race", "keepaway_dqn", "keepaway_dqn_recheck", "ppo_ablation", "ppo_pendulum",
          "ppo_walkspeed", "trpo_walkspeed", "walk_imitation"}


def test_every_maker_declares_an_experiment_and_none_has_a_make_of_its_own():
    assert set(makers()) == MAKERS
    for info in pkgutil.iter_modules([str(RESULTS_DIR)]):
        module = _module(info.name)
        assert not callable(getattr(module, "make", None)), f"{info.name} has its own make: declare an EXPERIMENT"
        if info.name in MAKERS:
            assert module.EXPERIMENT.name == info.name


REGENERATED = ("- command:", "- date:", "- wall time of this command:")  # the lines that record the regeneration


@pytest.mark.parametrize("name", sorted(MAKERS))
def test_a_committed_result_regenerates_byte_for_byte_from_its_committed_cache(name, tmp_path, capsys):
    experiment = _module(name).EXPERIMENT
    runs = experiment.runs()
    if not (experiment.folder / "README.md").exists() or len(grid.cached(runs, experiment.folder / "runs")) < len(runs):
        pytest.skip(f"{name}: the committed cache does not hold every run yet")
    out = tmp_path / name
    assert main(["make", name, "--out", str(out), "--cache", str(experiment.folder / "runs"), "--local"]) == 0
    capsys.readouterr()
    committed = sorted(p.name for p in experiment.folder.iterdir() if p.is_file())
    assert committed == sorted(p.name for p in out.iterdir() if p.is_file())
    for filename in committed:
        if filename == "README.md":
            old, new = ([line for line in (folder / filename).read_text().splitlines()
                         if not line.startswith(REGENERATED)] for folder in (experiment.folder, out))
            assert old == new, f"{name}/README.md differs beyond the regeneration's own lines"
        else:
            assert (out / filename).read_bytes() == (experiment.folder / filename).read_bytes(), filename



def test_a_run_trains_on_one_torch_thread_and_the_count_comes_back_even_if_it_fails():
    import torch

    from course_lib.results.protocol import one_torch_thread

    before = torch.get_num_threads()
    with one_torch_thread():
        assert torch.get_num_threads() == 1
    with pytest.raises(KeyError), one_torch_thread(flush_denormal=True):
        assert torch.get_num_threads() == 1
        raise KeyError("the run failed")
    assert torch.get_num_threads() == before
