"""The library's layers, read from its import statements (every ``import`` and ``from ... import`` of every
module, in functions and under ``TYPE_CHECKING`` too): the environments sit below the agents and the training
loop, the benchmarks beside the result makers, and nothing but a result maker imports one."""

import ast
from pathlib import Path

import pytest

LIBRARY = Path(__file__).resolve().parents[1] / "course_lib"


def module_name(path: Path, library: Path = LIBRARY) -> str:
    parts = path.relative_to(library.parent).with_suffix("").parts
    return ".".join(parts[:-1] if parts[-1] == "__init__" else parts)


def course_imports(path: Path, library: Path = LIBRARY) -> set[str]:
    """The ``course_lib`` modules (and names) that ``path`` imports, relative imports resolved."""
    name = module_name(path, library)
    package = name if path.name == "__init__.py" else name.rpartition(".")[0]
    found = set()
    for node in ast.walk(ast.parse(path.read_text(encoding="utf-8"))):
        if isinstance(node, ast.Import):
            found |= {alias.name for alias in node.names}
        elif isinstance(node, ast.ImportFrom):
            base = node.module or ""
            if node.level:
                kept = package.split(".")[: len(package.split(".")) - node.level + 1]
                base = ".".join(kept + ([node.module] if node.module else []))
            found |= {base} | {f"{base}.{alias.name}" for alias in node.names}
    return {target for target in found if target == "course_lib" or target.startswith("course_lib.")}


def modules_under(folder: str) -> list[Path]:
    return sorted((LIBRARY / folder).rglob("*.py"))


def layer(target: str) -> str:
    """``course_lib.results.grid`` -> ``results``; ``course_lib.training`` -> ``training``."""
    return target.split(".")[1] if target.count(".") else ""


def arrows(folder: str, forbidden: set[str]) -> list[str]:
    return [f"{module_name(path)} imports {target}" for path in modules_under(folder)
            for target in sorted(course_imports(path)) if layer(target) in forbidden]


def test_the_import_reader_sees_every_kind_of_import(tmp_path):
    folder = tmp_path / "course_lib" / "envs"
    folder.mkdir(parents=True)
    (folder / "toy.py").write_text(
        "from typing import TYPE_CHECKING\nimport course_lib.metrics\nfrom ..episode import rollout\n"
        "if TYPE_CHECKING:\n    from course_lib import training\n"
        "def f():\n    from . import other\n")
    found = course_imports(folder / "toy.py", tmp_path / "course_lib")
    assert {"course_lib.metrics", "course_lib.episode.rollout", "course_lib.training", "course_lib.envs.other"} \
        <= found


@pytest.mark.parametrize("forbidden", ["training", "agents", "results", "bench", "grading"])
def test_no_environment_imports_a_layer_above_it(forbidden):
    assert arrows("envs", {forbidden}) == []


def test_no_benchmark_imports_a_result_maker():
    assert arrows("bench", {"results"}) == []


def test_only_result_makers_import_result_makers():
    outside = [path for path in sorted(LIBRARY.rglob("*.py")) if layer(module_name(path)) != "results"]
    assert [f"{module_name(path)} imports {target}" for path in outside for target in sorted(course_imports(path))
            if layer(target) == "results"] == []
