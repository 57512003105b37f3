"""The package's layers as data, and the checks over the import graph (:mod:`import_graph`).

A package imports only from its own layer or a lower one, and only another package's public
modules (no ``gesturedata.X._private`` from outside ``X``); a package's own private modules are
its business. Function-level imports count (they are edges that run on first call), and so do
``if TYPE_CHECKING:`` ones.

The order follows the data flow of DESIGN.md (ingest → normalise → retarget → the recording
pipeline → dataset → generators → evaluation → report), adjusted to what the code imports:
``speech`` sits below ``ingest`` (ingest reads Praat TextGrids with ``speech.timing``);
``recognition`` sits below ``dataset`` (``convert --moving-only`` keeps the moving stretches that
recognition's segmentation finds); ``metrics``, pure numerics, sits below the generators that fit
its Gaussian mixture and the key-pose system that measures with its motion measures. The map is
written out in docs/architecture.md; keep the two in step.
"""

from __future__ import annotations

import ast
from collections.abc import Mapping, Sequence, Set
from pathlib import Path

from import_graph import PACKAGE, module_names

LAYERS: tuple[frozenset[str], ...] = (
    frozenset({"gesturedata", "errors", "types", "layouts"}),  # 0 core: errors, types, layouts
    frozenset({"util", "executors", "robots"}),  # 1 shared helpers, where tasks run, robot models
    frozenset({"speech"}),  # 2 text → word timings → rule-based gestures
    frozenset({"ingest"}),  # 3 readers (animations and reader limits inside)
    frozenset({"normalize"}),  # 4
    frozenset({"retarget"}),  # 5
    frozenset({"pipeline"}),  # 6 one recording → one joint trajectory
    frozenset({"recognition"}),  # 7 segmentation and recognition of gestures
    frozenset({"dataset"}),  # 8 units, the dataset folder, trajectory files
    frozenset({"metrics"}),  # 9 motion measures, GMM, Fréchet, statistics
    frozenset({"generators", "keypose"}),  # 10 systems that make motion
    frozenset({"evaluation"}),  # 11 the protocol and its result
    frozenset({"audit", "robot_export", "stimuli"}),  # 12 rerun recordings, exports, studies
    frozenset({"report", "demo"}),  # 13
    frozenset({"cli", "__main__"}),  # 14
)
"""Lower layers first; a package may import its own layer and those before it."""

TOP_LEVEL_MODULES = frozenset({"__init__", "__main__", "errors", "types", "layouts"})
"""The only real modules at the top of the package."""


def package_of(module: str) -> str:
    """``gesturedata.ingest._read`` -> ``ingest``; ``gesturedata.errors`` -> ``errors``;
    ``gesturedata`` -> ``gesturedata``."""
    parts = module.split(".")
    return parts[1] if len(parts) > 1 else parts[0]


def _is_private(module: str) -> bool:
    """Whether a module lies in a private module or subpackage below its package."""
    return any(p.startswith("_") and not p.startswith("__") for p in module.split(".")[2:])


def layer_index(layers: Sequence[Set[str]]) -> dict[str, int]:
    return {pkg: i for i, layer in enumerate(layers) for pkg in layer}


def unplaced_packages(graph: Mapping[str, Set[str]], layers: Sequence[Set[str]]) -> list[str]:
    """Packages (and top-level modules) that no layer names."""
    placed = layer_index(layers)
    found = {package_of(m) for m in graph}
    return sorted(found - set(placed))


def upward_edges(
    graph: Mapping[str, Set[str]], layers: Sequence[Set[str]]
) -> list[tuple[str, str]]:
    """Imports from a lower layer to a higher one, as (importer, imported) module pairs."""
    placed = layer_index(layers)
    out = []
    for a, targets in graph.items():
        pa = package_of(a)
        for b in targets:
            pb = package_of(b)
            if pa != pb and placed.get(pb, -1) > placed.get(pa, len(layers)):
                out.append((a, b))
    return sorted(out)


def private_imports(graph: Mapping[str, Set[str]]) -> list[tuple[str, str]]:
    """Imports of another package's private module, as (importer, imported) pairs."""
    return sorted(
        (a, b)
        for a, targets in graph.items()
        for b in targets
        if package_of(a) != package_of(b) and _is_private(b)
    )


def _imported_names(tree: ast.Module) -> set[str]:
    """Dotted names an import statement may load: ``import a.b`` -> a.b, ``from a import b`` ->
    a and a.b (relative imports are not used in the package)."""
    out: set[str] = set()
    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            out.update(alias.name for alias in node.names)
        elif isinstance(node, ast.ImportFrom) and node.module and not node.level:
            out.add(node.module)
            out.update(f"{node.module}.{alias.name}" for alias in node.names)
    return out


def moved_problems(root: Path, moved: Mapping[str, str]) -> list[str]:
    """What is wrong with the moved modules' old paths (``gesturedata.MOVED_MODULES``, old path ->
    new): a file still at the old place, a new place with no module, or an import of an old path
    from inside the package (it would warn at every run)."""
    modules = module_names(root)
    out = []
    for old, new in sorted(moved.items()):
        rel = Path(*old.split("."))
        if (root / rel.with_suffix(".py")).exists() or (root / rel / "__init__.py").exists():
            out.append(f"{old}: a module still stands at the old place")
        if new not in modules:
            out.append(f"{old}: its new place {new} is not a module of the package")
    for name, path in sorted(modules.items()):
        found = _imported_names(ast.parse(path.read_text(encoding="utf-8")))
        hits = {n for n in found if any(n == o or n.startswith(o + ".") for o in moved)}
        # the shortest name of each import (``from old import x`` may name ``old.x`` as well)
        for old in sorted(n for n in hits if not any(n.startswith(m + ".") for m in hits)):
            base = next(o for o in moved if old == o or old.startswith(o + "."))
            out.append(f"{name} imports the old path {old}; import {moved[base]}{old[len(base) :]}")
    return out


def top_level_modules(root: Path) -> list[str]:
    """Module files directly in the package folder (stems)."""
    return sorted(p.stem for p in (root / PACKAGE).glob("*.py"))


def name_collisions(root: Path, graph: Mapping[str, Set[str]]) -> list[tuple[str, str]]:
    """Modules of one name (a leading underscore ignored) in two packages of which one imports
    the other: the reader of ``evaluation.spaces`` next to ``metrics._spaces`` has to keep two
    different things of one name apart. The CLI's verb modules (``cli/_evaluate.py`` for the
    ``evaluate`` verb) are named after their verb by design and left out."""
    pkg_edges = {(package_of(a), package_of(b)) for a, ts in graph.items() for b in ts}
    by_name: dict[str, list[str]] = {}
    for m in module_names(root):
        stem = m.rsplit(".", 1)[-1]
        if m.count(".") < 2 or package_of(m) == "cli" or stem == "__main__":
            continue
        by_name.setdefault(stem.lstrip("_"), []).append(m)
    out = []
    for mods in by_name.values():
        for i, a in enumerate(mods):
            for b in mods[i + 1 :]:
                pa, pb = package_of(a), package_of(b)
                if pa != pb and ((pa, pb) in pkg_edges or (pb, pa) in pkg_edges):
                    out.append((a, b))
    return sorted(out)
