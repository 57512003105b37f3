"""Helpers shared by the CLI verbs: JSON output, progress bars, paths."""

from __future__ import annotations

import json
import sys
from collections.abc import Iterable, Iterator
from pathlib import Path
from typing import Any, TypeVar

import click
import numpy as np

__all__ = ["emit_json", "json_default", "json_option", "nan_to_none", "progress", "quiet_option"]

T = TypeVar("T")

json_option = click.option(
    "--json", "as_json", is_flag=True, help="Print one JSON document on stdout and nothing else."
)
quiet_option = click.option("--quiet", "-q", is_flag=True, help="No progress bar.")


def json_default(obj: Any) -> Any:
    """JSON encoder for numpy scalars and arrays, paths and tuples."""
    if isinstance(obj, np.generic):
        return obj.item()
    if isinstance(obj, np.ndarray):
        return obj.tolist()
    if isinstance(obj, Path):
        return str(obj)
    if isinstance(obj, (set, frozenset)):
        return sorted(obj)
    raise TypeError(f"not JSON serialisable: {type(obj).__name__}")


def emit_json(doc: Any) -> None:
    """Print ``doc`` as one JSON document on stdout (NaN written as null)."""
    text = json.dumps(nan_to_none(doc), default=json_default, indent=2, allow_nan=False)
    click.echo(text)


def nan_to_none(obj: Any) -> Any:
    if isinstance(obj, float) and not np.isfinite(obj):
        return None
    if isinstance(obj, np.floating) and not np.isfinite(obj):
        return None
    if isinstance(obj, dict):
        return {k: nan_to_none(v) for k, v in obj.items()}
    if isinstance(obj, (list, tuple)):
        return [nan_to_none(v) for v in obj]
    return obj


def progress(
    items: Iterable[T], *, desc: str, total: int | None = None, quiet: bool = False
) -> Iterator[T]:
    """Iterate with a progress bar on stderr, silent when stderr is not a terminal or ``quiet``."""
    from tqdm import tqdm

    disable = quiet or not sys.stderr.isatty()
    yield from tqdm(items, desc=desc, total=total, disable=disable, file=sys.stderr, leave=False)
