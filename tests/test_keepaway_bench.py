"""The keepaway benchmark: its fixed-policy table and the champion DQN's short training path (the team's
training itself is tested in test_dqn_team.py)."""

from course_lib.bench import keepaway as bench


def test_fixed_policy_rows_name_both_hand_coded_thresholds(capsys):
    assert bench.main(["--episodes", "2", "--policies", "hand_coded", "hand_coded_5m", "--speed-episodes", "2"]) == 0
    out = capsys.readouterr().out
    assert "Hand-coded 10 m" in out and "Hand-coded 5 m" in out and "95% CI" in out
    assert "true-world mode" in out and "world-model mode" in out and "simulated cycles per CPU second" in out


def test_learned_calibration_prints_the_comparison(capsys, monkeypatch):
    monkeypatch.setattr(bench, "LEARN_AFTER_EPISODES", 1)
    assert bench.main(["--learned", "2", "--episodes", "2"]) == 0
    out = capsys.readouterr().out
    assert "greedy evaluation over 2 episodes" in out and "thesis' champion: 18.4" in out
