"""``scripts/structure_numbers.py``: its counters on a hand-written module, and a run over the
package that prints every section."""

from __future__ import annotations

import ast
import importlib.util
import subprocess
import sys
from pathlib import Path
from types import ModuleType

ROOT = Path(__file__).resolve().parents[2]
SCRIPT = ROOT / "scripts" / "structure_numbers.py"

_SAMPLE = (
    """
from typing import Any
def f(a: dict[str, Any], b: "dict[str, Any] | None" = None) -> list[dict[str, Any]]:
    x: dict[str, Any] = {}
    y = dict[str, Any]  # not an annotation
    return [x]
def wide(a, b, c, d, e, f, g, h, i): pass
def _private_wide(a, b, c, d, e, f, g, h, i): pass
class C:
    def method(self, a, b, c, d, e, f, g, h): pass
    def wider(self, a, b, c, d, e, f, g, h, *, i): pass
"""
    + "def long():\n"
    + "    x = 1\n" * 81
)


def _script() -> ModuleType:
    spec = importlib.util.spec_from_file_location("structure_numbers", SCRIPT)
    assert spec is not None and spec.loader is not None
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    return mod


def test_counters_on_a_hand_written_module() -> None:
    s = _script()
    tree = ast.parse(_SAMPLE)
    assert s.count_dict_any(tree) == 4  # two parameters, the return, the annotated name
    assert s.long_functions(tree) == [("long", 82)]
    assert s.wide_public_functions(tree) == [("wide", 9), ("C.wider", 9)]


def test_moved_modules_read_from_the_source_are_the_packages() -> None:
    """Oracle: the table the package itself holds (imported)."""
    from gesturedata import MOVED_MODULES

    assert _script().moved_modules() == MOVED_MODULES


def test_it_prints_every_section() -> None:
    proc = subprocess.run(
        [sys.executable, str(SCRIPT)], capture_output=True, text=True, cwd=ROOT, timeout=120
    )
    assert proc.returncode == 0, proc.stderr
    out = proc.stdout
    for title in (
        "dict[str, Any] annotations",
        "functions over 80 lines",
        "public functions with more than 8 parameters",
        "top-level modules: 5 (__init__, __main__, errors, layouts, types)",
        "upward edges (0 expected): 0",
        "cross-package private imports (0 expected):",
        "old paths resolved by gesturedata.MOVED_MODULES: 3",
        "repeated code (issue 30 asks under 90 pairs): ",
    ):
        assert title in out
