"""Helpers shared by the CLI verbs: the common options, JSON output, progress bars, outputs.

The conventions every verb follows (see the ``gesturedata.cli`` docstring): a verb that writes
refuses an existing output unless ``--force`` (:func:`refuse_existing`); rates and counts are
range-checked by click; robots come from :data:`gesturedata.robots.KNOWN_ROBOTS`; one arm
inverse-kinematics default (:data:`DEFAULT_METHOD`); ``--json`` prints one document on stdout.
"""

from __future__ import annotations

import functools
import json
import sys
from collections.abc import Callable, Iterable, Iterator, Sequence
from pathlib import Path
from typing import Any, TypeVar

import click
import numpy as np

from gesturedata.errors import OutputExistsError
from gesturedata.robots import KNOWN_ROBOTS
from gesturedata.types import DEFAULT_RATE_HZ, MAX_RATE_HZ, rate_hz_problem
from gesturedata.util.json_round import json_default as values_json_default
from gesturedata.util.json_round import round_for_json

__all__ = [
    "DEFAULT_METHOD",
    "DEFAULT_RATE_HZ",
    "MAX_RATE_HZ",
    "METHODS",
    "RATE_HZ",
    "FiniteFloatRange",
    "RateHz",
    "choice_option",
    "count_option",
    "emit_json",
    "executor_options",
    "executor_options_for",
    "force_option",
    "fps_option",
    "json_default",
    "json_option",
    "method_option",
    "nan_to_none",
    "output_option",
    "progress",
    "progress_bar",
    "quiet_option",
    "rate_option",
    "refuse_existing",
    "robot_option",
    "round_for_json",
    "seed_option",
]

T = TypeVar("T")
F = TypeVar("F", bound=Callable[..., Any])

METHODS: tuple[str, ...] = ("closed-form", "pantilt")
"""Arm inverse kinematics on the command line (``retarget`` and ``recognize``)."""
DEFAULT_METHOD = "closed-form"
"""The one ``--method`` default of every verb that retargets."""

json_option = click.option(
    "--json", "as_json", is_flag=True, help="Print one JSON document on stdout and nothing else."
)
quiet_option = click.option("--quiet", "-q", is_flag=True, help="No progress bar.")
force_option = click.option("--force", is_flag=True, help="Replace an existing output.")


class FiniteFloatRange(click.FloatRange):
    """:class:`click.FloatRange` that also refuses NaN (which compares false with every bound)."""

    name = "float range"

    def convert(self, value: Any, param: click.Parameter | None, ctx: click.Context | None) -> Any:
        out = super().convert(value, param, ctx)
        if out is not None and not np.isfinite(out):
            self.fail(f"{value!r} is not a finite number.", param, ctx)
        return out


class RateHz(click.FloatRange):
    """A rate in Hz (frames per second): finite, ``0 < x <= MAX_RATE_HZ``; the one type of every
    rate option (``--rate``, ``--fps``) of every verb. Anything else is a usage error (exit 2)
    naming the option and the value: ``Invalid value for '--fps': 5000 is outside 0 < x <= 1000
    Hz (frames per second).``"""

    name = "rate"

    def __init__(self) -> None:
        super().__init__(min=0.0, min_open=True, max=MAX_RATE_HZ)

    def get_metavar(self, param: click.Parameter, ctx: click.Context | None = None) -> str:
        return "HZ"

    def convert(self, value: Any, param: click.Parameter | None, ctx: click.Context | None) -> Any:
        if value is None:
            return None
        x = value
        if isinstance(value, str):
            try:
                x = float(value.strip())
            except ValueError:
                x = value
        why = rate_hz_problem(x)
        if why is not None:
            self.fail(f"{value} {why}.", param, ctx)
        return float(x)

    def __repr__(self) -> str:
        return f"RateHz(0 < x <= {MAX_RATE_HZ:g})"


RATE_HZ = RateHz()
"""The shared :class:`RateHz` instance: ``click.option("--fps", type=RATE_HZ)``."""


def choice_option(*decls: str, choices: Sequence[str], default: str, help: str) -> Callable[[F], F]:
    """An option that takes one of ``choices`` (case-sensitive), ``default`` shown in the help;
    ``decls`` as for :func:`click.option` (the flag, then optionally the parameter's name)."""
    return click.option(
        *decls, type=click.Choice(choices), default=default, show_default=True, help=help
    )


def count_option(*decls: str, minimum: int, default: int, help: str) -> Callable[[F], F]:
    """A whole-number option ``>= minimum``, ``default`` shown in the help; ``decls`` as for
    :func:`click.option`."""
    return click.option(
        *decls, type=click.IntRange(min=minimum), default=default, show_default=True, help=help
    )


def robot_option(
    *, default: str | None = "pepper", help: str = "Robot to retarget onto."
) -> Callable[[F], F]:
    """``--robot`` with the choices of :data:`gesturedata.robots.KNOWN_ROBOTS`."""
    return click.option(
        "--robot",
        type=click.Choice(KNOWN_ROBOTS),
        default=default,
        show_default=default is not None,
        help=help,
    )


def rate_option(
    *, default: float | None = DEFAULT_RATE_HZ, help: str = "Output frame rate, Hz."
) -> Callable[[F], F]:
    """``--rate`` (stored as ``rate_hz``): a rate of :data:`RATE_HZ` (finite, 0 < x <= 1 kHz)."""
    return click.option(
        "--rate",
        "rate_hz",
        type=RATE_HZ,
        default=default,
        show_default=default is not None,
        help=help,
    )


def fps_option(
    *, help: str = "Frame rate of files without timestamps (OpenPose JSON folders), Hz."
) -> Callable[[F], F]:
    """``--fps``: a rate of :data:`RATE_HZ` (finite, 0 < x <= 1 kHz); no default (the data's)."""
    return click.option("--fps", type=RATE_HZ, default=None, help=help)


def method_option(*, default: str | None = DEFAULT_METHOD) -> Callable[[F], F]:
    """``--method``: the arm inverse kinematics, one of :data:`METHODS`."""
    return click.option(
        "--method",
        type=click.Choice(METHODS),
        default=default,
        show_default=default is not None,
        help="Arm inverse kinematics: closed-form (the default of every verb) or pantilt "
        "(the singularity-robust pan-tilt inverse of Yan et al. (2012)).",
    )


def output_option(
    help: str,
    *,
    dest: str = "out",
    path_type: click.Path | None = None,
    default: Path | None = None,
) -> Callable[[F], F]:
    """``--output`` / ``-o``: where a verb writes, stored as ``dest``.

    Parameters
    ----------
    help
        What is written there (a file or a folder, and which).
    dest
        The name of the verb function's parameter that receives it.
    path_type
        The click path type (default: ``click.Path(path_type=Path)``, file or folder).
    default
        Where to write when the option is not given; None makes the option required.
    """
    kind = path_type or click.Path(path_type=Path)
    if default is None:
        return click.option("--output", "-o", dest, required=True, type=kind, help=help)
    return click.option(
        "--output", "-o", dest, type=kind, default=default, show_default=True, help=help
    )


def seed_option(help: str = "Random seed.") -> Callable[[F], F]:
    """``--seed``: a whole number >= 0, default 0; ``help`` says what it seeds."""
    return count_option("--seed", minimum=0, default=0, help=help)


def refuse_existing(paths: Path | Sequence[Path], force: bool) -> None:
    """Raise :class:`OutputExistsError` when one of ``paths`` exists and ``force`` is off.

    Called by every verb that writes before it starts the work, so a run never ends by
    silently replacing an earlier result.
    """
    for p in [paths] if isinstance(paths, Path) else paths:
        if (p.exists() or p.is_symlink()) and not force:
            raise OutputExistsError(
                f"{p} already exists; pass --force to replace it (or choose another -o)", path=p
            )


def json_default(obj: Any) -> Any:
    """JSON encoder: sets sorted, the rest as :func:`gesturedata.util.json_round.json_default`
    (numpy scalars and arrays, paths)."""
    if isinstance(obj, (set, frozenset)):
        return sorted(obj)
    return values_json_default(obj)


def emit_json(doc: Any) -> None:
    """Print ``doc`` as one JSON document on stdout (NaN written as null; rates and times
    rounded to what they mean, :func:`round_for_json`)."""
    text = json.dumps(
        nan_to_none(round_for_json(doc)), default=json_default, indent=2, allow_nan=False
    )
    click.echo(text)


def nan_to_none(obj: Any) -> Any:
    """``obj`` with every non-finite float replaced by None, recursively (for strict JSON)."""
    if isinstance(obj, float) and not np.isfinite(obj):
        return None
    if isinstance(obj, np.floating) and not np.isfinite(obj):
        return None
    if isinstance(obj, dict):
        return {k: nan_to_none(v) for k, v in obj.items()}
    if isinstance(obj, (list, tuple)):
        return [nan_to_none(v) for v in obj]
    return obj


def progress_bar(**kwargs: Any) -> Any:
    """A tqdm progress bar on stderr that leaves no line behind, with ``kwargs`` as for tqdm.

    Without tqdm's monitor thread (``monitor_interval = 0``): the bars here are refreshed by
    their updates, and a thread left running would keep a long MCAP channel from being read in
    two processes (:mod:`gesturedata.ingest._split_read` forks only with no other thread)."""
    return _bar_class()(**{"file": sys.stderr, "leave": False, **kwargs})


@functools.cache
def _bar_class() -> Any:
    from tqdm import tqdm

    class _Bar(tqdm):  # type: ignore[misc]  # tqdm ships no types
        monitor_interval = 0

    return _Bar


def progress(
    items: Iterable[T], *, desc: str, total: int | None = None, quiet: bool = False
) -> Iterator[T]:
    """Iterate with a progress bar on stderr, silent when stderr is not a terminal or ``quiet``."""
    disable = quiet or not sys.stderr.isatty()
    yield from progress_bar(iterable=items, desc=desc, total=total, disable=disable)


def executor_options_for(local: str) -> Callable[[F], F]:
    """``--executor local|ray`` and ``--ray-address``: where a stage's tasks run (parameters
    ``executor`` and ``ray_address``; see :mod:`gesturedata.executors`), with ``local`` saying
    in words where this verb's local tasks run (e.g. "in this process")."""

    def decorate(fn: F) -> F:
        fn = click.option(
            "--ray-address",
            default=None,
            metavar="ADDRESS|auto",
            help="Ray cluster to attach to (default: $GESTUREDATA_RAY_ADDRESS, else a new "
            "local Ray).",
        )(fn)
        fn = choice_option(
            "--executor",
            choices=["local", "ray"],
            default="local",
            help=f"Where the tasks run: local ({local}) or ray (Ray Core tasks, extra "
            "gesturedata[ray]); the results are the same.",
        )(fn)
        return fn

    return decorate


executor_options = executor_options_for("on this machine")
""":func:`executor_options_for` with a verb-neutral wording of ``local``."""


def map_function(executor: str, ray_address: str | None) -> tuple[Callable[..., Any], Any]:
    """``(map_fn, executor or None)`` for ``--executor``/``--ray-address``: the built-in
    :func:`map` for ``local`` without an address, else the executor's ordered map (the caller
    closes the executor)."""
    if executor == "local" and ray_address is None:
        return map, None
    from gesturedata.executors import get_executor

    ex = get_executor(executor, address=ray_address)
    return ex.map, ex
