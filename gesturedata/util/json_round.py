"""Floats in JSON rounded to what they mean: rates to 1e-9 Hz, times to 1 µs.

For every JSON document the toolkit writes for people to read (the CLI's ``--json``, the report's
and ``evaluate``'s ``metrics.json``): ``15.000000000000053`` Hz is 15 Hz and a key time of
``48.800000000000004`` s is 48.8 s.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np

__all__ = ["RATE_DIGITS", "TIME_DIGITS", "json_default", "round_for_json"]

RATE_DIGITS = 9
"""Decimals of a rate in printed JSON (1e-9 Hz): ``15.000000000000053`` is 15."""
TIME_DIGITS = 6
"""Decimals of a time in printed JSON (1 µs): ``2.6000000000000005`` is 2.6."""

_NOT_TIMES = ("_rad_s", "_m_s", "_deg_s", "_per_s")


def _digits(key: str) -> int | None:
    """Decimals to keep of a float under ``key``: rates (``fps``, ``rate``, ``*_hz``, ``*_per_s``,
    ``*_per_second``) to :data:`RATE_DIGITS`, times in seconds (``*_s``, ``seconds``; not speeds
    such as ``*_rad_s``) to :data:`TIME_DIGITS`, others kept."""
    k = key.lower()
    if k in ("fps", "rate", "hz") or k.endswith(("_hz", "_fps", "_per_s", "_per_second")):
        return RATE_DIGITS
    if k == "seconds" or (k.endswith("_s") and not k.endswith(_NOT_TIMES)):
        return TIME_DIGITS
    return None


def round_for_json(obj: Any, _digits_now: int | None = None) -> Any:
    """``obj`` with the floats of rate and time fields rounded to what they mean, recursively:
    a float (or a list of them) under a rate key to 1e-9, under a time key to 1 µs (see
    :func:`_digits`); other values as they are. For the JSON the CLI prints, where
    ``15.000000000000004`` Hz is 15 Hz and a key time of ``48.800000000000004`` s is 48.8 s."""
    if isinstance(obj, dict):  # a key of its own decides, else the enclosing one's (timings_s)
        return {k: round_for_json(v, _digits(str(k)) or _digits_now) for k, v in obj.items()}
    if isinstance(obj, (list, tuple)):
        return [round_for_json(v, _digits_now) for v in obj]
    if _digits_now is not None and isinstance(obj, (float, np.floating)) and np.isfinite(obj):
        return round(float(obj), _digits_now)
    return obj


def json_default(obj: Any) -> Any:
    """``default`` of :func:`json.dumps` for numpy scalars and arrays and paths (their values, as
    lists and strings); anything else is a ``TypeError``."""
    if isinstance(obj, np.generic):
        return obj.item()
    if isinstance(obj, np.ndarray):
        return obj.tolist()
    if isinstance(obj, Path):
        return str(obj)
    raise TypeError(f"not JSON serialisable: {type(obj).__name__}")
