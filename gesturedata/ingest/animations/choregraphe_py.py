"""Reader of Choregraphe's Python exports of a timeline ("simplified" and "Bézier" export).

The file is parsed as data with :mod:`ast` — it is never imported or executed, so statements
other than the three lists (``import``, ``ALProxy`` calls, anything else) are ignored. Read::

    names = list()            # or names = ["HeadPitch", ...]
    times = list()
    keys = list()
    names.append("HeadPitch")
    times.append([0.92, 1.56])                       # seconds
    keys.append([0.30, 0.52])                        # radians (hands 0 … 1), or Bézier triples:
    keys.append([[0.30, [3, -0.32, 0.0], [3, 0.21, 0.0]], ...])

A Bézier triple is ``[value, left_handle, right_handle]`` with handles ``[interpolation, d_time,
d_value]`` relative to the key (seconds, radians), as NAOqi's ``angleInterpolationBezier`` takes
them. Plain values get Choregraphe's automatic tangents (see
:mod:`gesturedata.ingest.animations._curves`). The file has no frame rate, so the caller gives the
rate the curves are sampled at.
"""

from __future__ import annotations

import ast
from pathlib import Path
from typing import Any

import numpy as np

from gesturedata.errors import IngestError
from gesturedata.ingest._reader_boundary import reader_boundary
from gesturedata.ingest.animations._curves import Curve, trajectory_from_curves
from gesturedata.types import JointTrajectory

__all__ = ["read_choregraphe_py"]

_LISTS = ("names", "times", "keys")


def _collect(tree: ast.Module, path: Path) -> dict[str, list[Any]]:
    out: dict[str, list[Any]] = {k: [] for k in _LISTS}
    for node in ast.walk(tree):
        try:
            if isinstance(node, ast.Assign) and len(node.targets) == 1:
                target = node.targets[0]
                if isinstance(target, ast.Name) and target.id in _LISTS:
                    if isinstance(node.value, ast.Call):  # names = list()
                        continue
                    out[target.id] = list(ast.literal_eval(node.value))
            elif (
                isinstance(node, ast.Call)
                and isinstance(node.func, ast.Attribute)
                and node.func.attr == "append"
                and isinstance(node.func.value, ast.Name)
                and node.func.value.id in _LISTS
                and len(node.args) == 1
            ):
                out[node.func.value.id].append(ast.literal_eval(node.args[0]))
        except (ValueError, TypeError, SyntaxError) as err:
            raise IngestError(
                f"{path}: line {getattr(node, 'lineno', '?')}: the {_LISTS} entries must be "
                f"literal lists and numbers ({err})",
                path=path,
                field="line",
                value=getattr(node, "lineno", None),
            ) from err
    return out


def _number(x: Any, path: Path, where: str) -> float:
    if isinstance(x, bool) or not isinstance(x, (int, float)) or not np.isfinite(x):
        raise IngestError(f"{path}: {where} is {x!r}; expected a finite number", path=path)
    return float(x)


def _handle(h: Any, path: Path, where: str) -> tuple[float, float]:
    if not isinstance(h, (list, tuple)) or len(h) != 3:
        raise IngestError(
            f"{path}: {where} is {h!r}; a handle is [interpolation, d_time, d_value]", path=path
        )
    return _number(h[1], path, where), _number(h[2], path, where)


def _curve(name: Any, times: Any, keys: Any, path: Path, i: int) -> Curve:
    where = f"entry #{i + 1}"
    if not isinstance(name, str):
        raise IngestError(f"{path}: names {where} is {name!r}; expected a joint name", path=path)
    where = f"entry #{i + 1} ({name})"
    if not isinstance(times, (list, tuple)) or not isinstance(keys, (list, tuple)):
        times, keys = [times], [keys]
    if len(times) != len(keys) or not times:
        raise IngestError(
            f"{path}: {where} has {len(times)} times and {len(keys)} keys; they must match and "
            "not be empty",
            path=path,
            field=name,
        )
    n = len(times)
    frames = np.array([_number(t, path, f"{where} time #{k + 1}") for k, t in enumerate(times)])
    values = np.empty(n)
    left = np.full((n, 2), np.nan)
    right = np.full((n, 2), np.nan)
    for k, key in enumerate(keys):
        kw = f"{where} key #{k + 1}"
        if isinstance(key, (list, tuple)):
            if len(key) not in (1, 3):
                raise IngestError(
                    f"{path}: {kw} is {key!r}; expected a value or [value, left, right]",
                    path=path,
                    field=name,
                )
            values[k] = _number(key[0], path, kw)
            if len(key) == 3:
                left[k] = _handle(key[1], path, f"{kw} left handle")
                right[k] = _handle(key[2], path, f"{kw} right handle")
        else:
            values[k] = _number(key, path, kw)
    if np.any(np.diff(frames) <= 0):
        raise IngestError(
            f"{path}: {where} times are not strictly increasing: {frames.tolist()}",
            path=path,
            field=name,
        )
    return Curve(name, frames, values, left, right, 1.0)


@reader_boundary
def read_choregraphe_py(
    path: str | Path, *, rate_hz: float, robot: str = "pepper"
) -> JointTrajectory:
    """Read a Choregraphe Python export without executing it.

    Parameters
    ----------
    path
        The ``.py`` file.
    rate_hz
        Rate the key curves are sampled at, Hz (the file has none).
    robot
        Robot name given to the trajectory.

    Returns
    -------
    JointTrajectory
        (T, J) radians (hands 0 … 1), times from the first key.
    """
    path = Path(path)
    if not (np.isfinite(rate_hz) and rate_hz > 0):
        raise IngestError(
            f"{path}: a Python export has no frame rate; pass a positive rate_hz (got {rate_hz!r})",
            path=path,
            field="rate_hz",
            value=rate_hz,
        )
    try:
        tree = ast.parse(path.read_text(encoding="utf-8"), filename=str(path))
    except SyntaxError as err:
        raise IngestError(
            f"{path}: not valid Python (line {err.lineno}: {err.msg})", path=path
        ) from err
    except (OSError, UnicodeDecodeError) as err:
        raise IngestError(f"{path}: cannot read ({err})", path=path) from err
    lists = _collect(tree, path)
    lengths = {k: len(v) for k, v in lists.items()}
    if len(set(lengths.values())) != 1 or lengths["names"] == 0:
        raise IngestError(
            f"{path}: expected equally long, non-empty names, times and keys lists; found "
            f"{lengths}",
            path=path,
        )
    if len(set(lists["names"])) != len(lists["names"]):
        raise IngestError(f"{path}: a joint is listed twice in names", path=path, field="names")
    curves = [
        _curve(n, t, k, path, i)
        for i, (n, t, k) in enumerate(
            zip(lists["names"], lists["times"], lists["keys"], strict=True)
        )
    ]
    return trajectory_from_curves(
        curves,
        step=1.0 / rate_hz,
        rate_hz=rate_hz,
        path=str(path),
        fmt="choregraphe_py",
        robot=robot,
    )
