"""Render the report document (the content of ``metrics.json``) as Markdown, HTML and CSV tables.

Every number printed comes from the document itself, so the tables, the CSV files and
``metrics.json`` always agree.
"""

from __future__ import annotations

import base64
import csv
import html
import math
from collections.abc import Sequence
from pathlib import Path
from typing import Any

from gesturedata.evaluation.document import MetricsDocument
from gesturedata.report._study_links import study_link_blocks
from gesturedata.report.synchrony_table import SYNCHRONY_NOTE, synchrony_rows
from gesturedata.report.wording import (
    TABLE1_NOTE,
    audits_note,
    battery_note,
    clipped_text,
    figure_caption,
    fmt,
    fold_batteries,
    how_to_read,
    protocol_text,
    space_note,
    statue_warning,
    system_label,
    systems_rows,
    table2_legend,
    table3_note,
)

__all__ = [
    "memorisation_rows",
    "pairwise_rows",
    "sanity_rows",
    "table1_rows",
    "table2_rows",
    "table3_rows",
    "write_html",
    "write_markdown",
    "write_tables",
]

_EFFECTORS = ("LHand", "RHand", "LElbow", "RElbow")


def _ok_systems(doc: MetricsDocument) -> list[str]:
    return [n for n, s in doc["systems"].items() if s.get("status") == "ok"]


def table1_rows(doc: MetricsDocument) -> tuple[list[str], list[list[str]]]:
    """Table 1 (Zabala et al.): rows effector × measure, one column per system; jerk within units
    and at unit boundaries are separate rows."""
    systems = _ok_systems(doc)
    header = ["effector", "measure", *(system_label(doc, s) for s in systems)]
    rows: list[list[str]] = []
    for eff in _EFFECTORS:
        for key, label in (
            ("jerk", "mean jerk (m/s³)"),
            ("jerk_within", "mean jerk within units (m/s³)"),
            ("jerk_boundary", "mean jerk at unit boundaries (m/s³)"),
            ("boundary_path_share", "share of path on steps between units"),
            ("path_length", "path length (m)"),
            ("path_length_per_min", "path length per minute (m/min)"),
        ):
            rows.append(
                [eff, label,
                 *(fmt(doc["systems"][s]["effectors"][eff].get(key)) for s in systems)]
            )  # fmt: skip
    for key, label in (("pitch_jerk", "pitch jerk (rad/s³)"), ("yaw_jerk", "yaw jerk (rad/s³)")):
        rows.append(["Head", label, *(fmt(doc["systems"][s]["head"][key]) for s in systems)])
    rows.append(
        ["—", "duration covered (s)", *(fmt(doc["systems"][s]["duration_s"], 1) for s in systems)]
    )
    return header, rows


def _default_space(doc: MetricsDocument) -> str:
    return str(doc.get("protocol", {}).get("default_space", "kinematic"))


def _span(values: Sequence[float]) -> str:
    return f"{fmt(min(values))}–{fmt(max(values))}" if len(values) > 1 else "—"


def table2_rows(
    doc: MetricsDocument, space: str | None = None
) -> tuple[list[str], list[list[str]]]:
    """Table 2: FGD of every system against the held-out human test part in one feature space
    (default: the protocol's default space): the mean over folds with its 95 % interval (over
    folds, the speaker as the unit; within the one split, the block bootstrap), the range over
    folds and the diversity."""
    space = space or _default_space(doc)
    header = ["system", "what it is", "FGD", "95% CI low", "95% CI high", "range over folds",
              "diversity (rad)", "memorisation"]  # fmt: skip
    rows = []
    for name in _ok_systems(doc):
        sysd = doc["systems"][name]
        f = sysd.get("fgd_spaces", {}).get(space)
        if not f:
            continue
        mem = sysd.get("memorisation", {})
        div = (sysd.get("diversity") or {}).get("mean_pairwise_distance")
        rows.append(
            [
                system_label(doc, name),
                str(sysd.get("kind", "")),
                fmt(f["mean"]),
                fmt(f["ci95"][0]),
                fmt(f["ci95"][1]),
                _span(f.get("fold_values", [f["mean"]])),
                fmt(div, 3),
                "FLAGGED" if mem.get("flagged") else "—",
            ]
        )
    return header, rows


def sanity_rows(doc: MetricsDocument) -> tuple[list[str], list[list[str]]]:
    """The sanity battery: one column per feature space, one row per degradation; each cell has
    the value as a multiple of the fold's noise floor, one per fold (``!`` marks a check that
    failed: a gross degradation closer than the human row, or any degradation within the floor's
    95 % interval)."""
    from gesturedata.evaluation.sanity import DEGRADATIONS, GROSS

    san = doc.get("sanity") or {}
    spaces = list(san)
    if not spaces:
        return [], []
    header = ["degradation (× noise floor, per fold)", *spaces]
    per = {s: fold_batteries(doc, s) for s in spaces}

    def cell(s: str, key: str) -> str:
        out = []
        for b in per[s]:
            if not b.ran:
                return "failed"
            fl = b.noise_floor or float("nan")
            v = b.fgd.get(key, b.noise_floor_hi)
            if v is None or not math.isfinite(v):
                out.append("—")  # human_train of split none: no train part
                continue
            bad = key in DEGRADATIONS and (
                not b.above_floor[key] or (key in GROSS and not b.worse_than_human_train[key])
            )
            out.append(f"{v / fl:.3g}{'!' if bad else ''}")
        return " · ".join(out)

    rows = [
        [
            "noise floor, absolute (test half A vs half B, split in time)",
            *(" · ".join(fmt(b.noise_floor) for b in per[s]) for s in spaces),
        ]
    ]
    rows.append(["noise floor's 95 % upper bound", *(cell(s, "_hi") for s in spaces)])
    rows.append(["human, other speakers (train part)", *(cell(s, "human_train") for s in spaces)])
    for k in DEGRADATIONS:
        rows.append([k.replace("_", " "), *(cell(s, k) for s in spaces)])
    rows.append(
        ["passed (every fold)",
         *("yes" if san[s].get("passed") else
           f"NO ({len(san[s].get('folds_passed', []))} of {len(per[s])} folds) — not fit to rank"
           for s in spaces)]
    )  # fmt: skip
    return header, rows


def pairwise_rows(doc: MetricsDocument) -> tuple[list[str], list[list[str]]]:
    """Pairwise differences in the default space (only when it passes the battery): the mean over
    folds, every fold's difference, and the decision (Holm within each fold, the same sign and a
    rejection in every fold to be distinguishable; a sign change is unresolved)."""
    pw = doc.get("pairwise") or []
    header = ["A", "B", "FGD(A) − FGD(B)", "per fold", "95% CI", "bootstrap p (largest fold)",
              "decision"]  # fmt: skip
    rows = [
        [r["a"], r["b"], fmt(r["difference"]),
         " · ".join(fmt(d, 3) for d in r.get("fold_differences", [r["difference"]])),
         f"[{fmt(r['ci95'][0])}, {fmt(r['ci95'][1])}]", fmt(r["p_bootstrap"]), r["decision"]]
        for r in pw
    ]  # fmt: skip
    return header, rows


def memorisation_rows(doc: MetricsDocument) -> tuple[list[str], list[list[str]]]:
    """The leakage check per system."""
    header = ["system", "median nearest-neighbour distance to the train part (rad)",
              "the same for new motion of the train speakers (rad)", "threshold (rad)",
              "copies (share of units within 1e-6 rad of a train unit)", "flagged"]  # fmt: skip
    rows = []
    for name in _ok_systems(doc):
        m = doc["systems"][name].get("memorisation") or {}
        if "median_nn_to_train" not in m:
            continue
        folds = m.get("flagged_in_folds")
        flag = ("FLAGGED" + (f" ({', '.join(folds)})" if folds else "")) if m["flagged"] else "no"
        rows.append([name, fmt(m["median_nn_to_train"]), fmt(m["median_nn_new_motion"]),
                     fmt(m["threshold"]), fmt(m["copies"], 3), flag])  # fmt: skip
    return header, rows


def table3_rows(doc: MetricsDocument) -> tuple[list[str], list[list[str]]]:
    """Table 3 (Zabala et al.): questionnaire means ± SD, Wilcoxon p, adjusted p, decision."""
    q = doc.get("questionnaire")
    if not q:
        return [], []
    a, b = q["systems"]
    kept = str(q.get("zero_method", "wilcox")) != "wilcox"
    header = [
        "item",
        "n",
        "zeros kept" if kept else "zeros dropped",
        f"{a} mean ± SD",
        f"{b} mean ± SD",
        "V",
        "p",
        "p adjusted",
        "significant",
    ]
    rows = []
    for it in q["items"]:
        rows.append(
            [
                it["item"],
                str(it["n"]),
                str(it.get("n_zeros", "—")),
                f"{fmt(it['mean_a'], 2)} ± {fmt(it['sd_a'], 2)}",
                f"{fmt(it['mean_b'], 2)} ± {fmt(it['sd_b'], 2)}",
                fmt(it["statistic"], 1),
                fmt(it["p_value"]),
                fmt(it["p_adjusted"]),
                "yes" if it["significant"] else "no",
            ]
        )
    return header, rows


def _md_table(header: Sequence[str], rows: Sequence[Sequence[str]]) -> str:
    lines = ["| " + " | ".join(header) + " |", "|" + "---|" * len(header)]
    lines += ["| " + " | ".join(r) + " |" for r in rows]
    return "\n".join(lines)


def write_tables(doc: MetricsDocument, folder: Path) -> dict[str, str]:
    """Write ``table1.csv``, ``table2.csv`` and (with a questionnaire) ``table3.csv``."""
    folder.mkdir(parents=True, exist_ok=True)
    out = {}
    tables: list[tuple[str, Any]] = [("table1", table1_rows), ("table2", table2_rows)]
    for sp in doc.get("spaces", {}):
        if sp != _default_space(doc):
            tables.append((f"table2_{sp}", lambda d, sp=sp: table2_rows(d, sp)))
    tables += [("table3", table3_rows), ("sanity", sanity_rows), ("pairwise", pairwise_rows),
               ("memorisation", memorisation_rows)]  # fmt: skip
    for name, fn in tables:
        header, rows = fn(doc)
        if not header:
            continue
        path = folder / f"{name}.csv"
        with path.open("w", newline="", encoding="utf-8") as fh:
            w = csv.writer(fh)
            w.writerow(header)
            w.writerows(rows)
        out[name] = f"tables/{name}.csv"
    return out


Block = tuple[str, str, Any]
"""(kind, title, payload) of one block of the report: ``table``, ``text``, ``list``,
``warning``, ``greyed``, ``figure`` or ``links``."""


def _sections(doc: MetricsDocument) -> list[Block]:
    """(kind, title, payload) blocks shared by the Markdown and HTML writers."""
    blocks = [*_data_blocks(doc)]
    failed = {n: s for n, s in doc["systems"].items() if s.get("status") != "ok"}
    if failed:
        blocks.append(
            ("list", "Systems that failed",
             [f"{n}: {s.get('error', 'unknown error')}" for n, s in failed.items()])
        )  # fmt: skip
    blocks.append(("text", "Protocol", protocol_text(doc)))
    blocks.append(("text", "How to read these tables", how_to_read(doc)))
    blocks.append(("table", "Systems compared", systems_rows(doc, _ok_systems(doc))))
    blocks.extend(_table1_blocks(doc))
    blocks.extend(_table2_blocks(doc))
    if doc.get("sanity"):
        blocks.append(("table", "Sanity battery — degraded test half A against half B",
                       sanity_rows(doc)))  # fmt: skip
        blocks.append(("text", "", battery_note(doc)))
    blocks.extend(_pairwise_blocks(doc))
    blocks.extend(_memorisation_blocks(doc))
    if doc.get("questionnaire"):
        q = doc["questionnaire"]
        blocks.append(("table", "Table 3 — questionnaire (Wilcoxon signed-rank)", table3_rows(doc)))
        blocks.append(("text", "", table3_note(q)))
    for key, title in (
        ("elbow_clouds", "Elbows' motion paths (Zabala et al., Fig. 8)"),
        ("joint_curves", "Joint curves"),
        ("speed_histograms", "Hand speed histograms"),
        ("loss_curves", "Training curves (GAN): losses and D's output"),
    ):
        if key in doc["figures"]:
            blocks.append(("figure", title, (doc["figures"][key], figure_caption(doc, key))))
    if doc.get("audits"):
        blocks.append(("text", "Rerun audits", audits_note(doc)))
        blocks.append(("links", "", {system_label(doc, n): rel
                                     for n, rel in doc["audits"].items()}))  # fmt: skip
    timing_rows = [[k, fmt(v, 2)] for k, v in doc["timings_s"].items()]
    blocks.append(("table", "Stage timings (s)", (["stage", "seconds"], timing_rows)))
    return blocks


def _data_blocks(doc: MetricsDocument) -> list[Block]:
    """The data summary, the recordings, the retargeting's shape error and the recordings that
    did not convert."""
    data = doc["data"]
    summary = [
        ["recordings", str(len(data["recordings"]))],
        ["speakers", str(len({r["speaker"] for r in data["recordings"]}))],
        ["frames (after resampling)", str(data["frames"])],
        ["rate (Hz)", fmt(data["rate_hz"], 1)],
        ["units of movement", str(data["units"])],
        ["dropped frames", str(data["dropped_frames"])],
        list(clipped_text(data["clipped_frames"], int(data["frames"]))),
        [
            "reference set",
            f"{doc['reference'].get('kind')} — {doc['reference'].get('frames')} frames",
        ],
    ]
    blocks: list[Block] = [("table", "Data", (["what", "value"], summary))]
    rec_rows = [
        [r["name"], r["speaker"], r["format"], str(r["source_frames"]), str(r["frames"]),
         str(r["segments"]), str(r["units"]), str(r["dropped_frames"]), r["sha256"][:12]]
        for r in data["recordings"]
    ]  # fmt: skip
    header = ["recording", "speaker", "format", "frames read", "frames (resampled)", "segments",
              "units", "dropped", "sha256"]  # fmt: skip
    blocks.append(("table", "Recordings", (header, rec_rows)))
    if data.get("shape_error") and data["shape_error"][1]:  # issue 12: retargeting shape error
        blocks.append(("table", "Shape error of the retargeting (robot vs person arm directions)",
                       tuple(data["shape_error"])))  # fmt: skip
    if data.get("failures"):
        blocks.append(
            ("list", "Recordings that did not convert", [f"{p}: {r}" for p, r in data["failures"]])
        )
    return blocks


def _table1_blocks(doc: MetricsDocument) -> list[Block]:
    """Table 1, its note, speech-gesture synchrony and, with folds, where every fold's values
    are."""
    blocks: list[Block] = [
        ("table", "Table 1 — motion measures (forward kinematics, torso frame)", table1_rows(doc)),
        ("text", "", TABLE1_NOTE),
    ]
    sync = synchrony_rows(doc)
    if sync is not None:
        blocks.append(("table", "Speech–gesture synchrony", sync))
        blocks.append(("text", "", SYNCHRONY_NOTE))
    if len(doc.get("folds") or []) > 1:
        blocks.append(
            (
                "text",
                "",
                "Table 1 gives the mean over folds (the human row and the "
                "generators change with the fold's train part; the recorded robot does "
                "not); every fold's values are in metrics.json "
                "(systems.NAME.table1_folds).",
            )
        )
    return blocks


def _table2_blocks(doc: MetricsDocument) -> list[Block]:
    """Table 2 of every space: ranked, greyed (fails the battery) or failed, with its note; the
    legend after the first."""
    pr = doc["protocol"]
    san = doc.get("sanity") or {}
    ranking = set(pr.get("ranking_spaces") or [])
    blocks: list[Block] = []
    legend_done = False
    for sp, info in doc.get("spaces", {}).items():
        default = sp == pr["default_space"]
        title = f"Table 2 — FGD against the held-out human test part, space '{sp}'" + (
            " (default)" if default else ""
        )
        if info.get("status") != "ok":
            blocks.append(("text", title, f"Space failed: {info.get('error')}"))
            continue
        warning = statue_warning(doc, sp)
        if warning:
            blocks.append(("warning", title, warning))
            title = ""
        if sp in ranking:
            blocks.append(("table", title, table2_rows(doc, sp)))
        else:
            reasons = "; ".join((san.get(sp) or {}).get("failed", [])[:4])
            blocks.append(("greyed", title, (table2_rows(doc, sp),
                           "This space FAILS the sanity battery and does not rank systems: its "
                           f"numbers are shown for inspection only. Why: {reasons}")))  # fmt: skip
        blocks.append(("text", "", space_note(doc, sp, info)))
        if not legend_done:
            blocks.append(("text", "", table2_legend(doc)))
            legend_done = True
    return blocks


def _pairwise_blocks(doc: MetricsDocument) -> list[Block]:
    """The default space's pairwise table and what it says, or why there is none."""
    pr = doc["protocol"]
    pw = pairwise_rows(doc)
    title = f"Pairwise comparisons — space '{pr['default_space']}'"
    if not pw[1]:
        return [
            ("text", title,
             f"No pairwise table: the default space '{pr['default_space']}' does not pass the "
             "sanity battery in every fold, and a space that fails never ranks systems.")
        ]  # fmt: skip
    n_dist = sum(1 for r in doc["pairwise"] if r["distinguishable"])
    n_unres = sum(1 for r in doc["pairwise"] if r.get("unresolved"))
    return [
        ("table", title, pw),
        ("text", "",
         f"{n_dist} of {len(doc['pairwise'])} differences are distinguishable from noise; "
         f"{n_unres} change sign between folds (unresolved). B = {pr['n_boot']} block "
         f"bootstrap draws per fold (smallest p {fmt(2.0 / (pr['n_boot'] + 1))}); Holm at "
         f"α = {doc['pairwise'][0]['alpha']} (the family-wise error rate) within each fold. "
         "FGD(A) − FGD(B) < 0: A is closer to the held-out speaker; 95% CI: percentile "
         "interval of the bootstrap differences."),
    ]  # fmt: skip


def _memorisation_blocks(doc: MetricsDocument) -> list[Block]:
    """The memorisation check and who it flags (nothing without rows)."""
    mem = memorisation_rows(doc)
    if not mem[1]:
        return []
    flagged = [r[0] for r in mem[1] if r[-1].startswith("FLAGGED")]
    return [
        ("table", "Memorisation check (nearest-neighbour distances of units)", mem),
        ("text", "",
         "A system is flagged when its median distance to the train part is below half the "
         "distance of new motion of the train speakers (the last 30 % of each train "
         "recording against the rest). Flagged: "
         f"{', '.join(flagged) if flagged else 'none'}."),
    ]  # fmt: skip


def write_markdown(doc: MetricsDocument, path: Path) -> Path:
    """Write ``report.md``."""
    out = [
        "# gesturedata report",
        "",
        f"Generated by gesturedata {doc['gesturedata_version']}.",
        "",
    ]
    for kind, title, payload in [*_sections(doc), *study_link_blocks(path.parent)]:
        if title:
            out += [f"## {title}", ""]
        if kind == "table":
            out += [_md_table(*payload), ""]
        elif kind == "text":
            out += [payload, ""]
        elif kind == "warning":
            out += [f"> **{payload}**", ""]
        elif kind == "greyed":
            table, why = payload
            out += [f"> {why}", "", _md_table(*table), ""]
        elif kind == "list":
            out += [f"- {item}" for item in payload] + [""]
        elif kind == "figure":
            rel, caption = payload
            out += [f"![{title}]({rel})", "", caption, ""]
        elif kind == "links":
            out += [f"- {name}: [{rel}]({rel})" for name, rel in payload.items()] + [""]
    path.write_text("\n".join(out), encoding="utf-8")
    return path


_CSS = """
body{font-family:system-ui,-apple-system,Segoe UI,Roboto,sans-serif;max-width:1100px;
margin:2em auto;
padding:0 1em;color:#222;line-height:1.45}
h1{font-size:1.7em}h2{font-size:1.25em;margin-top:1.8em;border-bottom:1px solid #ddd}
table{border-collapse:collapse;margin:.6em 0;font-size:.92em}
th,td{border:1px solid #ccc;padding:.3em .6em;text-align:right}
th:first-child,td:first-child,th:nth-child(2),td:nth-child(2){text-align:left}
th{background:#f3f3f3}img{max-width:100%;border:1px solid #eee}
.note{color:#555;font-size:.9em}
.warning{color:#8a4b00;background:#fff6e5;padding:.4em .6em;border-left:3px solid #e0a040}
table.greyed{color:#999;background:#f7f7f7}table.greyed th{background:#eee}
figure{margin:.6em 0}figcaption{color:#555;font-size:.9em;margin-top:.3em}
h2{break-after:avoid;page-break-after:avoid}
section.figure,figure{break-inside:avoid;page-break-inside:avoid}
tr,img{break-inside:avoid;page-break-inside:avoid}
thead{display:table-header-group}
@media print{body{max-width:none;margin:0}section.figure img{max-height:75vh}
table{font-size:.8em}}
"""


def _html_table(
    payload: tuple[list[str], list[list[str]]],
    title: str,
    css: str = "",
    used: set[str] | None = None,
) -> str:
    """A table whose id comes from its section title (``table-2`` for "Table 2 — ..."); a
    title seen before (``used``) gets ``-2``, ``-3``..., so every id is unique."""
    esc = html.escape
    header, rows = payload
    base = esc(title.split(" —")[0].lower().replace(" ", "-")) or "table"
    ident, n = base, 1
    while used is not None and ident in used:
        n += 1
        ident = f"{base}-{n}"
    if used is not None:
        used.add(ident)
    cls = f" class='{css}'" if css else ""
    parts = [f"<table id='{ident}'{cls}><thead><tr>"]
    parts += [f"<th>{esc(h)}</th>" for h in header]
    parts.append("</tr></thead><tbody>")
    for r in rows:
        parts.append("<tr>" + "".join(f"<td>{esc(c)}</td>" for c in r) + "</tr>")
    parts.append("</tbody></table>")
    return "".join(parts)


def write_html(doc: MetricsDocument, path: Path, *, root: Path) -> Path:
    """Write a self-contained ``report.html`` (figures embedded as base64 PNG).

    Parameters
    ----------
    doc
        The report document.
    path
        HTML file to write.
    root
        Folder that the document's relative figure paths are relative to.
    """
    esc = html.escape
    parts = [
        "<!doctype html><html lang='en'><head><meta charset='utf-8'>",
        "<title>gesturedata report</title>",
        f"<style>{_CSS}</style></head><body>",
        "<h1>gesturedata report</h1>",
        f"<p class='note'>Generated by gesturedata {esc(doc['gesturedata_version'])}; every number "
        "is also in <a href='metrics.json'>metrics.json</a> with its provenance.</p>",
    ]
    section = ""
    used: set[str] = set()
    open_section = False
    for kind, title, payload in [*_sections(doc), *study_link_blocks(path.parent)]:
        if title:
            if open_section:
                parts.append("</section>")
            # a heading stays with what follows it in print (CSS break-after, break-inside)
            cls = " class='figure'" if kind == "figure" else ""
            parts.append(f"<section{cls}><h2>{esc(title)}</h2>")
            open_section = True
            section = title  # a table after a warning belongs to the same section
        if kind == "table":
            parts.append(_html_table(payload, section, used=used))
        elif kind == "text":
            parts.append(f"<p class='note'>{esc(payload)}</p>")
        elif kind == "warning":
            parts.append(f"<p class='warning'><strong>{esc(payload)}</strong></p>")
        elif kind == "greyed":
            table, why = payload
            parts.append(f"<p class='warning'>{esc(why)}</p>")
            parts.append(_html_table(table, section, css="greyed", used=used))
        elif kind == "list":
            parts.append("<ul>" + "".join(f"<li>{esc(i)}</li>" for i in payload) + "</ul>")
        elif kind == "figure":
            rel, caption = payload
            data = base64.b64encode((root / rel).read_bytes()).decode("ascii")
            parts.append(
                f"<figure><img alt='{esc(title)}' src='data:image/png;base64,{data}'>"
                f"<figcaption>{esc(caption)}</figcaption></figure>"
            )
        elif kind == "links":
            parts.append(
                "<ul>"
                + "".join(
                    f"<li>{esc(n)}: <a href='{esc(rel)}'>{esc(rel)}</a></li>"
                    for n, rel in payload.items()
                )
                + "</ul>"
            )
    if open_section:
        parts.append("</section>")
    parts.append("</body></html>")
    path.write_text("\n".join(parts), encoding="utf-8")
    return path
