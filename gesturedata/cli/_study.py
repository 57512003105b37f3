"""``gesturedata study collect``: the study pages' rating CSVs -> ratings per system, checked
against the hidden manifest, in the long form ``gesturedata stats`` reads (docs/stimuli.md)."""

from __future__ import annotations

from pathlib import Path

import click

from gesturedata.cli._common import (
    emit_json,
    force_option,
    json_option,
    output_option,
    refuse_existing,
)

__all__ = ["command"]


@click.group("study")
def command() -> None:
    """Study steps after the pages (see `gesturedata stimuli`)."""


@command.command("collect")
@click.argument("csv_files", nargs=-1, required=True, type=click.Path(path_type=Path))
@click.option("--manifest", "-m", required=True, type=click.Path(path_type=Path),
              help="The study's manifest.json (or the study folder).")  # fmt: skip
@output_option("Ratings CSV to write (participant, system, item, rating, ...).")
@force_option
@json_option
def collect(
    csv_files: tuple[Path, ...], manifest: Path, out: Path, force: bool, as_json: bool
) -> None:
    """Map the pages' neutral clip names to systems; refuse ratings of another study/version."""
    from gesturedata.stimuli import collect_ratings

    refuse_existing(out, force)
    result = collect_ratings(list(csv_files), manifest, out)
    if as_json:
        emit_json(result.to_dict())
        return
    per = ", ".join(f"version {v}: {n}" for v, n in result.participants.items())
    click.echo(
        f"{result.data.height} ratings of {sum(result.participants.values())} participants "
        f"({per}) -> {out}; next: gesturedata stats {out}"
    )
