"""The registry of graded exercises.

An exercise id is ``"NN.name"``: the lesson number (two digits, then a letter for a lesson placed between two
others, as ``"07b"``), then the name of the function the learner writes. The checks
of lesson NN live in ``course_lib/grading/lessonNN.py`` (and, where a lesson has two ideas to check, also in
``lessonNN_TOPIC.py``) and are loaded the first time one of them is asked for::

    @exercise("01.q_learning_update", points=2, reference=tabular.q_learning_update)
    def q_learning_update(fn, rng):
        ...  # call fn on fixed and random cases; raise CheckFailed("hint") on the first wrong answer

A check receives the learner's function and a seeded ``numpy.random.Generator``. It returns normally when every
case is right and raises :class:`~course_lib.grading.expect.CheckFailed` with a hint (never the answer) otherwise.
Exceptions raised by the learner's code, time-outs and printing floods are handled by the runner.
"""

from __future__ import annotations

import functools
import importlib
import pkgutil
import re
from dataclasses import dataclass
from typing import Callable

import numpy as np

CheckFn = Callable[[Callable, np.random.Generator], None]

_ID_PATTERN = re.compile(r"^(\d{2}[a-z]?)\.([a-z_][a-z0-9_]*)$")
_MODULE_PATTERN = re.compile(r"^lesson(\d{2}[a-z]?)(_[a-z0-9_]+)?$")  # lessonNN.py, lessonNN_TOPIC.py


@dataclass(frozen=True)
class Exercise:
    """One graded exercise: its id, points, the check, the reference solution and the check's time limit (s)."""

    id: str
    points: int
    check: CheckFn
    reference: Callable
    time_limit: float
    description: str
    also: tuple[tuple[str, str | None], ...] = ()

    @property
    def lesson(self) -> str:
        return self.id.split(".")[0]


_REGISTRY: dict[str, Exercise] = {}


def exercise(exercise_id: str, *, points: int, reference: Callable, time_limit: float = 10.0,
             also: dict[str, str | None] | None = None):
    """Decorator that registers ``check(fn, rng)`` as the check of ``exercise_id`` (see the module docstring).

    ``also`` names the other library functions that compute the exercise's quantity, or a formula its check
    restates (``"course_lib.returns.discounted_cumsum"``). The batch grader's answer-free library replaces each by
    a stub: with ``None`` it raises "this is exercise ...", with an adapter (``"fn(self.n_actions, self.force)"``,
    an expression in the stub's parameters and ``fn``, the learner's function) it returns the learner's answer.
    """
    if not _ID_PATTERN.match(exercise_id):
        raise ValueError(f"exercise id must look like '04.td_target' or '07b.shifted_targets' (two digits, maybe a "
                         f"letter, a dot, a name), got {exercise_id!r}")
    if points <= 0:
        raise ValueError(f"points must be positive, got {points}")

    def register(check: CheckFn) -> CheckFn:
        if exercise_id in _REGISTRY and _REGISTRY[exercise_id].check is not check:
            raise ValueError(f"exercise {exercise_id!r} is registered twice")
        doc = (check.__doc__ or "").strip().splitlines()
        _REGISTRY[exercise_id] = Exercise(exercise_id, points, check, reference, time_limit, doc[0] if doc else "",
                                          tuple((also or {}).items()))
        return check

    return register


def get(exercise_id: str) -> Exercise:
    """The registered exercise ``exercise_id``; raises KeyError with the known ids of that lesson otherwise."""
    if not isinstance(exercise_id, str):
        raise TypeError(f"an exercise id is a string like '01.q_learning_update', got {type(exercise_id).__name__}")
    match = _ID_PATTERN.match(exercise_id)
    if match:
        _load_lesson(match.group(1))
    if exercise_id not in _REGISTRY:
        lesson = exercise_id.split(".")[0]
        known = sorted(e for e in _REGISTRY if e.startswith(lesson + "."))
        raise KeyError(f"no exercise {exercise_id!r}; lesson {lesson} has: {', '.join(known) or 'none'}")
    return _REGISTRY[exercise_id]


def all_exercises() -> list[Exercise]:
    """Every exercise of every lesson module, sorted by id."""
    for lesson in sorted({match.group(1) for name in _check_modules() if (match := _MODULE_PATTERN.match(name))}):
        _load_lesson(lesson)
    return [_REGISTRY[k] for k in sorted(_REGISTRY)]


def exercises_of(lesson: str) -> list[Exercise]:
    """The exercises of one lesson ("01"), sorted by id; loads only that lesson's checks."""
    _load_lesson(lesson)
    return [_REGISTRY[k] for k in sorted(_REGISTRY) if _REGISTRY[k].lesson == lesson]


@functools.lru_cache(maxsize=1)
def _check_modules() -> tuple[str, ...]:
    """The modules of the grading package (the check modules among them)."""
    import course_lib.grading as grading_pkg

    return tuple(module.name for module in pkgutil.iter_modules(grading_pkg.__path__))


def _load_lesson(lesson: str) -> None:
    """Import ``lessonNN`` and every ``lessonNN_TOPIC`` module (a lesson without checks has none)."""
    for name in _check_modules():
        match = _MODULE_PATTERN.match(name)
        if match and match.group(1) == lesson:
            importlib.import_module(f"course_lib.grading.{name}")
