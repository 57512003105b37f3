"""``gesturedata generate``: sample motion from a trained model into a dataset folder."""

from __future__ import annotations

from pathlib import Path

import click

from gesturedata.cli._common import (
    emit_json,
    force_option,
    json_option,
    output_option,
    refuse_existing,
    seed_option,
)


@click.command("generate")
@click.argument("model", type=click.Path(path_type=Path))
@click.option(
    "--seconds",
    "-s",
    type=click.FloatRange(min=0, min_open=True),
    required=True,
    help="Seconds of motion to generate (rounded up to whole units).",
)
@output_option("Dataset folder to write.")
@seed_option("Random seed.")
@force_option
@json_option
def command(model: Path, seconds: float, out: Path, seed: int, force: bool, as_json: bool) -> None:
    """Generate SECONDS of motion from MODEL: units played one after another at the dataset rate
    within the robot's joint limits, written as a dataset folder."""
    import json

    from gesturedata.generators.train import generate

    refuse_existing(out, force)
    path = generate(model, seconds=seconds, out=out, seed=seed, force=force)
    manifest = json.loads((path / "manifest.json").read_text(encoding="utf-8"))
    if as_json:
        emit_json({"dataset": str(path), "manifest": manifest})
        return
    click.echo(f"wrote {path} ({seconds:g} s from {model}, seed {seed})")
