"""The generator registry: entry points of the group ``gesturedata.generators``.

Built-in generators are declared in gesturedata's own ``pyproject.toml`` exactly as a third-party
package declares one, e.g.::

    [project.entry-points."gesturedata.generators"]
    mine = "my_package.module:MyGenerator"

so a generator plugs in by installing its distribution; nothing in gesturedata changes.
"""

from __future__ import annotations

import importlib
import importlib.util
from dataclasses import dataclass, field
from importlib.metadata import EntryPoint, entry_points
from typing import Any

from gesturedata.errors import ModelError

__all__ = ["GROUP", "GeneratorInfo", "available_generators", "load_generator"]

GROUP = "gesturedata.generators"

_METHODS = ("parameters", "fit", "sample", "save", "load", "describe")


@dataclass(frozen=True)
class GeneratorInfo:
    """One registered generator.

    Attributes
    ----------
    name
        Registry name (the entry point's name).
    target
        The entry point's ``module:Class``.
    package
        Distribution that declares it (``""`` when unknown).
    version
        That distribution's version (``""`` when unknown).
    available
        True when its module imports, the class has the protocol's methods and every module in its
        ``requires`` is installed.
    missing
        Required modules that are not installed.
    install_hint
        Command that installs what is missing (from the class, or a generic one).
    error
        Why it is unavailable, in words (``""`` when available).
    """

    name: str
    target: str
    package: str
    version: str
    available: bool
    missing: list[str] = field(default_factory=list)
    install_hint: str = ""
    error: str = ""

    def as_dict(self) -> dict[str, Any]:
        """JSON-ready fields."""
        return {
            "name": self.name,
            "target": self.target,
            "package": self.package,
            "version": self.version,
            "available": self.available,
            "missing": list(self.missing),
            "install_hint": self.install_hint,
            "error": self.error,
        }


def _entry_points() -> list[EntryPoint]:
    seen: set[tuple[str, str]] = set()
    out: list[EntryPoint] = []
    for ep in sorted(entry_points(group=GROUP), key=lambda e: e.name):
        key = (ep.name, ep.value)
        if key not in seen:  # the same distribution can appear twice on sys.path
            seen.add(key)
            out.append(ep)
    return out


def _dist(ep: EntryPoint) -> tuple[str, str]:
    dist = ep.dist
    if dist is None:
        return "", ""
    return str(dist.metadata["Name"] or dist.name), str(dist.version)


def _inspect(ep: EntryPoint) -> tuple[GeneratorInfo, type[Any] | None]:
    package, version = _dist(ep)

    def make(
        available: bool, *, missing: list[str] | None = None, hint: str = "", error: str = ""
    ) -> GeneratorInfo:
        return GeneratorInfo(
            name=ep.name,
            target=ep.value,
            package=package,
            version=version,
            available=available,
            missing=list(missing or []),
            install_hint=hint,
            error=error,
        )

    generic_hint = f"pip install {package}" if package else ""
    try:
        cls = ep.load()
    except ModuleNotFoundError as err:
        module = ep.module
        # the generator's own module is absent, or one of its imports is
        missing_name = err.name or module
        own = module == missing_name or module.startswith(f"{missing_name}.")
        why = (
            f"module {module} is missing from {package or 'its package'}, which declares the "
            "entry point; reinstall or upgrade that package"
            if own
            else f"its module {module} needs {missing_name}, which is not installed"
        )
        info = make(
            False,
            missing=[] if own else [missing_name],
            hint=(f"pip install --upgrade {package}" if package else "")
            if own
            else f"pip install {missing_name}",
            error=why,
        )
        return info, None
    except Exception as err:
        # a broken plug-in must not break the listing of the others: its error is reported in
        # `error` (and raised by load_generator), not hidden
        info = make(
            False,
            hint=generic_hint,
            error=f"loading {ep.value} failed: {type(err).__name__}: {err}",
        )
        return info, None
    lacking = [m for m in _METHODS if not callable(getattr(cls, m, None))]
    if not isinstance(cls, type) or lacking:
        info = make(
            False,
            hint=generic_hint,
            error=f"{ep.value} is not a generator class (lacks {', '.join(lacking) or 'a class'})",
        )
        return info, None
    requires = tuple(getattr(cls, "requires", ()))
    hint = str(getattr(cls, "install_hint", "") or generic_hint)
    missing = [m for m in requires if importlib.util.find_spec(m) is None]
    if missing:
        info = make(
            False,
            missing=missing,
            hint=hint,
            error=f"needs {', '.join(missing)}, not installed",
        )
        return info, cls
    return make(True, hint=hint), cls


def available_generators() -> list[GeneratorInfo]:
    """Every generator registered under ``gesturedata.generators``, installed or not, by name.

    Importing each entry point's module is cheap for the built-in generators (torch is imported
    only when the GAN trains or samples); missing required modules are found without importing them.
    """
    return [_inspect(ep)[0] for ep in _entry_points()]


def load_generator(name: str) -> type[Any]:
    """The generator class registered as ``name``.

    Raises
    ------
    ModelError
        For an unknown name (listing the registered ones) or an unavailable generator (saying what
        is missing and the command that installs it).
    """
    eps = [ep for ep in _entry_points() if ep.name == name]
    if not eps:
        names = ", ".join(ep.name for ep in _entry_points()) or "none"
        raise ModelError(
            f"unknown generator {name!r}; registered generators: {names} "
            "(`gesturedata generators` lists them with their status)",
            field="generator",
            value=name,
        )
    if len({ep.value for ep in eps}) > 1:
        sources = "; ".join(f"{ep.value} from {_dist(ep)[0] or '?'}" for ep in eps)
        raise ModelError(
            f"generator name {name!r} is registered more than once ({sources}); uninstall one",
            field="generator",
            value=name,
        )
    info, cls = _inspect(eps[0])
    if not info.available or cls is None:
        hint = f"; install it with: {info.install_hint}" if info.install_hint else ""
        raise ModelError(
            f"generator {name!r} ({info.target}) is unavailable: {info.error}{hint}",
            field="generator",
            value=name,
        )
    return cls
