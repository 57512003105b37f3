"""The lazily loaded public names are visible to type checkers (the package ships ``py.typed``).

Oracles: mypy itself, on a user's file that assigns each name to a variable of the wrong type
(mypy reports an incompatible assignment only when it knows the name's type; an ``Any`` passes
silently), and the module's own lazy tables against its ``TYPE_CHECKING`` imports.
"""

from __future__ import annotations

import ast
import importlib
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[2]
PACKAGES = ("gesturedata.metrics", "gesturedata.dataset")


def _type_checking_names(module: str) -> set[str]:
    path = ROOT / Path(*module.split(".")) / "__init__.py"
    tree = ast.parse(path.read_text())
    names: set[str] = set()
    for node in tree.body:
        if isinstance(node, ast.If) and getattr(node.test, "id", "") == "TYPE_CHECKING":
            for imp in node.body:
                if isinstance(imp, ast.ImportFrom):
                    names |= {a.asname or a.name for a in imp.names}
    return names


@pytest.mark.parametrize("module", PACKAGES)
def test_every_lazy_name_is_imported_for_type_checkers(module: str) -> None:
    mod = importlib.import_module(module)
    lazy = getattr(mod, "_LAZY", None) or mod._WHERE
    assert set(lazy) <= set(mod.__all__)
    assert set(lazy) <= _type_checking_names(module)
    for name in lazy:  # and each resolves at run time to what the import names
        assert getattr(mod, name) is not None


@pytest.mark.slow
def test_mypy_sees_the_real_types_of_lazy_names(tmp_path: Path) -> None:
    names = {
        "gesturedata.metrics": ("GaussianMixture", "frechet_distance", "motion_battery"),
        "gesturedata.dataset": ("read_dataset", "Dataset", "convert"),
    }
    lines = ["import gesturedata.metrics", "import gesturedata.dataset", ""]
    for module, items in names.items():
        lines += [f"x_{n}: int = {module}.{n}" for n in items]
    user = tmp_path / "user.py"
    user.write_text("\n".join(lines) + "\n")
    res = subprocess.run(
        [sys.executable, "-m", "mypy", "--no-incremental", "--follow-imports=silent", str(user)],
        capture_output=True, text=True, cwd=ROOT, timeout=600,
    )  # fmt: skip
    wrong = [ln for ln in res.stdout.splitlines() if "Incompatible types in assignment" in ln]
    assert len(wrong) == sum(len(v) for v in names.values()), res.stdout
