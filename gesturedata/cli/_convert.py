"""``gesturedata convert``: recordings -> a unit-of-movement dataset folder."""

from __future__ import annotations

import sys
from collections import Counter
from collections.abc import Callable
from pathlib import Path
from typing import TYPE_CHECKING, Any

import click

from gesturedata.cli._common import (
    choice_option,
    count_option,
    emit_json,
    executor_options_for,
    fps_option,
    json_option,
    output_option,
    progress_bar,
    quiet_option,
    rate_option,
    robot_option,
)
from gesturedata.cli._reader_options import reader_options
from gesturedata.cli._velocity_options import retarget_params, velocity_options
from gesturedata.errors import DatasetError

if TYPE_CHECKING:
    from gesturedata.dataset.file_report import FileReport
    from gesturedata.ingest import ReadOptions


def read_list(path: Path) -> list[Path]:
    """The paths of a corpus list: one a line; blank lines and ``#`` comments ignored; a
    relative path is relative to the list's folder."""
    try:
        text = path.read_text(encoding="utf-8")
    except (OSError, UnicodeDecodeError) as err:
        raise DatasetError(f"cannot read the list {path}: {err}", path=path) from err
    out: list[Path] = []
    for line in text.splitlines():
        entry = line.split("#", 1)[0].strip() if not line.lstrip().startswith("#") else ""
        if entry:
            p = Path(entry).expanduser()
            out.append(p if p.is_absolute() else path.parent / p)
    if not out:
        raise DatasetError(f"the list {path} names no paths (one path a line)", path=path)
    return out


@click.command("convert")
@click.argument("paths", nargs=-1, required=False, type=click.Path(path_type=Path))
@output_option("Dataset folder to write.")
@click.option(
    "--from-list",
    "from_list",
    type=click.Path(path_type=Path, dir_okay=False),
    default=None,
    help="A file naming the recordings, one path a line (# comments; relative to the file), "
    "converted after PATHS.",
)
@click.option("--topic", default=None, help="Keypoint topic to read (default: found by type).")
@robot_option()
@rate_option(help="Dataset frame rate, Hz (also the sampling rate of Choregraphe .py exports).")
@count_option("--unit-length", minimum=1, default=4, help="Poses per unit of movement.")
@count_option(
    "--stride", minimum=1, default=4, help="Frames between the starts of consecutive units."
)
@fps_option()
@click.option("--mirror", is_flag=True, help="Swap left and right (the robot mirrors the person).")
@click.option(
    "--include-robot",
    is_flag=True,
    help="Keep robot /joint_states recordings among human keypoint recordings (default: left "
    "out with a note, so that a recorded robot is no speaker of a human dataset).",
)
@click.option(
    "--speaker",
    "speakers",
    multiple=True,
    help="Speaker label per PATH, in order (default: the recording name).",
)
@click.option(
    "--force", is_flag=True, help="Replace an existing dataset (also one written meanwhile)."
)
@click.option("--strict", is_flag=True, help="Stop at the first file that fails.")
@click.option(
    "--jobs",
    "-j",
    type=click.IntRange(min=1),
    default=None,
    help="Local worker processes (default: one per file, at most the CPU count); with "
    "--executor ray and no cluster named, the CPUs of its own new local Ray instance.",
)
@executor_options_for("a pool of worker processes, --jobs")
@choice_option(
    "--ship-inputs",
    choices=["auto", "always", "never"],
    default="auto",
    help="Send the recordings' bytes to the Ray nodes through the object store: auto for the "
    "files some node cannot see (probed once per node), always, or never (a shared file "
    "system at the same paths on every node).",
)
@click.option(
    "--skip-unreachable",
    is_flag=True,
    help="A recording a Ray node cannot read is listed as failed and the others converted "
    "(default: the run fails and nothing is written).",
)
@click.option(
    "--moving-only", is_flag=True, help="Keep only moving stretches (needs gesture segmentation)."
)
@click.option(
    "--speech",
    type=click.Path(path_type=Path),
    default=None,
    help="Speech sidecar (.wav, .envelope.csv, .TextGrid) of the one recording converted, or a "
    "folder of sidecars named like the recordings (default: found beside each recording).",
)
@velocity_options
@reader_options
@click.option("--verbose", "-v", is_flag=True, help="Print every warning (and tracebacks).")
@quiet_option
@json_option
def command(
    paths: tuple[Path, ...], out: Path, from_list: Path | None, topic: str | None, robot: str,
    rate_hz: float, unit_length: int, stride: int, fps: float | None, mirror: bool,
    include_robot: bool, speakers: tuple[str, ...], force: bool, strict: bool, jobs: int | None,
    executor: str, ray_address: str | None, ship_inputs: str, skip_unreachable: bool,
    moving_only: bool, speech: Path | None, velocity: str, reach_sweeps: int,
    read_options: ReadOptions, verbose: bool, quiet: bool, as_json: bool,
) -> None:  # fmt: skip
    """Convert recordings (MCAP, ROS 1 bags, rosbag2 folders, OpenPose JSON folders, MediaPipe
    CSV, robot /joint_states recordings, Choregraphe animations, BVH files or folders of them)
    into one dataset folder of units of movement, one task per file (locally, or on Ray with
    --executor ray). Warnings are summarised per file and in a table at the end (all of them in
    the manifest and with -v). Robot /joint_states recordings among human keypoint recordings
    are left out with a note unless --include-robot. Exit code 1 when any file failed (the
    others are converted)."""
    from gesturedata.dataset.conversion import convert
    from gesturedata.dataset.convert_options import ConvertOptions, RunOptions
    from gesturedata.executors import get_executor
    from gesturedata.retarget import RetargetParams

    inputs = list(paths) + (read_list(from_list) if from_list is not None else [])
    if not inputs:
        raise click.UsageError("give recordings as PATHS or with --from-list FILE")
    options = ConvertOptions(
        topic=topic, robot=robot, rate_hz=rate_hz, unit_length=unit_length, stride=stride,
        fps=fps, mirror=mirror, moving_only=moving_only, include_robot=include_robot,
        speech=speech,
        read=read_options,
        retarget=RetargetParams.from_overrides(retarget_params(velocity, reach_sweeps)),
    )  # fmt: skip
    bar = progress_bar(
        total=len(inputs), desc="convert", unit="file",
        disable=quiet or as_json or not sys.stderr.isatty(),
    )  # fmt: skip
    tick, report = _callbacks(bar, verbose, as_json)
    run = RunOptions(
        strict=strict, ship_inputs=ship_inputs, skip_unreachable=skip_unreachable,
        progress=tick, on_file=report, hints="cli",
    )  # fmt: skip
    ex = None  # local: convert sizes its own pool from --jobs and the number of files
    if executor != "local" or ray_address is not None:
        ex = get_executor(executor, workers=jobs, address=ray_address)
    try:
        summary = convert(
            inputs, out, options, speakers=list(speakers) if speakers else None, force=force,
            jobs=jobs, executor=ex, run=run,
        )  # fmt: skip
    finally:
        bar.close()
        if ex is not None:
            ex.close()
    _print_outcome(summary, verbose, as_json)
    if summary.failures:
        sys.exit(1)


def _callbacks(
    bar: Any, verbose: bool, as_json: bool
) -> tuple[Callable[[int, int, str], None], Callable[[FileReport], None]]:
    """``convert``'s progress callback (the bar, named after the file just done) and per-file
    report (its warnings counted by kind on stderr; every one with ``-v``; none with ``--json``)."""

    def tick(done: int, total: int, path: str) -> None:
        bar.set_postfix_str(Path(path).name, refresh=False)
        bar.update(1)

    def report(rep: FileReport) -> None:
        if as_json:
            return
        if rep.warnings:
            counts = ", ".join(f"{n} {k}" for k, n in rep.warning_counts().items())
            n = len(rep.warnings)
            bar.write(f"{rep.path}: {n} warning{'s' * (n != 1)} ({counts})", file=sys.stderr)
        if verbose:
            for kind, message in rep.warnings:
                bar.write(f"  {kind}: {message}", file=sys.stderr)

    return tick, report


def _print_outcome(summary: Any, verbose: bool, as_json: bool) -> None:
    """The summary (JSON, or the text table), then what was skipped and what failed (stderr)."""
    if as_json:
        emit_json(summary.to_dict())
    else:
        _print_summary(summary)
    for path, reason in summary.skipped:
        click.echo(f"skipped: {path}: {reason}", err=True)
    for path, reason in summary.failures:
        click.echo(f"failed: {path}: {reason}", err=True)
    if verbose:
        for path, tb in summary.tracebacks:
            click.echo(f"traceback of {path}:\n{tb}", err=True)


def _print_summary(summary: Any) -> None:
    from gesturedata.dataset.conversion import warning_kind

    click.echo(f"wrote {summary.out}")
    click.echo(
        f"  files {summary.files}, frames {summary.frames}, segments {summary.segments}, "
        f"units {summary.units}"
    )
    click.echo(
        f"  dropped frames {summary.dropped_frames} (pipeline), "
        f"{summary.dropped_tail_frames} (segment tails shorter than a unit)"
    )
    clipped = {j: n for j, n in summary.clipped_frames.items() if n}
    click.echo(
        "  clipped frames: "
        + (", ".join(f"{j} {n}" for j, n in clipped.items()) if clipped else "none")
    )
    if summary.warnings:
        kinds = [(w["path"], warning_kind(w["kind"], w["message"])) for w in summary.warnings]
        total = Counter(k for _, k in kinds)
        files = Counter(k for _, k in set(kinds))
        width = max(5, *(len(k) for k in total))
        click.echo(
            f"  warnings: {len(summary.warnings)} (all of them in manifest.json; -v prints them)"
        )
        click.echo(f"    {'kind':<{width}}  {'files':>5}  {'count':>5}")
        for kind, n in total.most_common():
            click.echo(f"    {kind:<{width}}  {files[kind]:>5}  {n:>5}")
