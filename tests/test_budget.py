import pytest

from course_lib import budget


@pytest.mark.parametrize("value,quick", [("1", True), ("true", True), ("0", False), ("", False), ("off", False)])
def test_pick_follows_course_quick(monkeypatch, value, quick):
    monkeypatch.setenv("COURSE_QUICK", value)
    assert budget.is_quick() is quick
    assert budget.pick(full=500, quick=5) == (5 if quick else 500)
    assert budget.label("curve").endswith("(quick run)") is quick


def test_unset_means_full(monkeypatch):
    monkeypatch.delenv("COURSE_QUICK", raising=False)
    assert budget.pick(full="full", quick="quick") == "full"
    assert "Full mode" in budget.announce()


def test_bad_value_is_a_clear_error(monkeypatch):
    monkeypatch.setenv("COURSE_QUICK", "maybe")
    with pytest.raises(ValueError, match="COURSE_QUICK must be 1 or 0"):
        budget.is_quick()


@pytest.mark.parametrize("seconds,text", [(0.0, "0.0 s"), (8.44, "8.4 s"), (9.96, "10 s"), (41.2, "41 s"),
                                          (341, "5 min 41 s"), (3725, "1 h 02 min")])
def test_duration_reads_like_a_clock(seconds, text):
    assert budget.duration(seconds) == text


def test_a_negative_duration_is_an_error():
    with pytest.raises(ValueError, match="non-negative"):
        budget.duration(-1.0)


def test_summary_line_counts_times_and_names_the_unit():
    assert budget.summary_line(50, 41.0, desc="sarsa", unit="run", total=50) == "sarsa: 50 runs in 41 s (0.8 s each)"
    assert budget.summary_line(10, 601, desc="runs", unit="run", total=10) == "runs: 10 runs in 10 min 01 s (1 min 00 s each)"
    assert budget.summary_line(4, 341.6, desc="grids", total=4) == "grids: 4 done in 5 min 42 s (1 min 25 s each)"
    assert budget.summary_line(10_000, 8.5, unit="episode") == "10,000 episodes in 8.5 s (1,176 per second)"
    assert budget.summary_line(3, 0.01, desc="x", total=10) == "x: stopped after 3 of 10 items, 0.0 s"
    assert budget.summary_line(5, 3.0, desc="runs", unit="runs", total=5, initial=2) == (
        "runs: 5 runs in 3.0 s (1.0 s each); 2 were done before")


def test_progress_in_a_terminal_clears_the_bar_and_leaves_the_summary(capsys):
    assert sum(budget.progress(range(5), desc="steps", unit="step", mininterval=0, miniters=1)) == 10
    err = capsys.readouterr().err
    assert "5/5" in err  # the bar was drawn while the loop ran ...
    shown = err.split("\r")[-1]  # ... and what the terminal shows at the end is the summary alone
    assert shown.startswith("steps: 5 steps in ") and shown.endswith("\n") and "|" not in shown, repr(err)


def test_a_disabled_progress_bar_writes_nothing(capsys):
    assert list(budget.progress(range(3), disable=True)) == [0, 1, 2]
    assert capsys.readouterr().err == ""


def test_progress_refuses_leave():
    with pytest.raises(TypeError, match="leave= is not an option"):
        budget.progress(range(3), leave=True)
