"""``gesturedata evaluate``: Tables 1 and 2 of systems against real data."""

from __future__ import annotations

import csv
import json
from pathlib import Path

import click

from gesturedata.cli._common import (
    emit_json,
    force_option,
    json_default,
    json_option,
    nan_to_none,
    refuse_existing,
)
from gesturedata.errors import GestureDataError

__all__ = ["command"]


def _parse_systems(values: tuple[str, ...]) -> dict[str, Path]:
    out: dict[str, Path] = {}
    for v in values:
        name, sep, path = v.partition("=")
        if not sep or not name or not path:
            raise click.BadParameter(f"{v!r} is not NAME=DATASET", param_hint="--system")
        if name in out:
            raise click.BadParameter(f"system {name!r} given twice", param_hint="--system")
        out[name] = Path(path)
    return out


@click.command("evaluate")
@click.option(
    "--reference",
    required=True,
    help="Reference robot animations ('builtin', a folder of .qianim/.xar/.py, or a dataset).",
)
@click.option("--real", "real_path", required=True, type=click.Path(path_type=Path),
              help="Dataset of real (human, retargeted) motion.")  # fmt: skip
@click.option("--system", "system_specs", multiple=True, required=True,
              help="NAME=DATASET of a system to evaluate (repeatable).")  # fmt: skip
@click.option("-o", "--output", required=True, type=click.Path(path_type=Path),
              help="metrics.json to write (tables go beside it as CSV).")  # fmt: skip
@click.option(
    "--seed",
    type=click.IntRange(min=0),
    default=0,
    show_default=True,
    help="Seed of the FGD repeats.",
)
@click.option(
    "--repeats", type=click.IntRange(min=1), default=10, show_default=True, help="FGD repetitions."
)
@click.option(
    "--n-components",
    type=click.IntRange(min=1),
    default=16,
    show_default=True,
    help="Components of the GMM.",
)
@click.option(
    "--covariance-type",
    type=click.Choice(["full", "diag", "tied", "spherical"]),
    default="full",
    show_default=True,
)
@click.option("--reference-stride", type=click.IntRange(min=1), default=1, show_default=True,
              help="Stride of the reference units (1: every window).")  # fmt: skip
@force_option
@json_option
def command(
    reference: str,
    real_path: Path,
    system_specs: tuple[str, ...],
    output: Path,
    seed: int,
    repeats: int,
    n_components: int,
    covariance_type: str,
    reference_stride: int,
    force: bool,
    as_json: bool,
) -> None:
    """Jerk, path length (Table 1) and FGD (Table 2) of each system against the real data."""
    from gesturedata._files import atomic_file
    from gesturedata.dataset import read_dataset
    from gesturedata.report.evaluate import evaluate_systems, load_reference_units
    from gesturedata.report.render import table1_rows, table2_rows

    specs = _parse_systems(system_specs)
    refuse_existing(
        [output, *(output.with_name(f"{output.stem}_{t}.csv") for t in ("table1", "table2"))],
        force,
    )
    real = read_dataset(real_path)
    systems = {name: read_dataset(p) for name, p in specs.items()}
    ref_spec = reference
    if reference != "builtin" and not Path(reference).exists():
        raise GestureDataError(
            f"--reference {reference!r} does not exist; pass 'builtin', a folder of animations "
            "or a dataset folder",
            path=reference,
        )
    ref_units, ref_desc = load_reference_units(
        ref_spec,
        rate_hz=real.units.rate_hz,
        unit_length=real.units.unit_length,
        joints=real.units.joints,
        stride=reference_stride,
        seed=seed,
    )
    result = evaluate_systems(
        real,
        systems,
        ref_units,
        n_components=n_components,
        covariance_type=covariance_type,
        repeats=repeats,
        seed=seed,
        reference_description=ref_desc,
    )
    doc = result.to_dict()
    shaped = {"systems": {n: {"status": "ok", **s} for n, s in doc["systems"].items()}}
    with atomic_file(output) as tmp:
        text = json.dumps(nan_to_none(doc), indent=2, default=json_default, allow_nan=False)
        tmp.write_text(text + "\n", encoding="utf-8")
    tables = {}
    for name, fn in (("table1", table1_rows), ("table2", table2_rows)):
        header, rows = fn(shaped)
        path = output.with_name(f"{output.stem}_{name}.csv")
        with atomic_file(path) as tmp, tmp.open("w", newline="", encoding="utf-8") as fh:
            w = csv.writer(fh)
            w.writerow(header)
            w.writerows(rows)
        tables[name] = (header, rows)
    if as_json:
        emit_json(doc)
        return
    for title, (header, rows) in (
        ("Table 1 — motion measures (torso frame)", tables["table1"]),
        ("Table 2 — FGD against the real data (E ± σ)", tables["table2"]),
    ):
        click.echo(title)
        widths = [max(len(str(x)) for x in col) for col in zip(header, *rows, strict=True)]
        for row in (header, *rows):
            click.echo("  ".join(str(c).ljust(w) for c, w in zip(row, widths, strict=True)))
        click.echo("")
    for name, s in doc["systems"].items():
        if s.get("status") == "failed":
            click.echo(f"system {name} failed: {s['error']}", err=True)
    click.echo(f"written: {output} and {output.stem}_table1.csv, {output.stem}_table2.csv")
