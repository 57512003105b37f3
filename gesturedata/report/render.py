"""Render the report document (the content of ``metrics.json``) as Markdown, HTML and CSV tables.

Every number printed comes from the document itself, so the tables, the CSV files and
``metrics.json`` always agree.
"""

from __future__ import annotations

import base64
import csv
import html
from collections.abc import Sequence
from pathlib import Path
from typing import Any

__all__ = [
    "table1_rows",
    "table2_rows",
    "table3_rows",
    "write_html",
    "write_markdown",
    "write_tables",
]

_EFFECTORS = ("LHand", "RHand", "LElbow", "RElbow")


def _fmt(value: Any, digits: int = 4) -> str:
    if value is None:
        return "—"
    if isinstance(value, float):
        if value != value:  # NaN
            return "—"
        if value != 0 and (abs(value) < 1e-3 or abs(value) >= 1e5):
            return f"{value:.3g}"
        return f"{value:.{digits}f}"
    return str(value)


def _ok_systems(doc: dict[str, Any]) -> list[str]:
    return [n for n, s in doc["systems"].items() if s.get("status") == "ok"]


def table1_rows(doc: dict[str, Any]) -> tuple[list[str], list[list[str]]]:
    """Table 1 (seed 000): rows effector × measure, one column per system."""
    systems = _ok_systems(doc)
    header = ["effector", "measure", *systems]
    rows: list[list[str]] = []
    for eff in _EFFECTORS:
        for key, label in (
            ("jerk", "mean jerk (m/s³)"),
            ("path_length", "path length (m)"),
            ("path_length_per_min", "path length per minute (m/min)"),
        ):
            rows.append(
                [eff, label, *(_fmt(doc["systems"][s]["effectors"][eff][key]) for s in systems)]
            )
    for key, label in (("pitch_jerk", "pitch jerk (rad/s³)"), ("yaw_jerk", "yaw jerk (rad/s³)")):
        rows.append(["Head", label, *(_fmt(doc["systems"][s]["head"][key]) for s in systems)])
    rows.append(
        ["—", "duration covered (s)", *(_fmt(doc["systems"][s]["duration_s"], 1) for s in systems)]
    )
    return header, rows


def table2_rows(doc: dict[str, Any]) -> tuple[list[str], list[list[str]]]:
    """Table 2 (seed 000): FGD E ± σ per system against the human data."""
    header = ["system", "FGD mean", "FGD std", "E ± σ", "units", "repeats"]
    rows = []
    for name in _ok_systems(doc):
        f = doc["systems"][name]["fgd"]
        rows.append(
            [
                name,
                _fmt(f["mean"]),
                _fmt(f["std"]),
                f"{_fmt(f['mean'])} ± {_fmt(f['std'])}",
                str(doc["systems"][name].get("n_units", "")),
                str(len(f["values"])),
            ]
        )
    return header, rows


def table3_rows(doc: dict[str, Any]) -> tuple[list[str], list[list[str]]]:
    """Table 3 (seed 000): questionnaire means ± SD, Wilcoxon p, adjusted p, decision."""
    q = doc.get("questionnaire")
    if not q:
        return [], []
    a, b = q["systems"]
    header = [
        "item",
        "n",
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
                f"{_fmt(it['mean_a'], 2)} ± {_fmt(it['sd_a'], 2)}",
                f"{_fmt(it['mean_b'], 2)} ± {_fmt(it['sd_b'], 2)}",
                _fmt(it["statistic"], 1),
                _fmt(it["p_value"]),
                _fmt(it["p_adjusted"]),
                "yes" if it["significant"] else "no",
            ]
        )
    return header, rows


def _md_table(header: Sequence[str], rows: Sequence[Sequence[str]]) -> str:
    lines = ["| " + " | ".join(header) + " |", "|" + "---|" * len(header)]
    lines += ["| " + " | ".join(r) + " |" for r in rows]
    return "\n".join(lines)


def write_tables(doc: dict[str, Any], folder: Path) -> dict[str, str]:
    """Write ``table1.csv``, ``table2.csv`` and (with a questionnaire) ``table3.csv``."""
    folder.mkdir(parents=True, exist_ok=True)
    out = {}
    for name, fn in (("table1", table1_rows), ("table2", table2_rows), ("table3", table3_rows)):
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


def _sections(doc: dict[str, Any]) -> list[tuple[str, str, Any]]:
    """(kind, title, payload) blocks shared by the Markdown and HTML writers."""
    data = doc["data"]
    blocks: list[tuple[str, str, Any]] = []
    summary = [
        ["recordings", str(len(data["recordings"]))],
        ["speakers", str(len({r["speaker"] for r in data["recordings"]}))],
        ["frames (after resampling)", str(data["frames"])],
        ["rate (Hz)", _fmt(data["rate_hz"], 1)],
        ["units of movement", str(data["units"])],
        ["dropped frames", str(data["dropped_frames"])],
        ["clipped frames (all joints)", str(sum(data["clipped_frames"].values()))],
        [
            "reference set",
            f"{doc['reference'].get('kind')} — {doc['reference'].get('units')} units",
        ],
    ]
    blocks.append(("table", "Data", (["what", "value"], summary)))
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
    failed = {n: s for n, s in doc["systems"].items() if s.get("status") != "ok"}
    if failed:
        blocks.append(
            ("list", "Systems that failed",
             [f"{n}: {s.get('error', 'unknown error')}" for n, s in failed.items()])
        )  # fmt: skip
    blocks.append(("table", "Table 1 — motion measures (forward kinematics, torso frame)",
                   table1_rows(doc)))  # fmt: skip
    fgdp = doc["parameters"]["fgd"]
    blocks.append(("table", "Table 2 — Fréchet Gesture Distance against the human data",
                   table2_rows(doc)))  # fmt: skip
    blocks.append(
        ("text", "",
         f"Feature space: posteriors of a {fgdp['n_components']}-component "
         f"{fgdp['covariance_type']}-covariance Gaussian mixture fitted on the reference set "
         f"({fgdp['n_reference_units']} units), projected on the sum-to-zero subspace; window "
         f"{doc['parameters']['unit_length']} poses at {_fmt(doc['parameters']['rate_hz'], 1)} Hz; "
         f"{fgdp['repeats']} repeats from seed {fgdp['seed']}. Sanity order (must hold): "
         f"{doc['fgd_sanity']['statement']}")
    )  # fmt: skip
    if doc.get("questionnaire"):
        q = doc["questionnaire"]
        blocks.append(("table", "Table 3 — questionnaire (Wilcoxon signed-rank)", table3_rows(doc)))
        blocks.append(
            ("text", "",
             f"{q['correction'].capitalize()} correction over {q['n_comparisons']} items: "
             f"α = {q['alpha']} → α per test = {_fmt(q['alpha_per_test'])}. Method: {q['method']}. "
             f"Source: {', '.join(q.get('files', []))}. {q.get('note', '')}")
        )  # fmt: skip
    for key, title in (
        ("elbow_clouds", "Elbows' motion paths (seed Fig. 8)"),
        ("joint_curves", "Joint curves"),
        ("speed_histograms", "Hand speed histograms"),
        ("loss_curves", "Training losses"),
    ):
        if key in doc["figures"]:
            blocks.append(("figure", title, doc["figures"][key]))
    if doc.get("audits"):
        blocks.append(("links", "Rerun audits (open with `rerun FILE`)", doc["audits"]))
    timing_rows = [[k, _fmt(v, 2)] for k, v in doc["timings_s"].items()]
    blocks.append(("table", "Stage timings (s)", (["stage", "seconds"], timing_rows)))
    return blocks


def write_markdown(doc: dict[str, Any], path: Path) -> Path:
    """Write ``report.md``."""
    out = [
        "# gesturedata report",
        "",
        f"Generated by gesturedata {doc['gesturedata_version']}.",
        "",
    ]
    for kind, title, payload in _sections(doc):
        if title:
            out += [f"## {title}", ""]
        if kind == "table":
            out += [_md_table(*payload), ""]
        elif kind == "text":
            out += [payload, ""]
        elif kind == "list":
            out += [f"- {item}" for item in payload] + [""]
        elif kind == "figure":
            out += [f"![{title}]({payload})", ""]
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
"""


def write_html(doc: dict[str, Any], path: Path, *, root: Path) -> Path:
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
    table_no = 0
    for kind, title, payload in _sections(doc):
        if title:
            parts.append(f"<h2>{esc(title)}</h2>")
        if kind == "table":
            table_no += 1
            header, rows = payload
            ident = esc(title.split(" —")[0].lower().replace(" ", "-"))
            parts.append(f"<table id='{ident}'><thead><tr>")
            parts += [f"<th>{esc(h)}</th>" for h in header]
            parts.append("</tr></thead><tbody>")
            for r in rows:
                parts.append("<tr>" + "".join(f"<td>{esc(c)}</td>" for c in r) + "</tr>")
            parts.append("</tbody></table>")
        elif kind == "text":
            parts.append(f"<p class='note'>{esc(payload)}</p>")
        elif kind == "list":
            parts.append("<ul>" + "".join(f"<li>{esc(i)}</li>" for i in payload) + "</ul>")
        elif kind == "figure":
            data = base64.b64encode((root / payload).read_bytes()).decode("ascii")
            parts.append(f"<img alt='{esc(title)}' src='data:image/png;base64,{data}'>")
        elif kind == "links":
            parts.append(
                "<ul>"
                + "".join(
                    f"<li>{esc(n)}: <a href='{esc(rel)}'>{esc(rel)}</a></li>"
                    for n, rel in payload.items()
                )
                + "</ul>"
            )
    parts.append("</body></html>")
    path.write_text("\n".join(parts), encoding="utf-8")
    return path
