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
    """Table 1 (Zabala et al.): rows effector × measure, one column per system; jerk within units
    and at unit boundaries are separate rows."""
    systems = _ok_systems(doc)
    header = ["effector", "measure", *systems]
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
                 *(_fmt(doc["systems"][s]["effectors"][eff].get(key)) for s in systems)]
            )  # fmt: skip
    for key, label in (("pitch_jerk", "pitch jerk (rad/s³)"), ("yaw_jerk", "yaw jerk (rad/s³)")):
        rows.append(["Head", label, *(_fmt(doc["systems"][s]["head"][key]) for s in systems)])
    rows.append(
        ["—", "duration covered (s)", *(_fmt(doc["systems"][s]["duration_s"], 1) for s in systems)]
    )
    return header, rows


def _default_space(doc: dict[str, Any]) -> str:
    return str(doc.get("protocol", {}).get("default_space", "posvel"))


def table2_rows(doc: dict[str, Any], space: str | None = None) -> tuple[list[str], list[list[str]]]:
    """Table 2: FGD of every system against the human test part in one feature space (default:
    the protocol's default space), with the 95 % paired-bootstrap interval."""
    space = space or _default_space(doc)
    header = ["system", "FGD", "95% CI low", "95% CI high", "std over fits", "matched n",
              "fits", "memorisation"]  # fmt: skip
    rows = []
    for name in _ok_systems(doc):
        f = doc["systems"][name].get("fgd_spaces", {}).get(space)
        if not f:
            continue
        mem = doc["systems"][name].get("memorisation", {})
        rows.append(
            [
                name,
                _fmt(f["mean"]),
                _fmt(f["ci95"][0]),
                _fmt(f["ci95"][1]),
                _fmt(f["std"]),
                str(f.get("matched_n", "")),
                str(len(f["values"])),
                "FLAGGED" if mem.get("flagged") else "—",
            ]
        )
    return header, rows


def sanity_rows(doc: dict[str, Any]) -> tuple[list[str], list[list[str]]]:
    """The sanity battery: one column per feature space, one row per degradation."""
    from gesturedata.evaluation.sanity import DEGRADATIONS

    san = doc.get("sanity") or {}
    spaces = list(san)
    if not spaces:
        return [], []
    header = ["degradation", *spaces]
    rows = [["noise floor (test half A vs half B)",
             *(_fmt(san[s].get("noise_floor")) for s in spaces)]]  # fmt: skip
    rows.append(["human train part vs half B", *(_fmt(san[s].get("human_train")) for s in spaces)])
    for k in DEGRADATIONS:
        cells = []
        for s in spaces:
            v = san[s].get(k)
            se = san[s].get("standard_errors", {}).get(k)
            cells.append("—" if v is None else f"{_fmt(v)} ± {_fmt(se, 3)}")
        rows.append([k.replace("_", " "), *cells])
    rows.append(
        ["passed", *("yes" if san[s].get("passed") else "NO — not fit to rank systems"
                     for s in spaces)]
    )  # fmt: skip
    return header, rows


def pairwise_rows(doc: dict[str, Any]) -> tuple[list[str], list[list[str]]]:
    """Pairwise paired-bootstrap differences in the default space, Holm-corrected."""
    pw = doc.get("pairwise") or []
    header = ["A", "B", "FGD(A) − FGD(B)", "95% CI", "bootstrap p", "decision (Holm)"]
    rows = [
        [r["a"], r["b"], _fmt(r["difference"]),
         f"[{_fmt(r['ci95'][0])}, {_fmt(r['ci95'][1])}]", _fmt(r["p_bootstrap"]), r["decision"]]
        for r in pw
    ]  # fmt: skip
    return header, rows


def memorisation_rows(doc: dict[str, Any]) -> tuple[list[str], list[list[str]]]:
    """The leakage check per system."""
    header = ["system", "median NN to train (rad)", "median NN to test (rad)",
              "human test→train (rad)", "copies", "flagged"]  # fmt: skip
    rows = []
    for name in _ok_systems(doc):
        m = doc["systems"][name].get("memorisation") or {}
        if "median_nn_to_train" not in m:
            continue
        rows.append([name, _fmt(m["median_nn_to_train"]), _fmt(m["median_nn_to_test"]),
                     _fmt(m["median_nn_test_to_train"]), _fmt(m["copies"], 3),
                     "FLAGGED" if m["flagged"] else "no"])  # fmt: skip
    return header, rows


def table3_rows(doc: dict[str, Any]) -> tuple[list[str], list[list[str]]]:
    """Table 3 (Zabala et al.): questionnaire means ± SD, Wilcoxon p, adjusted p, decision."""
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
            f"{doc['reference'].get('kind')} — {doc['reference'].get('frames')} frames",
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
    pr = doc["protocol"]
    spl = pr["split"]
    blocks.append(
        ("text", "Protocol",
         f"Split: {spl['method']} ({spl['why']}); train speakers "
         f"{', '.join(spl['train_speakers'])}, "
         f"test speakers {', '.join(spl['test_speakers'])}; {spl['train_units']} train units, "
         f"{spl['test_units']} test units. Generators are trained on the train part only. Every "
         f"system is scored against the human test part at matched_n = {pr['matched_n']} items "
         f"(drawn without replacement). Unit-based systems are played with transition "
         f"'{pr['transition']}' (gesturedata.generators.playback), within the robot's position "
         f"and velocity limits. Feature spaces are fitted on the reference set only, with "
         f"{len(pr['fit_seeds'])} fit seeds shared by all systems; 95 % intervals come from "
         f"{pr['n_boot']} paired bootstrap draws over test items (the same draws for every "
         "system).")
    )  # fmt: skip
    blocks.append(("table", "Table 1 — motion measures (forward kinematics, torso frame)",
                   table1_rows(doc)))  # fmt: skip
    san = doc.get("sanity") or {}
    for sp, info in doc.get("spaces", {}).items():
        default = sp == pr["default_space"]
        title = f"Table 2 — FGD against the human test part, space '{sp}'" + (
            " (default)" if default else ""
        )
        if info.get("status") != "ok":
            blocks.append(("text", title, f"Space failed: {info.get('error')}"))
            continue
        blocks.append(("table", title, table2_rows(doc, sp)))
        nf = info["noise_floor"]
        verdict = (
            "passes the sanity battery"
            if san.get(sp, {}).get("passed")
            else ("FAILS the sanity battery: not fit to rank systems")
        )
        win = "" if info["window"] is None else f" of {info['window']} frames"
        diag = info.get("diagnostics", {}).get("all")
        extra = ""
        if diag:
            extra = (
                f" GMM-posterior diagnostics (test part and all systems): mean max posterior "
                f"{diag['mean_max_posterior']:.3f}, {diag['components_used']} of "
                f"{diag['n_components']} components used, mean entropy "
                f"{diag['mean_entropy']:.3g} nats. {diag['warning']}"
            )
        blocks.append(
            ("text", "",
             f"Noise floor (two disjoint halves of the test part): {_fmt(nf['mean'])} "
             f"[{_fmt(nf['ci95'][0])}, {_fmt(nf['ci95'][1])}]. This space {verdict}. "
             f"Features: {info['description'].get('kind')}, "
             f"{info['items']}{win}; "
             f"{info['n_reference_items']} reference items.{extra}")
        )  # fmt: skip
    if san:
        blocks.append(("table", "Sanity battery — FGD of degraded test half A against half B",
                       sanity_rows(doc)))  # fmt: skip
    pw = pairwise_rows(doc)
    if pw[1]:
        n_dist = sum(1 for r in doc["pairwise"] if r["distinguishable"])
        blocks.append(("table", f"Pairwise comparisons — space '{pr['default_space']}'", pw))
        blocks.append(
            (
                "text",
                "",
                f"{n_dist} of {len(doc['pairwise'])} differences are "
                f"distinguishable from noise (Holm, α = {doc['pairwise'][0]['alpha']}).",
            )
        )
    mem = memorisation_rows(doc)
    if mem[1]:
        flagged = [r[0] for r in mem[1] if r[-1] == "FLAGGED"]
        blocks.append(("table", "Memorisation check (nearest-neighbour distances of units)", mem))
        blocks.append(
            (
                "text",
                "",
                "Flagged (closer to their training data than the human test "
                f"part is): {', '.join(flagged) if flagged else 'none'}.",
            )
        )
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
        ("elbow_clouds", "Elbows' motion paths (Zabala et al., Fig. 8)"),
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
