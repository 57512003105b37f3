"""``gesturedata inspect PATH [--json]``."""

from __future__ import annotations

import math

import click

from gesturedata.cli._common import emit_json, json_option

__all__ = ["command"]


@click.command("inspect")
@click.argument("path", type=click.Path(path_type=str))
@json_option
def command(path: str, as_json: bool) -> None:
    """Topics, types, counts and rates of the recording at PATH, and what is readable."""
    from gesturedata.ingest import inspect

    res = inspect(path)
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
    if not res.keypoint_topics():
        click.echo("no keypoint stream: gesturedata cannot read keypoints from this recording")
