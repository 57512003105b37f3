"""``--units``, ``--up``, ``--mapping``, ``--keep-tpose``: the BVH reader's options, shared by the
commands that read recordings."""

from __future__ import annotations

from collections.abc import Callable
from pathlib import Path
from typing import TYPE_CHECKING, Any, TypedDict, TypeVar

import click

if TYPE_CHECKING:
    from gesturedata.ingest import BvhInfoRecord

__all__ = ["BvhReadOptions", "bvh_lines", "bvh_options", "bvh_read_options"]

F = TypeVar("F", bound=Callable[..., Any])

_UNITS = ("m", "dm", "cm", "mm", "inch", "cmu")
_UP = ("x", "y", "z", "-x", "-y", "-z")


class BvhReadOptions(TypedDict, total=False):
    """The BVH options given (only those given), as keyword arguments of
    :class:`~gesturedata.ingest.ReadOptions` and :func:`gesturedata.ingest.inspect`."""

    units: str
    up: str
    mapping: str
    keep_tpose: bool


def bvh_options(fn: F) -> F:
    """Add the four BVH options (parameters ``units``, ``up``, ``mapping``, ``keep_tpose``)."""
    fn = click.option(
        "--keep-tpose",
        is_flag=True,
        help="BVH: keep a converter's T-pose first frame (dropped by default).",
    )(fn)
    fn = click.option(
        "--mapping",
        type=click.Path(exists=True, dir_okay=False, path_type=Path),
        default=None,
        help="BVH: rig mapping file (TOML [joints] table; default bvh-mapping.toml beside the "
        "file, else the rig found by joint names).",
    )(fn)
    fn = click.option(
        "--up",
        type=click.Choice(_UP, case_sensitive=False),
        default=None,
        help="BVH: up axis of the file (default: detected from the rest pose).",
    )(fn)
    fn = click.option(
        "--units",
        type=click.Choice(_UNITS, case_sensitive=False),
        default=None,
        help="BVH: length unit of the file; cmu = CMU units, 1/0.45 inch (default: guessed "
        "from the skeleton's stature).",
    )(fn)
    return fn


def bvh_read_options(
    units: str | None, up: str | None, mapping: Path | None, keep_tpose: bool
) -> BvhReadOptions:
    """The options given, as keyword arguments of :func:`gesturedata.ingest.read`."""
    out: BvhReadOptions = {}
    if units is not None:
        out["units"] = units.lower()
    if up is not None:
        out["up"] = up.lower()
    if mapping is not None:
        out["mapping"] = str(mapping)
    if keep_tpose:
        out["keep_tpose"] = True
    return out


def bvh_lines(info: BvhInfoRecord) -> list[str]:
    """The lines ``inspect`` prints about a BVH file (``InspectResult.bvh``)."""
    tpose = (
        "; frame 0 is a T-pose (dropped unless --keep-tpose)" if info["tpose_first_frame"] else ""
    )
    rig = info["mapping"]
    how = {"structure": "found by the kinematic tree", "user mapping": "from the mapping file"}
    rig_text = how.get(rig, f"found by the kinematic tree, names as in the {rig} convention")
    return [
        f"bvh:         {len(info['joints'])} joints, {info.get('channels', 0)} channels, "
        f"{info['n_frames']} frames, Frame Time {info['frame_time_s']:g} s "
        f"({info['rate_hz']:.4g} Hz){tpose}",
        f"  units {info['units']} ({info['units_source']}; standing stature "
        f"{info['stature']:.4g} file units = {info.get('stature_m', float('nan')):.2f} m), "
        f"up {info['up']} ({info['up_source']}), rig {rig_text}",
        "  mapped: "
        + ", ".join(f"{k}={v}" for k, v in info["mapped"].items())
        + (
            "" if "Neck" in info["mapped"] else "; no neck joint: Neck placed between the shoulders"
        ),
        "  joints: " + " ".join(info["joints"]),
    ]
