"""What the checks of one notebook session have recorded, shown by ``score()``.

This is the learner's instant feedback only: the batch grader never reads it (it judges the notebook's functions
itself, see :mod:`course_lib.grading.worker`).
"""

from __future__ import annotations

from course_lib.grading.registry import exercises_of
from course_lib.grading.runner import CheckResult, run_check

_results: dict[str, CheckResult] = {}


def check(exercise_id: str, fn) -> bool:
    """Check the learner's ``fn`` for ``exercise_id``: print a verdict with points and a hint, record it, return passed."""
    try:
        result = run_check(exercise_id, fn)
    except (KeyError, TypeError) as err:
        print(f"[FAIL] this check could not run: {err.args[0] if err.args else err}")
        return False
    _results[result.exercise] = result
    print(result.verdict())
    return result.passed


def score(lesson: str | None = None) -> tuple[int, int]:
    """Print the points of this session's checks (of one lesson, e.g. "01", or of every lesson checked so far)."""
    lessons = {lesson} if lesson else {ex_id.split(".")[0] for ex_id in _results}
    exercises = [ex for name in sorted(lessons) for ex in exercises_of(name)]  # only these lessons' checks load
    if not exercises:
        print("No checks have run yet in this session.")
        return 0, 0
    got = total = 0
    for ex in exercises:
        result = _results.get(ex.id)
        points = result.points if result else 0
        status = "not checked yet" if result is None else ("passed" if result.passed else "not yet")
        print(f"  {ex.id:<32} {points:>2}/{ex.points:<2} {status}")
        got, total = got + points, total + ex.points
    print(f"Total: {got}/{total} points")
    return got, total
