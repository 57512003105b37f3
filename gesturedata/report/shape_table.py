"""The report's shape-error table: per recording and arm, from the dataset manifest (issue 12).

Self-contained so that the report's restructuring can move it as it is: :func:`shape_error_rows`
reads the ``shape_error`` field that :func:`gesturedata.dataset.write_dataset` records per
recording (see :func:`gesturedata.retarget.shape.summary`) and returns a header and rows.
"""

from __future__ import annotations

from typing import Any

__all__ = ["HEADER", "shape_error_rows"]

HEADER = [
    "recording",
    "arm",
    "frames",
    "at a limit (%)",
    "upper arm median / p95 (deg)",
    "forearm median / p95 (deg)",
    "at a limit: upper arm / forearm p95 (deg)",
    "played, median / p95 / max (deg)",
    "velocity stage added, median / p95 / max (deg)",
]


def _pair(stats: dict[str, Any], a: str = "median", b: str = "p95") -> str:
    def one(v: Any) -> str:
        return "–" if v is None else f"{float(v):.1f}"

    return f"{one(stats.get(a))} / {one(stats.get(b))}"


def _three(stats: dict[str, Any]) -> str:
    """``median / p95 / max`` (an older manifest without the median or max shows "–")."""
    return " / ".join(
        "–" if stats.get(k) is None else f"{float(stats[k]):.1f}" for k in ("median", "p95", "max")
    )


def shape_error_rows(manifest: dict[str, Any]) -> tuple[list[str], list[list[str]]]:
    """(header, rows) of the shape-error table; no rows when no recording has a shape error
    (joint-state recordings, datasets written before issue 12)."""
    rows: list[list[str]] = []
    for rec in manifest.get("recordings", []):
        for side, se in sorted((rec.get("shape_error") or {}).items()):
            frac = se.get("at_limit_fraction")
            lim = se.get("at_limit", {})
            p95u = lim.get("upper_arm_deg", {}).get("p95")
            p95f = lim.get("forearm_deg", {}).get("p95")
            rows.append(
                [
                    str(rec.get("name", "")),
                    side,
                    str(se.get("frames", 0)),
                    "–" if frac is None else f"{100 * float(frac):.0f}",
                    _pair(se.get("upper_arm_deg", {})),
                    _pair(se.get("forearm_deg", {})),
                    _pair({"u": p95u, "f": p95f}, "u", "f"),
                    _three(se.get("final_deg", {})),
                    _three(se.get("velocity_added_deg", {})),
                ]
            )
    return list(HEADER), rows
