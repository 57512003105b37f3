"""``gesturedata inspect PATH [--json]``: what a recording holds, as ``mcap info`` shows it."""

from __future__ import annotations

import math
from pathlib import Path

import click

from gesturedata.cli._bvh_options import bvh_lines, bvh_options, bvh_read_options
from gesturedata.cli._common import emit_json, json_option
from gesturedata.ingest import InspectResult, inspect

__all__ = ["command", "format_inspect"]


def _size(n: int) -> str:
    value = float(n)
    for unit in ("B", "KiB", "MiB", "GiB"):
        if value < 1024 or unit == "GiB":
            return f"{n} B" if unit == "B" else f"{value:.2f} {unit}"
        value /= 1024
    raise AssertionError("unreachable")


def _time(iso: str | None, ns: int) -> str:
    return "unknown (no clock)" if iso is None else f"{iso} ({ns // 10**9}.{ns % 10**9:09d})"


def format_inspect(res: InspectResult) -> list[str]:
    """The lines ``gesturedata inspect`` prints for ``res`` (labels in a column, then topics)."""
    dur = "unknown" if math.isnan(res.duration_s) else f"{res.duration_s:.3f} s"
    files = f"{res.files} file" + ("s" if res.files != 1 else "")
    lines = [
        f"path:        {res.path}",
        f"format:      {res.format}",
        f"storage:     {res.storage}, {files}, {_size(res.size_bytes)}",
        f"compression: {res.compression}",
        f"start:       {_time(res.start_time, res.start_time_ns)}",
        f"end:         {_time(res.end_time, res.end_time_ns)}",
        f"duration:    {dur}",
        f"messages:    {res.message_count}"
        + (f" (counts from {res.counts_from})" if res.counts_from else ""),
        f"topics:      {len(res.topics)}",
    ]
    rows = [("topic", "type", "count", "rate Hz", "role")]
    for t in res.topics:
        rate = "-" if math.isnan(t.rate_hz) else f"{t.rate_hz:.2f}"
        rows.append((t.name, t.type, str(t.count), rate, t.role or "-"))
    widths = [max(len(r[i]) for r in rows) for i in range(5)]
    for r in rows:
        cells = (
            c.ljust(w) if i < 2 else c.rjust(w) if i < 4 else c
            for i, (c, w) in enumerate(zip(r, widths, strict=True))
        )
        lines.append("  " + "  ".join(cells).rstrip())
    parts = []
    for role in res.readable_as:
        names = [t.name for t in res.topics if t.role == role]
        parts.append(f"{role} ({', '.join(names)})" if names and names != [role] else role)
    readable = ", ".join(parts) if parts else "nothing gesturedata can convert"
    lines.append(f"readable:    {readable}")
    lines.append(f"needs:       {' '.join(res.needs) if res.needs else 'no options'}")
    lines.extend(f"note:        {n}" for n in res.notes)
    if res.bvh is not None:
        lines.extend(bvh_lines(res.bvh))
    return lines


@click.command("inspect")
@click.argument("path", type=click.Path(path_type=str))
@bvh_options
@json_option
def command(
    path: str,
    units: str | None,
    up: str | None,
    mapping: Path | None,
    keep_tpose: bool,
    as_json: bool,
) -> None:
    """Format, storage, size, compression, start, end, duration, message total and per-topic
    type/count/rate/role of the recording at PATH, what gesturedata reads from it, and which
    options reading it needs (e.g. --fps for an OpenPose folder). Robot animations (.qianim,
    .xar, Choregraphe .py) and /joint_states recordings show as convert takes them."""
    given = bvh_read_options(units, up, mapping, False)
    res = inspect(path, units=given.get("units"), up=given.get("up"), mapping=given.get("mapping"))
    if as_json:
        emit_json(res.to_dict())
        return
    for line in format_inspect(res):
        click.echo(line)
