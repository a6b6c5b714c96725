"""What a reference function does in the batch grader's answer-free library (see :mod:`.answer_free`).

Each reference of the graded lesson, and each library function declared as computing the same quantity, is
replaced there by a stub that hands the call to the learner's own function of the exercise's name in
``__main__`` (so library code that uses it runs the learner's version), or raises :class:`ExerciseStub`.
"""

from __future__ import annotations

import sys
import threading
from typing import Any

_active = threading.local()


class ExerciseStub(RuntimeError):
    """A reference was called where the grader's library has none: the learner writes it."""


def answer(exercise_id: str, name: str, adapter: str | None, params: dict[str, Any]) -> Any:
    """Evaluate ``adapter`` (an expression in ``params`` and ``fn``, the learner's ``name``) or raise ExerciseStub.

    A learner's function that reaches a stub of its own exercise again (a wrapper around the library) raises
    instead of recursing.
    """
    fn = getattr(sys.modules.get("__main__"), name, None)
    busy = getattr(_active, "ids", set())
    own = callable(fn) and not str(getattr(fn, "__module__", "") or "").startswith("course_lib")
    if adapter is None or not own or exercise_id in busy:
        raise ExerciseStub(f"this is exercise {exercise_id}: write it yourself (`{name}` in your notebook); the "
                           "grader's library holds no answer to it")
    _active.ids = busy | {exercise_id}
    try:
        return eval(adapter, {"fn": fn}, dict(params))  # the adapter is the library's declaration, not data
    finally:
        _active.ids = busy
