"""Lazily loaded package names (PEP 562): a package's ``__getattr__`` and ``__dir__`` built from
its table of public name → submodule, so that importing the package imports none of them."""

from __future__ import annotations

import importlib
from collections.abc import Callable, Iterable, Mapping
from typing import Any

__all__ = ["lazy_attributes"]


def lazy_attributes(
    package: str, where: Mapping[str, str], names: Iterable[str]
) -> tuple[Callable[[str], Any], Callable[[], list[str]]]:
    """The module ``__getattr__`` and ``__dir__`` of a package whose names load on first use.

    Parameters
    ----------
    package
        The package's full name (its ``__name__``).
    where
        Public name → the package's submodule that defines it (relative, e.g. ``"motion"``).
    names
        What ``dir(package)`` lists (its ``__all__``), sorted there.

    Returns
    -------
    tuple of callable
        ``(__getattr__, __dir__)``: ``__getattr__(name)`` imports ``package.where[name]`` and
        returns its ``name`` (each time: nothing is cached in the package), else raises
        :class:`AttributeError`; ``__dir__()`` is ``sorted(names)``.

    Notes
    -----
    Type checkers do not run ``__getattr__``: the package imports each lazy name under
    ``if TYPE_CHECKING:`` as well, so that they see its real type.
    """
    table = dict(where)
    listed = sorted(names)

    def lazy_getattr(name: str) -> Any:
        if name in table:
            module = importlib.import_module(f"{package}.{table[name]}")
            return getattr(module, name)
        raise AttributeError(f"module {package!r} has no attribute {name!r}")

    def lazy_dir() -> list[str]:
        return list(listed)

    return lazy_getattr, lazy_dir
