"""``gesturedata inspect PATH [--json]``."""

from __future__ import annotations

import math
from pathlib import Path

import click

from gesturedata.cli._bvh_options import bvh_options, bvh_read_options, echo_bvh
from gesturedata.cli._common import emit_json, json_option

__all__ = ["command"]


@click.command("inspect")
@click.argument("path", type=click.Path(path_type=str))
@bvh_options
@json_option
def command(
    path: str, units: str | None, up: str | None, mapping: Path | None, keep_tpose: bool,
    as_json: bool,
) -> None:  # fmt: skip
    """Topics, types, counts and rates of the recording at PATH, and what is readable."""
    from gesturedata.ingest import inspect

    opts = bvh_read_options(units, up, mapping, False)
    res = inspect(path, **opts)
    if as_json:
        emit_json(res.to_dict())
        return
    dur = "unknown" if math.isnan(res.duration_s) else f"{res.duration_s:.3f} s"
    click.echo(f"{res.path}  [{res.format}]  duration {dur}  start {res.start_time or 'unknown'}")
    rows = [("topic", "type", "count", "rate Hz", "role")]
    for t in res.topics:
        rate = "-" if math.isnan(t.rate_hz) else f"{t.rate_hz:.2f}"
        rows.append((t.name, t.type, str(t.count), rate, t.role or "-"))
    widths = [max(len(r[i]) for r in rows) for i in range(5)]
    for r in rows:
        click.echo(
            "  ".join(
                c.ljust(w) if i < 2 else c.rjust(w) if i < 4 else c
                for i, (c, w) in enumerate(zip(r, widths, strict=True))
            )
        )
    if res.bvh is not None:
        echo_bvh(res.bvh)
    if not res.keypoint_topics():
        click.echo("no keypoint stream: gesturedata cannot read keypoints from this recording")
