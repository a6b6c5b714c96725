"""The Flappy result maker on a tiny grid: its file holds every session's durations, a summary that agrees
with the metrics computed by hand, and the tests between configurations; a second make reuses the cache."""

import json

import numpy as np

from course_lib.metrics import lvi
from course_lib.results import flappy_pipes


def test_a_tiny_fixed_vs_random_grid(tmp_path):
    sizes = {"sessions": 2, "frames": 300, "birds": 2, "test_games": 2, "window": 2}
    readme = flappy_pipes.make(tmp_path, **sizes, backend="local", progress=False)
    assert readme["sessions per configuration"] == 2 and readme["runs"].startswith("4 runs")
    result = json.loads((tmp_path / flappy_pipes.FILENAME).read_text())
    assert set(result["runs"]) == {"fixed", "random"} and result["frames"] == 300
    summary = result["summary"]
    for name, sessions in result["runs"].items():
        assert len(sessions) == 2
        for session in sessions:
            assert sum(session["durations"]) <= session["frames"] <= 300 + 2  # the last step may overshoot
            assert len(session["test_durations"]) == 2 and min(session["test_durations"]) >= 1
        measures = summary["configs"][name]
        means = [np.mean(s["durations"]) for s in sessions]
        assert measures["mean_duration"]["mean"] == np.mean(means)
        first = [lvi(s["durations"], 0.1, window=2, normalized=True) for s in sessions]
        reached = [x for x in first if np.isfinite(x)]
        assert measures["lvi_normalized"]["reached"][0] == len(reached)
        if reached:
            assert measures["lvi_normalized"]["mean"][0] == np.mean(reached)
    assert (
        0.0 <= summary["anova_mean_duration"]["p"] <= 1.0
        and 0.0 <= summary["welch_test_duration"]["p"] <= 1.0
    )
    again = tmp_path / "again"
    flappy_pipes.make(again, **sizes, backend="local", progress=False, cache_dir=tmp_path / "runs")
    assert (again / flappy_pipes.FILENAME).read_bytes() == (tmp_path / flappy_pipes.FILENAME).read_bytes()
