"""The generator plug-in protocol and a base class that handles typed parameters.

A gesture generator learns the distribution of units of movement (L poses × J joints) from a
:class:`~gesturedata.types.UnitSet` and samples new units. Any class with the attributes and methods
of :class:`Generator` can be registered under the entry-point group ``gesturedata.generators``;
subclassing :class:`GeneratorBase` is optional but gives parameter validation for free.
"""

from __future__ import annotations

import json
from collections.abc import Callable, Mapping
from pathlib import Path
from typing import Any, ClassVar, Literal, Protocol, Self, runtime_checkable

import numpy as np
import numpy.typing as npt

from gesturedata.errors import ModelError
from gesturedata.types import UnitSet

__all__ = [
    "Generator",
    "GeneratorBase",
    "ProgressCallback",
    "check_units",
    "coerce_params",
    "parse_assignments",
    "read_json",
    "read_versioned_json",
    "unit_shape",
    "write_json",
    "write_unit_meta",
]

ProgressCallback = Callable[[int, int], None]
"""Called as ``progress(done, total)`` while a generator trains (e.g. epochs done of total)."""

_PARAM_TYPES = (bool, int, float, str)


@runtime_checkable
class Generator(Protocol):
    """What a gesture generator provides (the plug-in protocol).

    Class attributes
    ----------------
    name
        Registry name, e.g. ``"gmm"``.
    requires
        Importable module names the generator needs beyond gesturedata's own dependencies,
        e.g. ``("torch",)``; the registry lists the generator as unavailable when one is missing.
    install_hint
        The command that installs what ``requires`` names, e.g. ``pip install 'gesturedata[gan]'``.

    Methods
    -------
    parameters()
        Class method: the accepted parameters and their defaults (``bool``, ``int``, ``float`` or
        ``str`` values; the default's type is the parameter's type).
    __init__(**params)
        Keyword parameters, a subset of ``parameters()``; unknown keys raise
        :class:`~gesturedata.errors.ModelError` listing the valid ones.
    fit(units, rng, progress=None)
        Learn from ``units`` ((N, L, J) float32); every random choice draws from ``rng``. Returns
        a JSON-serialisable training log (losses per epoch, iterations, ...). A log entry
        ``"curves"`` mapping names to per-epoch lists of numbers is plotted by ``train`` into
        ``loss.png`` (optionally ``"curve_groups"``: panel y label -> curve names).
        ``progress`` is optional in the signature.
    sample(n, rng)
        ``n`` new units, (n, L, J) float32, same joints as the training units.
    save(folder)
        Write the fitted model into the existing folder ``folder`` as arrays and JSON (no pickles).
    load(folder)
        Class method: the model :meth:`save` wrote.
    describe()
        JSON-serialisable description: at least the parameters in use.
    """

    name: ClassVar[str]
    requires: ClassVar[tuple[str, ...]]
    install_hint: ClassVar[str]

    @classmethod
    def parameters(cls) -> dict[str, Any]: ...

    def fit(self, units: UnitSet, rng: np.random.Generator) -> dict[str, Any]: ...

    def sample(self, n: int, rng: np.random.Generator) -> npt.NDArray[np.float32]: ...

    def save(self, folder: Path) -> None: ...

    @classmethod
    def load(cls, folder: Path) -> Self: ...

    def describe(self) -> dict[str, Any]: ...


def coerce_params(
    name: str, defaults: Mapping[str, Any], params: Mapping[str, Any]
) -> dict[str, Any]:
    """Check ``params`` against a generator's ``defaults`` and convert them to the defaults' types.

    Strings (as given by ``--set key=value``) are parsed into the default's type: ``int``,
    ``float``, ``bool`` (``true/false/1/0/yes/no``) or ``str``. Other values must already be of
    that type (an ``int`` is accepted for a ``float``).

    Parameters
    ----------
    name
        Generator name, for messages.
    defaults
        Parameter name -> default value.
    params
        Parameter name -> value given.

    Returns
    -------
    dict
        All parameters: the defaults updated with the converted given values.

    Raises
    ------
    ModelError
        For an unknown key (the message lists the valid ones) or a value of the wrong type.
    """
    unknown = sorted(set(params) - set(defaults))
    if unknown:
        valid = ", ".join(f"{k} (default {v!r})" for k, v in defaults.items()) or "none"
        raise ModelError(
            f"generator {name!r} has no parameter {', '.join(map(repr, unknown))}; "
            f"valid parameters: {valid}",
            field=unknown[0],
            value=params[unknown[0]],
        )
    out = dict(defaults)
    for key, value in params.items():
        out[key] = _coerce_one(name, key, defaults[key], value)
    return out


def _coerce_one(name: str, key: str, default: Any, value: Any) -> Any:
    kind = type(default)
    if kind not in _PARAM_TYPES:
        raise ModelError(
            f"generator {name!r} declares parameter {key!r} with a default of type "
            f"{kind.__name__}; parameters must be bool, int, float or str",
            field=key,
        )
    if isinstance(value, str) and kind is not str:
        text = value.strip()
        try:
            if kind is bool:
                lowered = text.lower()
                if lowered not in {"true", "false", "1", "0", "yes", "no"}:
                    raise ValueError(text)
                return lowered in {"true", "1", "yes"}
            parsed = kind(text)
        except ValueError as err:
            raise ModelError(
                f"generator {name!r}: parameter {key}={value!r} is not a valid "
                f"{kind.__name__} (default {default!r})",
                field=key,
                value=value,
            ) from err
        if kind is float and not np.isfinite(parsed):
            raise ModelError(
                f"generator {name!r}: parameter {key}={value!r} must be a finite number",
                field=key,
                value=value,
            )
        return parsed
    if kind is float and isinstance(value, int) and not isinstance(value, bool):
        return float(value)
    if type(value) is not kind:
        raise ModelError(
            f"generator {name!r}: parameter {key}={value!r} must be of type {kind.__name__} "
            f"(default {default!r})",
            field=key,
            value=value,
        )
    return value


def parse_assignments(items: tuple[str, ...] | list[str]) -> dict[str, str]:
    """Parse ``key=value`` strings (``--set``) into a dict of strings.

    Raises
    ------
    ModelError
        For an item without ``=`` or with an empty key, or a key given twice.
    """
    out: dict[str, str] = {}
    for item in items:
        key, sep, value = item.partition("=")
        key = key.strip()
        if not sep or not key:
            raise ModelError(
                f"--set {item!r} is not of the form key=value (e.g. --set epochs=50)",
                field="set",
                value=item,
            )
        if key in out:
            raise ModelError(f"--set gives {key!r} twice", field=key, value=item)
        out[key] = value
    return out


class GeneratorBase:
    """Optional base class of generators: typed parameters from ``defaults``, ``describe``.

    Subclasses set ``name``, ``defaults`` (parameter -> default), and optionally ``requires`` and
    ``install_hint``, then implement ``fit``, ``sample``, ``save`` and ``load``. The parameters in
    use are ``self.params``.
    """

    name: ClassVar[str] = ""
    requires: ClassVar[tuple[str, ...]] = ()
    install_hint: ClassVar[str] = ""
    defaults: ClassVar[dict[str, Any]] = {}

    def __init__(self, **params: Any) -> None:
        self.params: dict[str, Any] = coerce_params(self.name, self.defaults, params)

    @classmethod
    def parameters(cls) -> dict[str, Any]:
        """Accepted parameters and their defaults."""
        return dict(cls.defaults)

    def describe(self) -> dict[str, Any]:
        """Name and parameters in use."""
        return {"name": self.name, "params": dict(self.params)}


def check_units(name: str, units: UnitSet) -> npt.NDArray[np.float32]:
    """Return ``units.units`` after checking it is a finite (N, L, J) array with N >= 2.

    Raises
    ------
    ModelError
        Naming the generator and what is wrong.
    """
    arr = np.asarray(units.units)
    if arr.ndim != 3 or arr.shape[0] < 2 or arr.shape[1] < 1 or arr.shape[2] < 1:
        raise ModelError(
            f"generator {name!r} needs at least 2 units of shape (L, J); got an array of shape "
            f"{arr.shape}; build a dataset with more recordings or a smaller --unit-length",
            field="units",
            value=arr.shape,
        )
    if not np.all(np.isfinite(arr)):
        bad = int(np.count_nonzero(~np.all(np.isfinite(arr), axis=(1, 2))))
        raise ModelError(
            f"generator {name!r}: {bad} of {arr.shape[0]} training units hold NaN or infinite "
            "values; rebuild the dataset (convert drops such frames)",
            field="units",
            value=bad,
        )
    return arr.astype(np.float32, copy=False)


def write_json(path: Path, doc: Mapping[str, Any]) -> None:
    """Write ``doc`` as indented JSON (NaN refused)."""
    path.write_text(json.dumps(doc, indent=2, allow_nan=False) + "\n", encoding="utf-8")


def read_json(path: Path, what: str) -> dict[str, Any]:
    """Read a JSON object from ``path``; a missing or corrupt file is a :class:`ModelError`."""
    try:
        doc = json.loads(path.read_text(encoding="utf-8"))
    except FileNotFoundError as err:
        raise ModelError(
            f"{path} is missing; {what} is incomplete (train it again)", path=path
        ) from err
    except (OSError, json.JSONDecodeError, UnicodeDecodeError) as err:
        raise ModelError(f"{path} cannot be read as JSON ({err}); train again", path=path) from err
    if not isinstance(doc, dict):
        raise ModelError(f"{path} holds no JSON object; train again", path=path)
    return doc


def read_versioned_json(
    path: Path, what: str, version: int, *, wording: Literal["reads", "expected"] = "reads"
) -> dict[str, Any]:
    """:func:`read_json`, then its ``format`` checked: another format version is a
    :class:`ModelError` that says which one this gesturedata reads (``wording="reads"``) or
    expects (``"expected"``)."""
    doc = read_json(path, what)
    if doc.get("format") != version:
        wants = f"this gesturedata reads format {version}"
        if wording == "expected":
            wants = f"expected {version}"
        raise ModelError(
            f"{path} has format {doc.get('format')!r}; {wants}; train the model again", path=path
        )
    return doc


def write_unit_meta(
    path: Path, version: int, params: Mapping[str, Any], shape: tuple[int, int], **extra: Any
) -> None:
    """Write the metadata of a model of units: format ``version``, parameters, the unit shape
    (``unit_length``, ``n_joints``), then ``extra`` (:func:`unit_shape` reads the shape back)."""
    doc = {"format": version, "params": params, "unit_length": shape[0], "n_joints": shape[1]}
    write_json(path, doc | extra)


def unit_shape(meta: Mapping[str, Any]) -> tuple[int, int]:
    """(unit length, joints) of what :func:`write_unit_meta` wrote."""
    return int(meta["unit_length"]), int(meta["n_joints"])
