"""``gesturedata export``: a dataset folder -> NumPy .npz, CSV or the LeRobot v3 layout."""

from __future__ import annotations

from pathlib import Path

import click

from gesturedata.cli._common import emit_json, force_option, json_option, refuse_existing


@click.command("export")
@click.argument("dataset", type=click.Path(path_type=Path))
@click.option(
    "--to",
    "fmt",
    required=True,
    type=click.Choice(["npz", "csv", "lerobot"]),
    help="npz: units array for training code; csv: one row per frame; lerobot: the "
    "LeRobot v3 dataset layout (a folder).",
)
@click.option(
    "--output",
    "-o",
    "out",
    required=True,
    type=click.Path(path_type=Path),
    help="File (npz, csv) or folder (lerobot) to write.",
)
@click.option("--keypoints", is_flag=True, help="csv: also write the human keypoint columns.")
@force_option
@json_option
def command(
    dataset: Path, fmt: str, out: Path, keypoints: bool, force: bool, as_json: bool
) -> None:
    """Export DATASET (written by `gesturedata convert` or `generate`)."""
    from gesturedata.dataset.export import export_csv, export_npz
    from gesturedata.dataset.folder import read_dataset
    from gesturedata.dataset.lerobot import export_lerobot

    refuse_existing(out, force)
    ds = read_dataset(dataset)
    if fmt == "npz":
        path = export_npz(ds, out)
    elif fmt == "csv":
        path = export_csv(ds, out, keypoints=keypoints)
    else:
        path = export_lerobot(ds, out, force=force)
    doc = {
        "format": fmt,
        "out": str(path),
        "units": ds.units.n_units,
        "frames": ds.frames.height,
        "recordings": len(ds.recording_names()),
    }
    if as_json:
        emit_json(doc)
    else:
        click.echo(f"wrote {path} ({fmt}: {doc['units']} units, {doc['frames']} frames)")
