"""``gesturedata evaluate``: systems against the held-out part of the real data (Tables 1, 2,
the sanity battery, pairwise comparisons, memorisation)."""

from __future__ import annotations

import csv
import json
from collections.abc import Iterable
from dataclasses import dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING, Any

import click

from gesturedata.cli._common import (
    choice_option,
    count_option,
    emit_json,
    executor_options_for,
    force_option,
    json_default,
    json_option,
    map_function,
    nan_to_none,
    output_option,
    quiet_option,
    refuse_existing,
    round_for_json,
    seed_option,
)
from gesturedata.errors import GestureDataError

if TYPE_CHECKING:
    from gesturedata.evaluation.document import MetricsDocument
    from gesturedata.evaluation.motion_scores import SystemMotion
    from gesturedata.evaluation.split import Split

__all__ = ["command"]


#: Stands for a fold's held-out speaker(s) in a --system or --write-train-part path.
FOLD_KEY = "{test_speaker}"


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
@click.option(
    "--real",
    "real_path",
    required=True,
    type=click.Path(path_type=Path),
    help="Dataset of real (human, retargeted) motion; split into train and test (with --split "
    "none: all of it is the test part).",
)
@click.option(
    "--system",
    "system_specs",
    multiple=True,
    required=True,
    help="NAME=DATASET of a system to evaluate (repeatable). Generators should have "
    "been trained on the train part (--write-train-part); with folds, a path with "
    "{test_speaker} names each fold's dataset (one without it is used in every fold).",
)
@output_option("metrics.json to write (tables go beside it as CSV).", dest="output")
@choice_option(
    "--split",
    "split_method",
    choices=["auto", "leave-one-speaker-out", "by-speaker", "by-time", "none"],
    default="auto",
    help="Held-out split: leave-one-speaker-out (one fold per speaker; what auto does with >= 3 "
    "speakers), by-speaker (one split), by-time, or none (all of --real is the test part, for "
    "systems trained elsewhere: no human row, no memorisation check). With folds, put "
    "{test_speaker} in a --system or --write-train-part path to name each fold's own dataset.",
)
@click.option(
    "--split-fraction",
    type=click.FloatRange(0, 1, min_open=True, max_open=True),
    default=0.3,
    show_default=True,
    help="Test fraction of the split.",
)
@click.option(
    "--test-speaker",
    "test_speakers",
    multiple=True,
    help="By-speaker: a speaker to hold out (repeatable; default: drawn by --seed).",
)
@click.option(
    "--write-train-part",
    type=click.Path(path_type=Path),
    default=None,
    help="Also write the train part as a dataset folder (to train generators on); with folds "
    "the path must hold {test_speaker}.",
)
@choice_option(
    "--transition",
    choices=["minjerk", "none"],
    default="minjerk",
    help="Playback between units of unit-based systems.",
)
@click.option(
    "--space",
    "spaces",
    multiple=True,
    help="Feature space (repeatable; default kinematic, posvel, gmm_posterior, autoencoder).",
)
@click.option(
    "--default-space",
    default="kinematic",
    show_default=True,
    help="Space of systems.NAME.fgd and the pairwise table.",
)
@click.option(
    "--sanity/--no-sanity",
    default=True,
    show_default=True,
    help="Run the sanity battery of every feature space.",
)
@seed_option("Seed of the fit seeds, bootstrap draws, matched samples and split.")
@count_option(
    "--repeats", minimum=1, default=3, help="Fit seeds per feature space (shared by all systems)."
)
@count_option(
    "--bootstrap", minimum=10, default=200, help="Paired bootstrap draws over test items."
)
@count_option(
    "--n-components", minimum=2, default=16, help="Components of the GMM-posterior space."
)
@choice_option(
    "--covariance-type",
    choices=["full", "diag", "tied", "spherical"],
    default="full",
    help="Covariance of the GMM-posterior space's mixture components.",
)
@executor_options_for("in this process")
@force_option
@json_option
@quiet_option
def command(
    reference: str, real_path: Path, system_specs: tuple[str, ...], output: Path,
    split_method: str, split_fraction: float, test_speakers: tuple[str, ...],
    write_train_part: Path | None, transition: str, spaces: tuple[str, ...], default_space: str,
    sanity: bool, seed: int, repeats: int, bootstrap: int, n_components: int,
    covariance_type: str, executor: str, ray_address: str | None, force: bool, as_json: bool,
    quiet: bool,
) -> None:  # fmt: skip
    """Score each system against the held-out human test part (Tables 1 and 2, the sanity
    battery with --sanity, the pairwise table and the memorisation check). A warning says when a
    generated system was trained on recordings of the test part (the manifests' hashes)."""
    from gesturedata.cli._common import progress
    from gesturedata.dataset import read_dataset
    from gesturedata.evaluation import (
        FoldEvaluation,
        FoldEvaluator,
        SplitSpec,
        evaluate_cross_validated,
        load_reference_trajectories,
        make_folds,
    )
    from gesturedata.evaluation.spaces import DEFAULT_SPACES
    from gesturedata.evaluation.synchrony_scores import add_synchrony
    from gesturedata.report.config import FgdConfig

    specs = _parse_systems(system_specs)
    refuse_existing(_outputs(output), force)
    _check_options(specs, reference, split_method, write_train_part)
    real = read_dataset(real_path)
    folds = make_folds(real, SplitSpec(split_method, split_fraction, tuple(test_speakers), seed))
    if "fallback" in folds[0].description and not as_json:
        click.echo(f"split: {folds[0].description['fallback']}", err=True)
    if len(folds) > 1 and write_train_part is not None and FOLD_KEY not in str(write_train_part):
        raise click.BadParameter(
            f"{len(folds)} folds have {len(folds)} train parts; put {FOLD_KEY} in the path "
            f"(e.g. parts/{FOLD_KEY}) so that each fold's is written",
            param_hint="--write-train-part",
        )
    ref, ref_desc = load_reference_trajectories(
        reference, rate_hz=real.units.rate_hz, joints=real.units.joints, seed=seed
    )
    fgd = FgdConfig(
        n_components=n_components, covariance_type=covariance_type, repeats=repeats, seed=seed,
        spaces=tuple(spaces) or DEFAULT_SPACES, default_space=default_space, bootstrap=bootstrap,
    )  # fmt: skip
    protocol = fgd.protocol(transition, sanity=sanity)

    def bar(items: Iterable[Any], desc: str, total: int) -> Iterable[Any]:
        return progress(items, desc=desc, total=total, quiet=quiet or as_json)

    if len(folds) > 1:
        _warn_one_dataset_for_all_folds(specs, len(folds))
    runs = _FoldRuns(real, specs, write_train_part, transition)
    evaluator = FoldEvaluator(ref, protocol, ref_desc)
    map_fn, ex = map_function(executor, ray_address)

    def run_fold(split: Split) -> FoldEvaluation:
        return evaluator(split, runs.systems(split), map_fn=map_fn, progress=bar)

    try:
        doc = evaluate_cross_validated(folds, run_fold, protocol).document
    finally:
        if ex is not None:
            ex.close()
    own = {n: read_dataset(p) for n, p in specs.items() if FOLD_KEY not in str(p)}
    add_synchrony(doc["systems"], real, own, seed=int(protocol.seed))
    if runs.overlaps:
        doc["warnings"] = runs.overlaps
    tables = _write_outputs(doc, output)
    if as_json:
        emit_json(nan_to_none(doc))
        return
    _print_summary(doc, tables, output, default_space)


_TABLES = ("table1", "table2", "sanity", "pairwise", "memorisation")


def _outputs(output: Path) -> list[Path]:
    """metrics.json and the tables beside it."""
    return [output, *(output.with_name(f"{output.stem}_{t}.csv") for t in _TABLES)]


def _check_options(
    specs: dict[str, Path], reference: str, split_method: str, write_train_part: Path | None
) -> None:
    """The options that contradict each other or name nothing."""
    if "human" in specs:
        raise click.BadParameter(
            "'human' names the real data's train part; give the system another name",
            param_hint="--system",
        )
    if reference != "builtin" and not Path(reference).exists():
        raise GestureDataError(
            f"--reference {reference!r} does not exist; pass 'builtin', a folder of animations "
            "or a dataset folder",
            path=reference,
        )
    if split_method == "none" and write_train_part is not None:
        raise click.BadParameter(
            "--split none has no train part to write (all of --real is the test part)",
            param_hint="--write-train-part",
        )


def _warn_one_dataset_for_all_folds(specs: dict[str, Path], n_folds: int) -> None:
    """Warn about a generated system given as one dataset for every fold (its generator may
    have seen the held-out speaker)."""
    from gesturedata.dataset import read_dataset
    from gesturedata.evaluation.systems import is_played_dataset

    for name, path in specs.items():
        if FOLD_KEY not in str(path) and is_played_dataset(read_dataset(path)):
            click.echo(
                f"warning: system {name!r} is one generated dataset ({path}) for all "
                f"{n_folds} folds: if its generator was trained on these speakers, each "
                f"fold scores it against a speaker it saw; train one per fold (on "
                f"--write-train-part parts/{FOLD_KEY}) and pass {name}=.../{FOLD_KEY}",
                err=True,
            )


@dataclass(eq=False)
class _FoldRuns:
    """Every fold's systems: the human train part (none with split none) and each --system's
    dataset of that fold, writing the train part where asked; ``overlaps`` collects the
    warnings about systems trained on the test part (each printed once)."""

    real: Any
    specs: dict[str, Path]
    write_train_part: Path | None
    transition: str
    overlaps: list[str] = field(default_factory=list)

    def systems(self, split: Split) -> dict[str, SystemMotion]:
        from gesturedata.dataset import read_dataset
        from gesturedata.evaluation import (
            continuous_system,
            overlap_warning,
            system_from_dataset,
            write_part,
        )

        held = "+".join(split.description.get("test_speakers", [])) or "test"
        if self.write_train_part is not None:
            write_part(
                split,
                "train",
                Path(str(self.write_train_part).replace(FOLD_KEY, held)),
                unit_length=self.real.units.unit_length,
                stride=int(self.real.manifest.get("stride", self.real.units.unit_length)),
            )
        systems: dict[str, SystemMotion] = {}
        if split.train_units.n_units:  # split none: no train part, no human row
            systems["human"] = continuous_system("human", "human train part", split.train,
                                                 split.train_units)  # fmt: skip
        for name, path in self.specs.items():
            data = read_dataset(Path(str(path).replace(FOLD_KEY, held)))
            why = overlap_warning(name, data.manifest, split)
            if why is not None and why not in self.overlaps:
                self.overlaps.append(why)
                click.echo(f"warning: {why}", err=True)
            systems[name] = system_from_dataset(name, name, data, transition=self.transition)
        return systems


def _write_outputs(
    doc: MetricsDocument, output: Path
) -> dict[str, tuple[list[str], list[list[str]]]]:
    """metrics.json and the tables as CSV beside it; returns the tables written."""
    from gesturedata.report.render import (
        memorisation_rows,
        pairwise_rows,
        sanity_rows,
        table1_rows,
        table2_rows,
    )
    from gesturedata.util.files import atomic_file

    with atomic_file(output) as tmp:
        text = json.dumps(
            nan_to_none(round_for_json(doc)), indent=2, default=json_default, allow_nan=False
        )
        tmp.write_text(text + "\n", encoding="utf-8")
    tables = {}
    for name, fn in (("table1", table1_rows), ("table2", table2_rows), ("sanity", sanity_rows),
                     ("pairwise", pairwise_rows), ("memorisation", memorisation_rows),
                     ("synchrony", _synchrony_rows)):  # fmt: skip
        header, rows = fn(doc)
        if not header:
            continue
        path = output.with_name(f"{output.stem}_{name}.csv")
        with atomic_file(path) as tmp, tmp.open("w", newline="", encoding="utf-8") as fh:
            w = csv.writer(fh)
            w.writerow(header)
            w.writerows(rows)
        tables[name] = (header, rows)
    return tables


def _print_summary(
    doc: MetricsDocument,
    tables: dict[str, tuple[list[str], list[list[str]]]],
    output: Path,
    default_space: str,
) -> None:
    """The split, the tables and the failed systems, for a terminal."""
    pr = doc["protocol"]
    if pr["n_folds"] > 1:
        tau = pr["rank_agreement"]
        where = (
            f"{pr['n_folds']} folds (test speakers {', '.join(pr['folds'])}), rank agreement "
            f"(mean Kendall tau) {'n/a' if tau is None else f'{tau:.2f}'}"
        )
    else:
        where = f"test speakers {pr['split']['test_speakers']}, {pr['split']['test_units']} units"
    scheme = pr.get("scheme") if pr["n_folds"] > 1 else pr["split"]["method"]
    click.echo(
        f"split {scheme}: {where}; matched_n = {pr['matched_n']}; transition {pr['transition']}"
    )
    for title, key in (("Table 1 — motion measures (torso frame)", "table1"),
                       (f"Table 2 — FGD against the human test part ({default_space})", "table2"),
                       ("Sanity battery", "sanity"), ("Pairwise (Holm)", "pairwise"),
                       ("Memorisation", "memorisation"),
                       ("Speech-gesture synchrony", "synchrony")):  # fmt: skip
        if key not in tables:
            continue
        header, rows = tables[key]
        click.echo(title)
        widths = [max(len(str(x)) for x in col) for col in zip(header, *rows, strict=True)]
        for row in (header, *rows):
            click.echo("  ".join(str(c).ljust(w) for c, w in zip(row, widths, strict=True)))
        click.echo("")
    for name, s in doc["systems"].items():
        if s.get("status") == "failed":
            click.echo(f"system {name} failed: {s['error']}", err=True)
    click.echo(f"written: {output} and {', '.join(f'{output.stem}_{k}.csv' for k in tables)}")


def _synchrony_rows(doc: MetricsDocument) -> tuple[list[str], list[list[str]]]:
    from gesturedata.report.synchrony_table import synchrony_rows

    got = synchrony_rows(doc)
    return got if got is not None else ([], [])
