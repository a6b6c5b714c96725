"""The torque-balance probes: the table a probe's run makes, and the committed table against its maker."""

import pytest

from course_lib.results import ddpg_balance_probes as probes


def test_every_probe_is_one_change_against_an_earlier_one():
    names = list(probes.PROBES)
    for k, (name, probe) in enumerate(probes.PROBES.items()):
        assert probe["against"] is None or probe["against"] in names[:k], name
        assert probe["steps"] >= probes.EVAL_EVERY and probe["change"]


def test_the_table_reads_seconds_and_the_whole_episode():
    run = {"eval_steps": [20_000, 40_000], "eval_lengths": [[17, 30, 1000], [1000, 1000, 1000]],
           "train_cpu_s": 12.5, "episode_lengths": [17] * 9, "check_q0": 0.5, "check_length": 1000}
    table = probes.probe_table({"base": [run]})["probes"]["base"]
    assert table["stood_s"] == [[0.17, 0.3, 10.0], [10.0, 10.0, 10.0]] and table["stands"]
    assert table["episodes"] == 9 and table["check_q0"] == 0.5 and table["against"] is None
    run["eval_lengths"][-1][0] = 999
    assert not probes.probe_table({"base": [run]})["probes"]["base"]["stands"]


def test_committed_table_matches_its_maker_and_cache():
    path = probes.EXPERIMENT.file("probes.json")
    if not path.exists():
        pytest.skip("ddpg_balance_probes not made yet")
    table = probes.load()["probes"]
    assert set(table) <= set(probes.PROBES)
    (cells,) = probes.EXPERIMENT.finished()
    assert probes.probe_table(cells)["probes"] == table
    for name, row in table.items():
        assert row["config"] == probes.PROBES[name]["config"] and row["eval_steps"][-1] == row["steps"]


def test_the_screen_compares_each_probes_last_evaluation_with_its_references():
    table = {"probes": {"base": {"against": None, "stood_s": [[0.2, 0.2, 0.2], [0.3, 0.3, 0.6]]},
                        "more": {"against": "base", "stood_s": [[0.5, 0.5, 0.5], [0.3, 0.3, 0.3]]},
                        "less": {"against": "more", "stood_s": [[0.1, 0.1, 0.1], [0.2, 0.2, 0.2]]}}}
    found = probes.screen(table)
    assert found["base"]["screen"] is None and found["base"]["last"] == 0.4
    assert found["more"] == {"last": 0.3, "best": 0.5, "reference": pytest.approx(0.4), "screen": "not longer"}
    assert found["less"]["screen"] == "not longer" and found["less"]["reference"] == pytest.approx(0.3)
    table["probes"]["more"]["stood_s"][-1] = [0.5, 0.5, 0.5]
    assert probes.screen(table)["more"]["screen"] == "longer"
