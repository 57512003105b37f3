"""``gesturedata report``: the whole pipeline into a report."""

from __future__ import annotations

import sys
import time
from collections.abc import Callable
from pathlib import Path

import click

from gesturedata.cli._common import (
    emit_json,
    executor_options_for,
    json_option,
    map_function,
    output_option,
    progress_bar,
    quiet_option,
)

__all__ = ["bar_factory", "command", "wants_progress"]


def wants_progress(quiet: bool) -> bool:
    """Progress inside the report's stages: on a terminal (stderr), unless ``quiet``."""
    return not quiet and sys.stderr.isatty()


def bar_factory(quiet: bool) -> Callable[[str, int], Callable[[int, int], None] | None]:
    """Progress bars on stderr (tqdm), none when ``quiet`` or stderr is not a terminal."""

    def make(desc: str, total: int) -> Callable[[int, int], None] | None:
        if not wants_progress(quiet):
            return None
        bar = progress_bar(desc=desc, total=total or None)

        def update(done: int, total_now: int) -> None:
            if total_now and bar.total != total_now:
                bar.total = total_now
            bar.n = done
            bar.refresh()
            if total_now and done >= total_now:
                bar.close()

        return update

    return make


@click.command("report")
@click.option(
    "--config",
    "config_path",
    type=click.Path(path_type=Path),
    default=Path("reports/report.toml"),
    show_default=True,
    help="Report configuration (TOML).",
)
@output_option("Output folder.", dest="output", default=Path("reports"))
@click.option("--no-audits", is_flag=True, help="Skip the rerun audits.")
@executor_options_for("several folds at once in worker processes")
@json_option
@quiet_option
def command(
    config_path: Path,
    output: Path,
    no_audits: bool,
    executor: str,
    ray_address: str | None,
    as_json: bool,
    quiet: bool,
) -> None:
    """Recordings → dataset → generators → evaluation → report.html."""
    from gesturedata.report import load_config, run_report

    config = load_config(config_path)

    def say(msg: str) -> None:
        if not quiet:
            click.echo(msg, err=True)

    map_fn, ex = map_function(executor, ray_address)
    t0 = time.perf_counter()
    try:
        result = run_report(
            config,
            output,
            say=say,
            audits=not no_audits,
            # None off a terminal (or with --quiet / --json): no bars, and folds running in
            # worker processes print no progress lines either
            progress=bar_factory(False) if wants_progress(quiet or as_json) else None,
            map_fn=map_fn,
        )
    finally:
        if ex is not None:
            ex.close()
    doc = result.document
    if as_json:
        failed_names = [n for n, s in doc["systems"].items() if s.get("status") != "ok"]
        emit_json(
            {
                "html": str(result.html),
                "markdown": str(result.markdown),
                "metrics": str(result.metrics),
                "timings_s": doc["timings_s"],
                "sanity": {k: v.get("passed") for k, v in doc["sanity"].items()},
                "protocol": {
                    "split": doc["protocol"]["split"]["method"],
                    "matched_n": doc["protocol"]["matched_n"],
                },
                "failed": failed_names,
            }
        )
        return
    failed = {n: s["error"] for n, s in doc["systems"].items() if s.get("status") != "ok"}
    for name, err in failed.items():
        click.echo(f"warning: system {name} failed: {err}", err=True)
    total = time.perf_counter() - t0  # folds run at once: their stage times overlap
    click.echo(f"report written in {total:.1f} s: {result.html.resolve()}")
    sys.stdout.flush()
