"""The result grid runner: the same bytes in-process and on Ray with 1 or 2 workers, resuming after an
interruption without re-running finished runs, re-running runs whose parameters changed, clear errors."""

import json

import pytest

from course_lib.results import dqn_cartpole, grid

TINY = dict(hidden=(8,), learning_starts=50, epsilon_steps=100, buffer_size=500, target_update_interval=50)


def tiny_grid(cache_dir, **options) -> str:
    configs = {"plain": TINY, "double": {**TINY, "double": True}}
    results = dqn_cartpole.run_grid(
        configs, [0, 1], 150, cache_dir, eval_every=75, eval_episodes=2, progress=False, **options
    )
    return json.dumps(results, indent=1)


@pytest.mark.slow
def test_a_grid_gives_the_same_bytes_in_process_and_on_ray_with_one_or_two_workers(tmp_path):
    in_process = tiny_grid(tmp_path / "local", backend="local")
    assert in_process == tiny_grid(tmp_path / "ray1", backend="ray", cpus=1)
    assert in_process == tiny_grid(tmp_path / "ray2", backend="ray", cpus=2)
    assert in_process == tiny_grid(None, backend="local")  # no cache: a notebook's live run
    assert len(list((tmp_path / "ray2").glob("*.json"))) == 4
    timing = json.loads((tmp_path / "ray2" / "double-seed-1.json").read_text())["timing"]
    assert timing["wall"] > 0 and timing["cpu"] > 0 and timing["host"]


def square(x: int) -> dict:
    return {"square": x * x}


def test_an_interrupted_grid_resumes_where_it_stopped(tmp_path):
    runs = {f"x={x}": {"x": x} for x in range(4)}
    calls = []

    def stops_at_the_third_run(x):
        if len(calls) == 2:
            raise KeyboardInterrupt
        calls.append(x)
        return square(x)

    with pytest.raises(KeyboardInterrupt):
        grid.run_grid(stops_at_the_third_run, runs, tmp_path, progress=False)
    assert sorted(path.name for path in tmp_path.glob("*.json")) == ["x-0.json", "x-1.json"]
    assert not list(tmp_path.glob("*.part"))

    resumed = []
    results = grid.run_grid(lambda x: resumed.append(x) or square(x), runs, tmp_path, progress=False)
    assert resumed == [2, 3]  # only the runs that had not finished
    assert results == grid.run_grid(square, runs, None, progress=False)
    assert list(results) == list(runs)
    assert grid.timing_summary(tmp_path).startswith("4 runs")


def test_changed_parameters_or_a_damaged_file_rerun_that_run(tmp_path):
    grid.run_grid(square, {"a": {"x": 2}, "b": {"x": 3}}, tmp_path, progress=False)
    (tmp_path / "b.json").write_text("{not json")
    rerun = []
    results = grid.run_grid(
        lambda x: rerun.append(x) or square(x), {"a": {"x": 5}, "b": {"x": 3}}, tmp_path, progress=False
    )
    assert rerun == [5, 3] and results == {"a": {"square": 25}, "b": {"square": 9}}


def test_a_cell_grid_returns_each_cell_in_seed_order_and_a_snapshot_holds_only_finished_cells(tmp_path):
    cells = {"small": 2, "big": 10}

    def params(name, base, seed):
        return {"x": base + seed}

    assert grid.Grid(square, cells, [0, 1], params).run(progress=False) == {
        "small": [{"square": 4}, {"square": 9}],
        "big": [{"square": 100}, {"square": 121}],
    }
    grid.Grid(square, {"small": 2}, [0, 1], params).run(tmp_path, progress=False)
    grid.Grid(square, {"big": 10}, [0], params).run(tmp_path, progress=False)
    assert sorted(p.name for p in tmp_path.glob("*.json")) == ["big-seed-0.json", "small-seed-0.json",
                                                               "small-seed-1.json"]
    snapshot = grid.Grid(square, cells, [0, 1], params).run(tmp_path, finished_only=True)
    assert snapshot == {"small": [{"square": 4}, {"square": 9}]}  # "big" lacks seed 1
    with pytest.raises(ValueError, match="cache_dir"):
        grid.Grid(square, cells, [0, 1], params).run(finished_only=True)


def test_bad_grids_are_refused_clearly(tmp_path):
    with pytest.raises(ValueError, match="backend"):
        grid.run_grid(square, {"a": {"x": 1}}, tmp_path, backend="dask")
    with pytest.raises(ValueError, match="same cache file name"):
        grid.run_grid(square, {"a b": {"x": 1}, "a+b": {"x": 2}}, tmp_path)
    with pytest.raises(ValueError, match="may hold only"):
        grid.run_grid(square, {"a\nb": {"x": 1}}, tmp_path)
    with pytest.raises(ValueError, match="cpus"):
        grid.run_grid(square, {"a": {"x": 1}}, tmp_path, backend="ray", cpus=0)


def test_the_make_command_lists_makers_and_refuses_bad_arguments(capsys):
    from course_lib.results.__main__ import main, makers

    assert {"dqn_ablation", "dqn_rainbow", "ppo_walkspeed"} <= set(makers())
    assert "grid" not in makers() and "dqn_cartpole" not in makers()  # helpers, not makers
    assert main(["make", "no_such_result"]) == 2
    assert "expected one of" in capsys.readouterr().err
    with pytest.raises(SystemExit):
        main(["make", "dqn_ablation", "--cpus", "0"])
    with pytest.raises(SystemExit):
        main(["make", "dqn_ablation", "--local", "--cpus", "2"])
