"""The package's import graph, built with :mod:`ast` from the sources (no import executed)."""

from __future__ import annotations

import ast
from pathlib import Path

PACKAGE = "gesturedata"


def module_names(root: Path) -> dict[str, Path]:
    """Dotted name -> source file of every module of the package under ``root``."""
    out: dict[str, Path] = {}
    for f in sorted((root / PACKAGE).rglob("*.py")):
        parts = list(f.relative_to(root).with_suffix("").parts)
        if parts[-1] == "__init__":
            parts = parts[:-1]
        out[".".join(parts)] = f
    return out


def _targets(
    node: ast.Import | ast.ImportFrom, here: str, is_pkg: bool, known: set[str]
) -> set[str]:
    """Package modules an import statement loads (``from pkg import name`` loads ``pkg.name``
    when that is a module, else ``pkg``)."""
    out: set[str] = set()
    if isinstance(node, ast.Import):
        for alias in node.names:
            if alias.name.split(".")[0] == PACKAGE:
                out.add(_deepest(alias.name, known))
        return out
    base = node.module or ""
    if node.level:
        pkg = here.split(".") if is_pkg else here.split(".")[:-1]
        pkg = pkg[: len(pkg) - (node.level - 1)]
        base = ".".join([*pkg, base] if base else pkg)
    if base.split(".")[0] != PACKAGE:
        return out
    for alias in node.names:
        full = f"{base}.{alias.name}"
        out.add(full if full in known else _deepest(base, known))
    return out


def _deepest(name: str, known: set[str]) -> str:
    parts = name.split(".")
    while parts and ".".join(parts) not in known:
        parts.pop()
    return ".".join(parts)


def import_edges(root: Path, *, function_level: bool) -> dict[str, set[str]]:
    """Module -> package modules it imports.

    Module-level imports always count, also those under ``if TYPE_CHECKING:`` (they never run,
    but a cycle of type references is a cycle of the design all the same). With
    ``function_level`` the imports inside functions count too: they run on first call, and a
    cycle through them is a cycle of the design even when it never deadlocks at import.
    Importing ``a.b.c`` also imports its packages, which counts as an edge to the nearest
    package only (the package imports its parents itself).
    """
    mods = module_names(root)
    known = set(mods)
    graph: dict[str, set[str]] = {m: set() for m in mods}
    for name, path in mods.items():
        tree = ast.parse(path.read_text(encoding="utf-8"), filename=str(path))
        is_pkg = path.name == "__init__.py"
        stack: list[tuple[ast.AST, bool]] = [(n, False) for n in tree.body]
        while stack:
            node, in_func = stack.pop()
            if isinstance(node, (ast.Import, ast.ImportFrom)):
                if function_level or not in_func:
                    for t in _targets(node, name, is_pkg, known):
                        if t and t != name:
                            graph[name].add(t)
                            parent = t.rpartition(".")[0]
                            if parent and parent != name and not name.startswith(parent + "."):
                                graph[name].add(parent)
                continue
            func = isinstance(node, (ast.FunctionDef, ast.AsyncFunctionDef, ast.Lambda))
            stack.extend((c, in_func or func) for c in ast.iter_child_nodes(node))
    return graph


def cycles(graph: dict[str, set[str]]) -> list[list[str]]:
    """Strongly connected components with more than one module (Tarjan), each sorted."""
    index: dict[str, int] = {}
    low: dict[str, int] = {}
    on: set[str] = set()
    stack: list[str] = []
    out: list[list[str]] = []
    counter = 0

    def visit(v: str) -> None:
        nonlocal counter
        index[v] = low[v] = counter
        counter += 1
        stack.append(v)
        on.add(v)
        for w in sorted(graph.get(v, ())):
            if w not in index:
                visit(w)
                low[v] = min(low[v], low[w])
            elif w in on:
                low[v] = min(low[v], index[w])
        if low[v] == index[v]:
            comp = []
            while True:
                w = stack.pop()
                on.discard(w)
                comp.append(w)
                if w == v:
                    break
            if len(comp) > 1:
                out.append(sorted(comp))

    for v in sorted(graph):
        if v not in index:
            visit(v)
    return out
