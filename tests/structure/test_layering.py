"""The package's layers (:mod:`layering`): no import from a lower layer to a higher one, no import
of another package's private module, only the core modules at the top, no two modules of one name
in packages that import each other.

Built from the sources with :mod:`ast` like the acyclicity test beside it, function-level and
``if TYPE_CHECKING:`` imports included.
"""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

from import_graph import import_edges
from layering import (
    LAYERS,
    TOP_LEVEL_MODULES,
    moved_problems,
    name_collisions,
    private_imports,
    top_level_modules,
    unplaced_packages,
    upward_edges,
)

from gesturedata import MOVED_MODULES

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
            "old.py": '"""Moved."""\n',  # a moved module's file left at its old place
            "user.py": "def f():\n    from gesturedata.gone import x\n",  # imports an old path
            "user2.py": "import gesturedata.fine.sub\n",  # a module below an old path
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
    assert unplaced_packages(graph, layers) == ["old", "stray", "user", "user2"]
    assert top_level_modules(tmp_path) == ["__init__", "errors", "old", "stray", "user", "user2"]
    moved = {
        "gesturedata.old": "gesturedata.low.spaces",
        "gesturedata.gone": "gesturedata.low.nowhere",
        "gesturedata.fine": "gesturedata.high.helper",
    }
    assert moved_problems(tmp_path, moved) == [
        "gesturedata.gone: its new place gesturedata.low.nowhere is not a module of the package",
        "gesturedata.old: a module still stands at the old place",
        "gesturedata.user imports the old path gesturedata.gone; import gesturedata.low.nowhere",
        "gesturedata.user2 imports the old path gesturedata.fine.sub; import "
        "gesturedata.high.helper.sub",
    ]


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
    assert set(top_level_modules(ROOT)) == TOP_LEVEL_MODULES
    assert moved_problems(ROOT, MOVED_MODULES) == []


def test_an_old_path_is_the_module_at_its_new_place(tmp_path: Path) -> None:
    """Oracle: the module imported by its new path; the old path (and a module below it) warns
    at the importer's line and names the new one. Run in a fresh interpreter, where neither is
    imported yet."""
    script = tmp_path / "user.py"
    script.write_text(
        "import warnings, importlib, sys\n"
        "warnings.simplefilter('always')\n"
        "from gesturedata import MOVED_MODULES\n"
        "for old, new in MOVED_MODULES.items():\n"
        "    with warnings.catch_warnings(record=True) as caught:\n"
        "        a = importlib.import_module(old)  # line 6\n"
        "    b = importlib.import_module(new)\n"
        "    assert a is b and b.__name__ == new and b.__spec__.name == new, old\n"
        "    assert [str(w.message).split(';')[0] for w in caught] == [f'{old} moved to {new}']\n"
        "    assert caught[0].category is DeprecationWarning\n"
        "    assert (caught[0].filename, caught[0].lineno) == (__file__, 6), caught[0]\n"
        "from gesturedata.trajectory import resample_trajectory\n"
        "import gesturedata.util.trajectory as u\n"
        "assert resample_trajectory is u.resample_trajectory\n"
        "import gesturedata.animations.dispatch as d\n"
        "import gesturedata.ingest.animations.dispatch as e\n"
        "assert d is e and 'gesturedata.animations.dispatch' in sys.modules\n"
        "assert sum(type(f).__name__ == '_MovedModules' for f in sys.meta_path) == 1\n"
        "importlib.reload(sys.modules['gesturedata'])\n"
        "assert sum(type(f).__name__ == '_MovedModules' for f in sys.meta_path) == 1\n"
        "print('ok', len(MOVED_MODULES))\n"
    )
    proc = subprocess.run(
        [sys.executable, str(script)], capture_output=True, text=True, cwd=ROOT, timeout=120
    )
    assert proc.returncode == 0, proc.stderr
    assert proc.stdout.split() == ["ok", "3"]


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
