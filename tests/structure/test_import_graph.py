"""The package's structure: every module imports on its own, and the import graph is acyclic.

The graph is built from the sources with :mod:`ast` (:mod:`import_graph`), module-level and
function-level imports both (a function-level import is an edge that runs on first call; hiding a
cycle in a function does not remove it), ``if TYPE_CHECKING:`` imports included.
"""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import pytest
from import_graph import cycles, import_edges, module_names

ROOT = Path(__file__).resolve().parents[2]

_ISOLATED = r"""
import importlib, json, sys
names = json.loads(sys.argv[1])
failures, skipped = {}, {}
for name in names:
    for key in [k for k in sys.modules if k == "gesturedata" or k.startswith("gesturedata.")]:
        del sys.modules[key]
    try:
        importlib.import_module(name)
    except ModuleNotFoundError as err:
        if (err.name or "").split(".")[0] == "gesturedata":
            failures[name] = repr(err)
        else:
            skipped[name] = err.name  # an optional third-party dependency (e.g. torch)
    except Exception as err:
        failures[name] = f"{type(err).__name__}: {err}"
print(json.dumps({"failures": failures, "skipped": skipped}))
"""


def test_the_graph_builder_sees_every_kind_of_import(tmp_path: Path) -> None:
    """Oracle for the builder: a hand-made package with one edge of each kind and a known cycle."""
    pkg = tmp_path / "gesturedata"
    (pkg / "sub").mkdir(parents=True)
    (pkg / "__init__.py").write_text("")
    (pkg / "sub" / "__init__.py").write_text("from .b import x\n")
    (pkg / "a.py").write_text("from gesturedata.sub import b\n")
    (pkg / "sub" / "b.py").write_text("x = 1\ndef f():\n    from gesturedata import c\n")
    (pkg / "c.py").write_text(
        "from typing import TYPE_CHECKING\nif TYPE_CHECKING:\n    import gesturedata.a\n"
    )
    assert set(module_names(tmp_path)) == {
        "gesturedata",
        "gesturedata.a",
        "gesturedata.c",
        "gesturedata.sub",
        "gesturedata.sub.b",
    }
    top = import_edges(tmp_path, function_level=False)
    assert top["gesturedata.a"] == {"gesturedata.sub", "gesturedata.sub.b"}
    assert top["gesturedata.sub"] == {"gesturedata.sub.b"}  # relative import
    assert top["gesturedata.sub.b"] == set()  # its import is inside a function
    assert top["gesturedata.c"] == {"gesturedata.a"}  # TYPE_CHECKING counts
    assert cycles(top) == []
    full = import_edges(tmp_path, function_level=True)
    assert full["gesturedata.sub.b"] == {"gesturedata.c"}
    assert cycles(full) == [
        ["gesturedata.a", "gesturedata.c", "gesturedata.sub", "gesturedata.sub.b"]
    ]


def test_import_graph_is_acyclic() -> None:
    graph = import_edges(ROOT, function_level=True)
    assert len(graph) > 100  # the whole package was found
    assert cycles(graph) == [], "import cycles (each: the modules of one strongly connected set)"


@pytest.mark.slow
def test_every_module_imports_on_its_own() -> None:
    """Each module imported with no other gesturedata module loaded before it (one subprocess;
    the package's modules are removed from ``sys.modules`` before each import)."""
    names = [n for n in module_names(ROOT) if not n.endswith("__main__")]
    proc = subprocess.run(
        [sys.executable, "-c", _ISOLATED, json.dumps(names)],
        capture_output=True,
        text=True,
        cwd=ROOT,
        timeout=300,
        check=False,
    )
    assert proc.returncode == 0, proc.stderr
    doc = json.loads(proc.stdout.strip().splitlines()[-1])
    assert doc["failures"] == {}
    if doc["skipped"]:
        pytest.skip(f"optional dependencies absent for: {doc['skipped']}")


def test_test_file_names_are_unique() -> None:
    """pytest imports test files by basename (no packages under tests/): two files of one name
    stop collection with "import file mismatch"."""
    from collections import Counter

    names = Counter(p.name for p in (ROOT / "tests").rglob("test_*.py"))
    assert [n for n, k in names.items() if k > 1] == []
