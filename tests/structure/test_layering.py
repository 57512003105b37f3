"""The package's layers (:mod:`layering`): no import from a lower layer to a higher one, no import
of another package's private module, only the core modules at the top, no two modules of one name
in packages that import each other.

Built from the sources with :mod:`ast` like the acyclicity test beside it, function-level and
``if TYPE_CHECKING:`` imports included.
"""

from __future__ import annotations

from pathlib import Path

import layering
from import_graph import import_edges
from layering import (
    COMPAT_MODULES,
    LAYERS,
    TOP_LEVEL_MODULES,
    compat_problems,
    name_collisions,
    private_imports,
    top_level_modules,
    unplaced_packages,
    upward_edges,
)

ROOT = Path(__file__).resolve().parents[2]


def _write(root: Path, files: dict[str, str]) -> None:
    for rel, text in files.items():
        path = root / "gesturedata" / rel
        path.parent.mkdir(parents=True, exist_ok=True)
        path.write_text(text)


def test_the_checks_find_each_kind_of_fault(tmp_path: Path) -> None:
    """Oracle: a hand-made package with one fault of each kind, and allowed imports beside them."""
    _write(
        tmp_path,
        {
            "__init__.py": "",
            "errors.py": "",
            "stray.py": "",  # a real module at the top
            "low/__init__.py": "from gesturedata.low import _own\n",  # own private: fine
            "low/_own.py": "import gesturedata.errors\n",  # down: fine
            # up, in a function (an edge to the module and to its package)
            "low/spaces.py": "def f():\n    from gesturedata.high import helper\n",
            "high/__init__.py": "",
            "high/helper.py": "from gesturedata.low._own import x\n",  # another's private
            "high/_spaces.py": "from gesturedata import low\n",  # same name as low/spaces.py
            "old.py": '"""Moved."""\nfrom gesturedata.low import x\n__all__ = ["x"]\n',
            "fat.py": "from gesturedata.low import x\ny = 1\n",
        },
    )
    layers = (frozenset({"gesturedata", "errors"}), frozenset({"low"}), frozenset({"high"}))
    graph = import_edges(tmp_path, function_level=True)
    assert upward_edges(graph, layers) == [
        ("gesturedata.low.spaces", "gesturedata.high"),
        ("gesturedata.low.spaces", "gesturedata.high.helper"),
    ]
    assert private_imports(graph) == [("gesturedata.high.helper", "gesturedata.low._own")]
    assert name_collisions(tmp_path, graph) == [
        ("gesturedata.high._spaces", "gesturedata.low.spaces")
    ]
    assert unplaced_packages(graph, layers) == ["fat", "old", "stray"]
    assert top_level_modules(tmp_path) == ["__init__", "errors", "fat", "old", "stray"]
    original = layering.COMPAT_MODULES
    try:
        layering.COMPAT_MODULES = frozenset({"old", "fat"})
        assert compat_problems(tmp_path, graph) == ["gesturedata.fat line 2: more than a re-export"]
        assert unplaced_packages(graph, layers) == ["stray"]
    finally:
        layering.COMPAT_MODULES = original


def test_every_package_has_a_layer() -> None:
    graph = import_edges(ROOT, function_level=True)
    assert unplaced_packages(graph, LAYERS) == [], "add the new package to LAYERS (and the map)"
    names = [p for layer in LAYERS for p in layer]
    assert len(names) == len(set(names)), "a package in two layers"


def test_no_import_goes_up_a_layer() -> None:
    graph = import_edges(ROOT, function_level=True)
    assert upward_edges(graph, LAYERS) == []


def test_no_import_of_another_packages_private_module() -> None:
    found = set(private_imports(import_edges(ROOT, function_level=True)))
    assert found == set()


def test_only_the_core_modules_sit_at_the_top() -> None:
    assert set(top_level_modules(ROOT)) - COMPAT_MODULES == TOP_LEVEL_MODULES
    assert compat_problems(ROOT, import_edges(ROOT, function_level=True)) == []


def test_no_module_name_in_two_packages_that_import_each_other() -> None:
    found = set(name_collisions(ROOT, import_edges(ROOT, function_level=True)))
    assert found == set()


def test_the_map_in_docs_lists_every_layer() -> None:
    """docs/architecture.md's table names each package of LAYERS in the row of its layer."""
    rows = {}
    for line in (ROOT / "docs" / "architecture.md").read_text(encoding="utf-8").splitlines():
        cells = [c.strip() for c in line.strip().strip("|").split("|")]
        if line.startswith("|") and cells[0].isdigit():
            rows[int(cells[0])] = cells[1]
    assert sorted(rows) == list(range(len(LAYERS)))
    for i, layer in enumerate(LAYERS):
        for pkg in layer - {"gesturedata"}:
            assert f"`{pkg}" in rows[i], f"layer {i}: {pkg} missing from docs/architecture.md"
