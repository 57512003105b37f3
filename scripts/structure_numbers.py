"""Print the structure numbers of issue 30: untyped dicts and long functions in the orchestration
packages, wide public functions, the modules at the top, upward edges and cross-package private
imports, and the repeated code that the ``duplicates`` tool finds (where it is on PATH).

Run from the repository root: ``python scripts/structure_numbers.py``. It reads the sources with
:mod:`ast` (nothing is imported from ``gesturedata``); the layers come from
``tests/structure/layering.py``, where the layering test keeps them.
"""

from __future__ import annotations

import ast
import shutil
import subprocess
import sys
from collections.abc import Iterator
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
PACKAGE = ROOT / "gesturedata"
ORCHESTRATION = ("evaluation", "report", "cli")
LONG_LINES = 80
WIDE_PARAMS = 8

sys.path.insert(0, str(ROOT / "tests" / "structure"))
import layering  # noqa: E402
from import_graph import import_edges  # noqa: E402

_Func = ast.FunctionDef | ast.AsyncFunctionDef


def count_dict_any(tree: ast.AST) -> int:
    """``dict[str, Any]`` occurrences in annotations (parameters, returns, annotated names)."""
    annotations: list[ast.expr] = []
    for node in ast.walk(tree):
        if isinstance(node, ast.arg) and node.annotation is not None:
            annotations.append(node.annotation)
        elif isinstance(node, (ast.FunctionDef, ast.AsyncFunctionDef)) and node.returns is not None:
            annotations.append(node.returns)
        elif isinstance(node, ast.AnnAssign):
            annotations.append(node.annotation)
    return sum(ast.unparse(a).replace("'", "").count("dict[str, Any]") for a in annotations)


def _functions(tree: ast.AST, prefix: str = "") -> Iterator[tuple[str, _Func]]:
    """Every function with its qualified name (``Class.method``, ``outer.inner``)."""
    for node in ast.iter_child_nodes(tree):
        if isinstance(node, (ast.FunctionDef, ast.AsyncFunctionDef)):
            yield prefix + node.name, node
            yield from _functions(node, prefix + node.name + ".")
        elif isinstance(node, ast.ClassDef):
            yield from _functions(node, prefix + node.name + ".")
        else:
            yield from _functions(node, prefix)


def long_functions(tree: ast.AST, limit: int = LONG_LINES) -> list[tuple[str, int]]:
    """Functions longer than ``limit`` lines (``def`` line to last line), as (name, lines)."""
    out = []
    for name, fn in _functions(tree):
        lines = (fn.end_lineno or fn.lineno) - fn.lineno + 1
        if lines > limit:
            out.append((name, lines))
    return out


def wide_public_functions(tree: ast.AST, limit: int = WIDE_PARAMS) -> list[tuple[str, int]]:
    """Public module-level functions and public methods of public classes with more than ``limit``
    named parameters (``self``/``cls`` not counted), as (name, parameters)."""
    out = []
    for name, fn in _functions(tree):
        parts = name.split(".")
        if any(p.startswith("_") for p in parts) or len(parts) > 2:
            continue
        a = fn.args
        named = [x.arg for x in (*a.posonlyargs, *a.args, *a.kwonlyargs)]
        if len(parts) == 2 and named[:1] in (["self"], ["cls"]):
            named = named[1:]
        if len(named) > limit:
            out.append((name, len(named)))
    return out


def _module(path: Path) -> str:
    return ".".join(path.relative_to(ROOT).with_suffix("").parts)


def _is_public(path: Path) -> bool:
    parts = path.relative_to(PACKAGE).with_suffix("").parts
    return not any(p.startswith("_") and p != "__init__" for p in parts)


def moved_modules(init: Path = PACKAGE / "__init__.py") -> dict[str, str]:
    """``gesturedata.MOVED_MODULES`` (old path -> new module), read from the source."""
    for node in ast.parse(init.read_text(encoding="utf-8")).body:
        if isinstance(node, ast.AnnAssign | ast.Assign):
            targets = [node.target] if isinstance(node, ast.AnnAssign) else node.targets
            if any(isinstance(t, ast.Name) and t.id == "MOVED_MODULES" for t in targets):
                assert node.value is not None
                return dict(ast.literal_eval(node.value))
    return {}


def duplicates_line() -> str:
    """The first line of ``duplicates`` over the repository (pairs of places sharing six or more
    lines), or why it was not measured."""
    tool = shutil.which("duplicates")
    if tool is None:
        return "not measured: the `duplicates` tool is not on PATH"
    try:
        proc = subprocess.run(
            [tool, "--most", "1", "--seconds", "40"],
            cwd=ROOT,
            capture_output=True,
            text=True,
            timeout=60,
            check=False,
        )
    except subprocess.TimeoutExpired:
        return "not measured: the `duplicates` tool did not answer within 60 s"
    lines = proc.stdout.splitlines()
    if proc.returncode != 0 or not lines:
        return f"not measured: the tool exited {proc.returncode} ({proc.stderr.strip()})"
    return lines[0]


def _print_ranked(title: str, found: list[tuple[str, int]], unit: str) -> None:
    """``title``, then each name with its number, largest first, and the count."""
    print(title)
    for name, n in sorted(found, key=lambda x: -x[1]):
        print(f"  {name}: {n} {unit}")
    print(f"  count: {len(found)}")


def main() -> int:
    trees = {p: ast.parse(p.read_text(encoding="utf-8")) for p in sorted(PACKAGE.rglob("*.py"))}

    print(f"dict[str, Any] annotations ({', '.join(ORCHESTRATION)}):")
    total = 0
    for pkg in ORCHESTRATION:
        n = sum(count_dict_any(t) for p, t in trees.items() if p.is_relative_to(PACKAGE / pkg))
        total += n
        print(f"  {pkg}: {n}")
    print(f"  total: {total}")
    print(f"  (whole package: {sum(count_dict_any(t) for t in trees.values())})")

    orchestration = [p for p in trees if any(p.is_relative_to(PACKAGE / k) for k in ORCHESTRATION)]
    _print_ranked(
        f"functions over {LONG_LINES} lines ({', '.join(ORCHESTRATION)}):",
        [
            (f"{_module(p)}.{name}", n)
            for p in orchestration
            for name, n in long_functions(trees[p])
        ],
        "lines",
    )
    _print_ranked(
        f"public functions with more than {WIDE_PARAMS} parameters:",
        [
            (f"{_module(p)}.{name}", n)
            for p, t in trees.items()
            if _is_public(p)
            for name, n in wide_public_functions(t)
        ],
        "parameters",
    )

    top = layering.top_level_modules(ROOT)
    print(f"top-level modules: {len(top)} ({', '.join(top)})")
    moved = moved_modules()
    print(f"  old paths resolved by gesturedata.MOVED_MODULES: {len(moved)}")
    for problem in layering.moved_problems(ROOT, moved):
        print(f"    {problem}")

    graph = import_edges(ROOT, function_level=True)
    upward = layering.upward_edges(graph, layering.LAYERS)
    private = layering.private_imports(graph)
    collisions = layering.name_collisions(ROOT, graph)
    for title, rows, sep in (
        ("upward edges (0 expected)", upward, "->"),
        ("cross-package private imports (0 expected)", private, "->"),
        ("module names shared by packages that import each other", collisions, "~"),
    ):
        print(f"{title}: {len(rows)}")
        for a, b in rows:
            print(f"  {a} {sep} {b}")
    print(f"repeated code (issue 30 asks under 90 pairs): {duplicates_line()}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
