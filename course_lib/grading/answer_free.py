"""The answer-free build of the library that a graded notebook's kernel imports.

A copy of ``course_lib`` without the checks (only the modules the kernel needs to answer the grader stay in
``grading/``), without byte-code of the originals, in which every reference of the lesson's exercises, every
library function of an exercise's name that its reference uses, and every function an exercise declares with
``also=`` is a stub (:mod:`.stubs`): aliasing, wrapping, copying the source, re-importing or reloading the file,
or a subprocess that imports the library all meet the stub, never the answer.
"""

from __future__ import annotations

import ast
import compileall
import importlib
import shutil
from pathlib import Path

from course_lib.grading.registry import Exercise

LIBRARY = Path(__file__).resolve().parents[1]
KERNEL_MODULES = {"remote.py", "wire.py", "runner.py", "registry.py", "expect.py", "stubs.py"}

GRADING_INIT = '''"""The batch grader's build of the library: the checks are not here (the grader runs them itself)."""


def check(exercise_id, fn):
    """No feedback while the batch grader runs this notebook: it checks every exercise itself afterwards."""
    print(f"[graded later] {exercise_id}: the batch grader checks this exercise after the notebook has run.")


def score(lesson=None):
    print("The batch grader computes the score after the notebook has run.")
    return 0, 0
'''


def stub_targets(exercises: list[Exercise]) -> list[tuple[str, str, str, str, str | None]]:
    """(module, qualified name, exercise id, learner's name, adapter) of every function to stub.

    The exercise's reference itself forwards to the learner's function (same call); other functions of the
    library named like the exercise raise; the declared ``also`` ones use their declared adapter. A function
    named by several exercises is stubbed once: as the reference it forwards, otherwise the first one's.
    """
    from course_lib.grading.worker import library_functions

    found = []
    for ex in exercises:
        name = ex.id.split(".")[1]
        for module, qualname in library_functions(ex):
            if module.startswith("course_lib.grading"):
                continue
            forward = _resolve(module, qualname) is ex.reference
            found.append((module, qualname, ex.id, name, "forward" if forward else None))
        for path, adapter in ex.also:
            module, qualname = _split(path)
            found.append((module, qualname, ex.id, name, adapter))
    unique: dict[tuple[str, str], tuple[str, str, str, str, str | None]] = {}
    for target in found:
        if target[:2] not in unique or target[4] == "forward":
            unique[target[:2]] = target
    return list(unique.values())


def _split(path: str) -> tuple[str, str]:
    """``"course_lib.envs.flappy.FlappyParams.flap_speeds"`` -> (module, qualified name), by importing."""
    parts = path.split(".")
    for cut in range(len(parts) - 1, 0, -1):
        try:
            module = importlib.import_module(".".join(parts[:cut]))
        except ImportError:
            continue
        _resolve(module.__name__, ".".join(parts[cut:]))  # AttributeError for a wrong declaration
        return module.__name__, ".".join(parts[cut:])
    raise ValueError(f"no library function {path}")


def _resolve(module: str, qualname: str):
    target = importlib.import_module(module)
    for part in qualname.split("."):
        target = getattr(target, part)
    return target


def build(exercises: list[Exercise], dest: Path) -> Path:
    """Write the answer-free ``course_lib`` for ``exercises`` (one lesson's) under ``dest``; returns its folder."""
    target = Path(dest) / "course_lib"
    shutil.copytree(LIBRARY, target, ignore=_ignore)
    (target / "grading" / "__init__.py").write_text(GRADING_INIT, encoding="utf-8")
    by_file: dict[Path, list] = {}
    for module, qualname, exercise_id, name, adapter in stub_targets(exercises):
        source = Path(importlib.import_module(module).__file__).resolve()
        by_file.setdefault(target / source.relative_to(LIBRARY), []).append((qualname, exercise_id, name, adapter))
    for path, stubs in by_file.items():
        path.write_text(stubbed_source(path.read_text(encoding="utf-8"), stubs), encoding="utf-8")
    compileall.compile_dir(str(target), quiet=1, workers=1)
    return target


def _ignore(folder: str, names: list[str]) -> set[str]:
    skipped = {n for n in names if n == "__pycache__" or n.endswith((".pyc", ".pyo"))}
    if Path(folder).resolve() == LIBRARY / "grading":
        skipped |= {n for n in names if n.endswith(".py") and n not in KERNEL_MODULES}
    return skipped


def stubbed_source(source: str, stubs: list[tuple[str, str, str, str | None]]) -> str:
    """``source`` with each (qualified name, exercise id, learner's name, adapter) function replaced by a stub."""
    tree = ast.parse(source)
    lines = source.splitlines(keepends=True)
    spans = []
    for qualname, exercise_id, name, adapter in stubs:
        node = _find(tree, qualname)
        first = min([node.lineno] + [d.lineno for d in node.decorator_list])
        spans.append((first, node.end_lineno, _stub(node, exercise_id, name, adapter, lines[node.lineno - 1])))
    for first, last, text in sorted(spans, reverse=True):
        lines[first - 1:last] = [text]
    return "".join(lines)


def _find(tree: ast.Module, qualname: str) -> ast.FunctionDef:
    scope: list = tree.body
    node = None
    for part in qualname.split("."):
        node = next(n for n in scope if isinstance(n, (ast.FunctionDef, ast.ClassDef)) and n.name == part)
        scope = node.body
    assert isinstance(node, ast.FunctionDef), qualname
    return node


def _stub(node: ast.FunctionDef, exercise_id: str, name: str, adapter: str | None, def_line: str) -> str:
    """The stub's source. One that forwards passes the call on as it was made (the learner's function may leave
    out the reference's optional parameters); the others keep the original parameters for their adapter."""
    indent = def_line[: len(def_line) - len(def_line.lstrip())]
    parameters = ast.unparse(node.args)
    if adapter == "forward":
        adapter, parameters = "fn(*args, **kwargs)", "*args, **kwargs"
    body = (f"return __import__('course_lib.grading.stubs', fromlist=['answer']).answer("
            f"{exercise_id!r}, {name!r}, {adapter!r}, locals())")
    return (f"{indent}def {node.name}({parameters}):\n"
            f"{indent}    \"\"\"Exercise {exercise_id}: the batch grader's library has no answer here.\"\"\"\n"
            f"{indent}    {body}\n")
