"""``gesturedata audit``: a rerun .rrd recording of a recording or a dataset folder."""

from __future__ import annotations

from pathlib import Path
from typing import TYPE_CHECKING

import click

from gesturedata.cli._common import (
    emit_json,
    force_option,
    fps_option,
    json_option,
    output_option,
    refuse_existing,
    robot_option,
)
from gesturedata.cli._reader_options import reader_options

if TYPE_CHECKING:
    from gesturedata.ingest import ReadOptions


@click.command("audit")
@click.argument("source", type=click.Path(path_type=Path))
@output_option(".rrd file to write.")
@robot_option(default=None, help="Robot model (default: the dataset's robot, else pepper).")
@click.option("--topic", default=None, help="Recording: keypoint topic to read.")
@fps_option(help="Recording: frame rate of files without timestamps, Hz.")
@force_option
@reader_options
@json_option
def command(
    source: Path,
    out: Path,
    robot: str | None,
    topic: str | None,
    fps: float | None,
    force: bool,
    read_options: ReadOptions,
    as_json: bool,
) -> None:
    """Write a rerun recording of SOURCE (a recording or a dataset folder): the human and robot
    skeletons side by side and the joint curves with limits. Open it with `rerun FILE.rrd`."""
    from gesturedata.audit import write_audit

    refuse_existing(out, force)
    path = write_audit(
        source,
        out,
        robot=robot,
        topic=topic,
        fps=fps,
        read_options=read_options,
    )
    if as_json:
        emit_json({"out": str(path), "bytes": path.stat().st_size})
    else:
        click.echo(f"wrote {path}; open it with: rerun {path}")
