"""``gesturedata stats``: Wilcoxon signed-rank tests with correction on questionnaire CSVs."""

from __future__ import annotations

import warnings
from pathlib import Path
from typing import TYPE_CHECKING

import click

from gesturedata.cli._common import choice_option, emit_json, json_option
from gesturedata.errors import StatsError

if TYPE_CHECKING:
    from gesturedata.metrics.stats.questionnaire import QuestionnaireTable

__all__ = ["command"]


def _parse_p_values(text: str) -> dict[str, float]:
    out: dict[str, float] = {}
    for part in text.split(","):
        name, sep, value = part.partition("=")
        if not sep or not name.strip():
            raise StatsError(
                f"--p-values expects item=p pairs separated by commas, got {part!r}",
                field="p-values",
                value=part,
            )
        try:
            out[name.strip()] = float(value)
        except ValueError as err:
            raise StatsError(
                f"--p-values: {value!r} for item {name.strip()!r} is not a number",
                field="p-values",
                value=value,
            ) from err
    return out


@click.command("stats")
@click.argument("csv_files", nargs=-1, type=click.Path(path_type=Path))
@click.option("--systems", help="The two systems to compare, 'A,B' (differences are A - B).")
@click.option("--scale", default="1-5", show_default=True, help="Allowed rating range LOW-HIGH.")
@click.option(
    "--alpha",
    type=click.FloatRange(0.0, 1.0, min_open=True, max_open=True),
    default=0.05,
    show_default=True,
    help="Family-wise alpha, in (0, 1).",
)
@choice_option(
    "--correction",
    choices=["bonferroni", "holm"],
    default="bonferroni",
    help="Multiple-comparison correction over the items: bonferroni (alpha / m for every "
    "item) or holm (step-down, as powerful or more).",
)
@click.option(
    "--item-column",
    "item_columns",
    multiple=True,
    help="Wide form: read only these columns as items (repeatable); long form: keep these items.",
)
@click.option(
    "--pattern",
    default="{item}_{system}",
    show_default=True,
    help="Wide-form column pattern.",
)
@choice_option(
    "--form",
    choices=["auto", "long", "wide"],
    default="auto",
    help="CSV layout: long (one rating a row: participant, system, item, rating columns), wide "
    "(one participant a row, a column per item and system, see --pattern) or auto (long when "
    "the header has system, item and rating columns).",
)
@choice_option(
    "--zero-method",
    choices=["wilcox", "pratt", "zsplit"],
    default="wilcox",
    help="Zero differences: drop (R), Pratt, or split.",
)
@click.option("--p-values", "p_values", help="Decide from raw p-values alone: 'item=p,...'.")
@json_option
def command(
    csv_files: tuple[Path, ...],
    systems: str | None,
    scale: str,
    alpha: float,
    correction: str,
    item_columns: tuple[str, ...],
    pattern: str,
    form: str,
    zero_method: str,
    p_values: str | None,
    as_json: bool,
) -> None:
    """Compare two systems' ratings per item (Zabala et al. (2022), Table 3)."""
    from gesturedata.metrics.stats import compare_systems, format_table

    if p_values is not None:
        if csv_files:
            raise click.UsageError("give either CSV files or --p-values, not both")
        _decide_from_p_values(p_values, alpha, correction, as_json)
        return
    if not csv_files:
        raise click.UsageError("give questionnaire CSV files (or --p-values)")
    table, pair = _read_table(csv_files, systems, scale, form, pattern, item_columns)
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        report = compare_systems(
            table,
            pair[0],
            pair[1],
            alpha=alpha,
            correction=correction,  # type: ignore[arg-type]
            zero_method=zero_method,  # type: ignore[arg-type]
        )
    for w in caught:
        click.echo(f"warning: {w.message}", err=True)
    if as_json:
        emit_json(report.to_dict())
        return
    for line in table.columns:
        click.echo(line, err=True)
    click.echo(format_table(report))


def _decide_from_p_values(p_values: str, alpha: float, correction: str, as_json: bool) -> None:
    """``--p-values``: the decisions of raw p values alone, printed (or as JSON)."""
    from gesturedata.metrics.stats import decisions_from_p_values

    dec = decisions_from_p_values(
        _parse_p_values(p_values),
        alpha=alpha,
        correction=correction,  # type: ignore[arg-type]
    )
    if as_json:
        emit_json(dec.to_dict())
        return
    width = max(len(n) for n in dec.items)
    click.echo(f"{'item'.ljust(width)}  p         p adj.    sig.")
    for row in dec.to_dict()["items"]:
        click.echo(
            f"{row['item'].ljust(width)}  {row['p_value']:<8.3g}  {row['p_adjusted']:<8.3g}  "
            f"{'*' if row['significant'] else ''}"
        )
    click.echo(
        f"* significant at alpha = {alpha:g} with {correction} correction over "
        f"m = {dec.n_comparisons} (alpha per test = {dec.alpha_per_test:.4g})"
    )


def _read_table(
    csv_files: tuple[Path, ...],
    systems: str | None,
    scale: str,
    form: str,
    pattern: str,
    item_columns: tuple[str, ...],
) -> tuple[QuestionnaireTable, list[str]]:
    """The questionnaire table and the two systems to compare (``--systems A,B``, or the
    table's own when it has at most two)."""
    from gesturedata.metrics.stats import parse_scale, read_questionnaire

    pair = None
    if systems is not None:
        pair = [s.strip() for s in systems.split(",")]
        if len(pair) != 2 or not all(pair):
            raise click.BadParameter("expected two names 'A,B'", param_hint="--systems")
    table = read_questionnaire(
        list(csv_files),
        scale=parse_scale(scale),
        form=form,  # type: ignore[arg-type]
        pattern=pattern,
        systems=pair,
        item_columns=item_columns or None,
    )
    if pair is None:
        if len(table.systems) > 2:
            raise StatsError(
                f"the questionnaire has {len(table.systems)} systems {list(table.systems)}; "
                "pick two with --systems A,B",
                field="systems",
                value=list(table.systems),
            )
        # one system only is reported by compare_systems with a clear message
        pair = [table.systems[0], table.systems[-1]]
    return table, pair
