"""``python -m course_lib.bench flappy`` at small sizes: it prints its three figures with honest verdicts, says
how to install the optional peer when it is missing, and rejects bad arguments (the figures themselves are the
benchmark's job)."""

import sys

import pytest

from course_lib.bench import flappy as bench

SMALL = ["--steps", "300", "--repeats", "1", "--games", "4", "--vector-steps", "20", "--dqn-frames", "20"]


def test_the_bench_prints_each_figure_with_its_target(capsys):
    assert bench.main([*SMALL, "--skip-peer"]) == 0
    out = capsys.readouterr().out
    assert "one game, median of 1: ours" in out and "peer not run (--skip-peer): no ratio" in out
    assert "FlappyVectorEnv, 4 games x 20 steps:" in out and "target >= 1,000,000:" in out
    assert "1 game(s) at once:" in out and "16 game(s) at once:" in out


def test_a_missing_peer_is_reported_with_the_install_line(capsys, monkeypatch):
    monkeypatch.setitem(sys.modules, "flappy_bird_gymnasium", None)  # makes the import fail
    lines = bench.single_game_lines(steps=200, repeats=1, with_peer=True)
    out = capsys.readouterr().out
    assert "pip install flappy-bird-gymnasium==0.4.0" in out and "--skip-peer" in out
    assert "flappy-bird-gymnasium not installed: no ratio" in lines[-1]


def test_with_the_peer_the_ratio_and_verdict_are_printed():
    pytest.importorskip("flappy_bird_gymnasium")
    lines = bench.single_game_lines(steps=500, repeats=1, with_peer=True)
    assert "ratio" in lines[0] and "(target >= 1.0: target" in lines[-1]


def test_rates_count_what_they_say():
    actions = bench.random_actions(1000, seed=0)
    assert set(actions.tolist()) == {0, 1} and abs(actions.mean() - bench.FLAP_PROBABILITY) < 0.05
    assert bench.random_actions(5, seed=0, games=3).shape == (5, 3)
    assert bench.frames_per_second(games=3, steps=10) > 0


@pytest.mark.parametrize("flag", ["--steps", "--repeats", "--games", "--vector-steps", "--dqn-frames"])
def test_bad_arguments_are_rejected(flag, capsys):
    with pytest.raises(SystemExit):
        bench.parse_args([flag, "0"])
    assert f"{flag} must be a positive integer, got 0" in capsys.readouterr().err
