"""The answer-free library a graded kernel imports: the checks are not in it, and every reference of the lesson,
and every function declared as computing the same quantity, is a stub there."""

import inspect
import subprocess
import sys

import pytest

from course_lib.grading import answer_free
from course_lib.grading.registry import all_exercises, exercises_of

KERNEL = """
import sys, types, numpy as np
import __main__
from course_lib import returns
for name, call in (("discounted_cumsum", lambda: returns.discounted_cumsum([1.0, 2.0], 0.5)),
                   ("discounted_return", lambda: returns.discounted_return([1.0, 2.0], 0.5))):
    try:
        call()
        print(name, "answered")
    except Exception as err:
        print(name, type(err).__name__)
__main__.discounted_return = lambda rewards, gamma: 42.0  # the learner's own function
print("forwarded", returns.discounted_return([1.0], 0.5))
try:
    import course_lib.grading.lesson00
    print("checks importable")
except ImportError:
    print("no checks")
"""


def test_the_lessons_references_are_stubs_and_the_checks_are_gone(tmp_path):
    build = answer_free.build(exercises_of("00"), tmp_path)
    done = subprocess.run([sys.executable, "-I", "-c", f"import sys; sys.path.insert(0, {str(tmp_path)!r})\n" + KERNEL],
                          capture_output=True, text=True, cwd=tmp_path)
    assert done.stdout.split("\n")[:4] == ["discounted_cumsum ExerciseStub", "discounted_return ExerciseStub",
                                           "forwarded 42.0", "no checks"], done.stdout + done.stderr
    source = (build / "returns.py").read_text()
    assert "gamma**exponents" not in source and "ExerciseStub" not in source  # the answer's line is gone
    assert not list((build / "grading").glob("lesson*.py")) and not (build / "grading" / "build.py").exists()


@pytest.mark.parametrize("lesson", sorted({ex.lesson for ex in all_exercises()}))
def test_every_declared_function_of_every_lesson_is_stubbed(tmp_path, lesson):
    build = answer_free.build(exercises_of(lesson), tmp_path)
    for module, qualname, exercise_id, _name, _adapter in answer_free.stub_targets(exercises_of(lesson)):
        path = build / (module.removeprefix("course_lib.").replace(".", "/") + ".py")
        if not path.exists():
            path = path.with_suffix("") / "__init__.py"
        source = path.read_text()
        original = inspect.getsource(answer_free._resolve(module, qualname))
        assert original not in source, (module, qualname)
        assert f"answer({exercise_id!r}" in source, (module, qualname)
