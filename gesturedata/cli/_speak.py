"""``gesturedata speak``: text (with style tags) in, synchronised gestures as a trajectory out."""

from __future__ import annotations

from pathlib import Path

import click

from gesturedata.cli._common import (
    choice_option,
    emit_json,
    force_option,
    json_option,
    output_option,
    rate_option,
    refuse_existing,
    seed_option,
)
from gesturedata.speech.pos import TAGGERS

__all__ = ["command"]


@click.command("speak")
@click.argument("text", required=False)
@click.option(
    "--text-file",
    type=click.Path(exists=True, dir_okay=False, path_type=Path),
    help="Read the text from this UTF-8 file instead of the TEXT argument.",
)
@click.option(
    "--textgrid",
    type=click.Path(exists=True, dir_okay=False, path_type=Path),
    help="Praat TextGrid with a 'words' tier (default: timings estimated from syllables).",
)
@click.option(
    "--expressivity",
    type=click.FloatRange(0.0, 1.0),
    default=0.5,
    show_default=True,
    help="x in [0, 1].",
)
@rate_option(help="Frame rate, Hz.")
@click.option(
    "--syllables-per-s",
    type=click.FloatRange(min=0, min_open=True, max=20.0),
    default=4.5,
    show_default=True,
    help="Speaking rate, syllables per second.",
)
@click.option(
    "--sample",
    is_flag=True,
    help="Draw gesture types with eq. 2's probabilities (seeded) instead of the most likely.",
)
@seed_option(
    "Seed of every random choice (the gesture types drawn with --sample, the motion's "
    "variation); the same seed gives the same file."
)
@choice_option(
    "--tagger",
    choices=TAGGERS,
    default="builtin",
    help="Part-of-speech tagger: the built-in one, or spaCy (the optional extra "
    "gesturedata[spacy]; used only when chosen here).",
)
@output_option(
    "Trajectory parquet file to write.",
    dest="output",
    path_type=click.Path(dir_okay=False, path_type=Path),
)
@force_option
@json_option
def command(
    text: str | None,
    text_file: Path | None,
    textgrid: Path | None,
    expressivity: float,
    rate_hz: float,
    syllables_per_s: float,
    sample: bool,
    seed: int,
    tagger: str,
    output: Path,
    force: bool,
    as_json: bool,
) -> None:
    """Gestures for TEXT (or --text-file), synchronised with its words, written to -o."""
    from gesturedata.dataset.trajectory_io import write_trajectory
    from gesturedata.speech import SpeakOptions, speak

    if (text is None) == (text_file is None):
        raise click.UsageError("give the text either as an argument or with --text-file")
    refuse_existing(output, force)
    source = text_file.read_text(encoding="utf-8") if text_file is not None else str(text)
    options = SpeakOptions(
        syllables_per_s=syllables_per_s,
        tagger=tagger,
        selection="sample" if sample else "most_likely",
    )
    res = speak(
        source, options, textgrid=textgrid, expressivity=expressivity, rate_hz=rate_hz, seed=seed
    )
    write_trajectory(res.trajectory, output)
    doc = {"output": str(output), **res.summary()}
    if as_json:
        emit_json(doc)
        return
    for s in doc["spans"]:
        if s["type"] != "none":
            click.echo(
                f"{s['stroke_start_s']:6.2f} s  {s['type']:<10} {s['lexeme']:<15} "
                f"{' '.join(s['words'])}"
            )
    click.echo(
        f"wrote {output}: {doc['frames']} frames, {doc['duration_s']:.1f} s, "
        f"{len(doc['words'])} words ({doc['timing']})"
    )
