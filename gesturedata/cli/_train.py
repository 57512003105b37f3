"""``gesturedata train``: fit a registered generator on a dataset folder."""

from __future__ import annotations

import sys
from pathlib import Path
from typing import Any

import click

from gesturedata.cli._common import (
    emit_json,
    force_option,
    json_option,
    output_option,
    progress_bar,
    quiet_option,
    refuse_existing,
    seed_option,
)


@click.command("train")
@click.argument("dataset", type=click.Path(path_type=Path))
@click.option(
    "--generator",
    "-g",
    "generator",
    required=True,
    help="Generator name (see `gesturedata generators`).",
)
@output_option("Model folder to write.")
@seed_option("Random seed.")
@click.option(
    "--set",
    "assignments",
    multiple=True,
    metavar="KEY=VALUE",
    help="Generator parameter (repeatable), e.g. --set epochs=50.",
)
@force_option
@quiet_option
@json_option
def command(
    dataset: Path,
    generator: str,
    out: Path,
    seed: int,
    assignments: tuple[str, ...],
    force: bool,
    quiet: bool,
    as_json: bool,
) -> None:
    """Train generator NAME on DATASET and write the model folder (model.json, the generator's
    files, loss.png for generators that log per-epoch curves)."""
    from gesturedata.generators.base import parse_assignments
    from gesturedata.generators.train import read_model, train

    refuse_existing(out, force)
    params = parse_assignments(assignments)
    bar: Any = None

    def on_progress(done: int, total: int) -> None:
        nonlocal bar
        if bar is None:
            bar = progress_bar(
                total=total,
                desc=f"train {generator}",
                unit="epoch",
                disable=quiet or not sys.stderr.isatty(),
            )
        bar.update(done - bar.n)

    try:
        path = train(
            dataset, generator, out, seed=seed, params=params, force=force, progress=on_progress
        )
    finally:
        if bar is not None:
            bar.close()
    doc = read_model(path)
    if as_json:
        emit_json({"model": str(path), **doc})
        return
    extra = " and loss.png" if (path / "loss.png").exists() else ""
    click.echo(f"wrote {path} ({generator}, seed {seed}, {doc['dataset']['n_units']} units){extra}")
