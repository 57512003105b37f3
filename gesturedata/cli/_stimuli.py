"""``gesturedata stimuli``: systems' robot motion -> stimulus videos, a counterbalanced plan,
rating pages and the hidden manifest (docs/stimuli.md)."""

from __future__ import annotations

from pathlib import Path

import click

from gesturedata.cli._common import (
    RATE_HZ,
    emit_json,
    force_option,
    json_option,
    output_option,
    progress_bar,
    quiet_option,
    refuse_existing,
    seed_option,
)

__all__ = ["command"]


def _parse_system(text: str) -> tuple[str, Path]:
    name, sep, path = text.partition("=")
    if not sep or not name.strip() or not path.strip():
        raise click.BadParameter(
            f"expected NAME=PATH (a dataset folder or trajectory .parquet), got {text!r}",
            param_hint="--system",
        )
    return name.strip(), Path(path.strip())


def _parse_size(text: str) -> tuple[int, int]:
    w, _sep, h = text.lower().partition("x")
    try:
        return int(w), int(h)
    except ValueError:
        raise click.BadParameter(
            f"expected WIDTHxHEIGHT, got {text!r}", param_hint="--size"
        ) from None


@click.command("stimuli")
@click.option(
    "--system",
    "systems",
    multiple=True,
    required=True,
    metavar="NAME=PATH",
    help="A system: its name (hidden from participants) and a dataset folder, generated "
    "dataset or trajectory .parquet (repeatable, in display order).",
)
@output_option("Study folder to write (manifest.json + study/).")
@click.option("--name", default="study", show_default=True, help="Study name (start of its id).")
@click.option("--clips", "n_clips", type=click.IntRange(1, 1000), default=1, show_default=True,
              help="Clips (time windows) per system.")  # fmt: skip
@click.option("--clip-seconds", type=click.FloatRange(0.1, 3600.0), default=60.0,
              show_default=True, help="Seconds per clip.")  # fmt: skip
@click.option("--start", "start_s", type=click.FloatRange(0.0, None), default=0.0,
              show_default=True, help="Start of the first window, seconds.")  # fmt: skip
@click.option("--layout", type=click.Choice(["single", "pair"]), default="single",
              show_default=True,
              help="single: one system per clip; pair: two side by side "
              "(Robot A / Robot B).")  # fmt: skip
@click.option("--questionnaire", type=click.Path(path_type=Path), default=None,
              help="Questionnaire TOML (scale, items); default Zabala et al.'s six "
              "items, 1-5.")  # fmt: skip
@click.option("--fps", type=RATE_HZ, default=30.0, show_default=True, help="Video frame rate.")
@click.option("--size", default="480x360", show_default=True,
              help="Panel size WIDTHxHEIGHT (a pair clip is twice as wide).")  # fmt: skip
@click.option("--caption", default="", help="Text along the bottom of every clip.")
@click.option("--no-webm", is_flag=True, help="MP4 only (the pages then need a browser "
              "that plays MPEG-4 part 2).")  # fmt: skip
@seed_option("Seed of the clip names.")
@click.option("-j", "--jobs", type=click.IntRange(1, 64), default=1, show_default=True,
              help="Clips rendered at once, in worker processes.")  # fmt: skip
@force_option
@quiet_option
@json_option
def command(
    systems: tuple[str, ...],
    out: Path,
    name: str,
    n_clips: int,
    clip_seconds: float,
    start_s: float,
    layout: str,
    questionnaire: Path | None,
    fps: float,
    size: str,
    caption: str,
    no_webm: bool,
    seed: int,
    jobs: int,
    force: bool,
    quiet: bool,
    as_json: bool,
) -> None:
    """Render the systems' robot motion to study clips, with plan, pages and manifest."""
    import sys

    from gesturedata.stimuli import (
        DEFAULT_QUESTIONNAIRE,
        RenderOptions,
        StudyConfig,
        build_study,
        read_questionnaire_toml,
    )

    width, height = _parse_size(size)
    refuse_existing(out, force)
    config = StudyConfig(
        systems=tuple(_parse_system(s) for s in systems),
        out=out,
        name=name,
        n_clips=n_clips,
        clip_s=clip_seconds,
        start_s=start_s,
        layout=layout,
        questionnaire=DEFAULT_QUESTIONNAIRE
        if questionnaire is None
        else read_questionnaire_toml(questionnaire),
        render=RenderOptions(width, height, fps, caption, web=not no_webm),
        seed=seed,
        force=force,
        jobs=jobs,
    )
    bar = progress_bar(desc="frames", unit="frame", disable=quiet or not sys.stderr.isatty())
    try:

        def on_frame(done: int, total: int) -> None:
            bar.total = total
            bar.n = done
            if done % 30 == 0 or done == total:
                bar.refresh()

        result = build_study(config, on_frame=on_frame)
    finally:
        bar.close()
    if as_json:
        emit_json(result.to_dict())
        return
    click.echo(
        f"study {result.study}: {len(result.clips)} files, {len(result.pages)} pages in "
        f"{result.out / 'study'}; key in {result.manifest} (keep it from participants); "
        f"{result.frames} frames rendered in {result.render_s:.1f} s"
    )
