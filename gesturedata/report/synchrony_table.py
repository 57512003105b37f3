"""The report's speech–gesture synchrony table (:mod:`gesturedata.evaluation.synchrony_scores`)."""

from __future__ import annotations

from typing import Any

from gesturedata.evaluation.document import MetricsDocument
from gesturedata.report.wording import system_label

__all__ = ["SYNCHRONY_NOTE", "synchrony_rows"]

SYNCHRONY_NOTE = (
    "Beat alignment: the mean over the hands' kinematic beats (minima of the summed hand speed) "
    "of exp(-d^2 / 2 sigma^2), d the time to the nearest speech beat (envelope onsets and word "
    "onsets; sigma 0.1 s); 1 = every kinematic beat on a speech beat. The control scores the "
    "same motion against the same speech shifted in time (20 circular shifts by 25-75 % of each "
    "recording): chance alignment at the same beat rates. Lag: where the cross-correlation of "
    "hand speed with the envelope peaks (positive: the hands follow the speech). Computed over "
    "every human recording with a speech sidecar; systems without speech timing say so."
)


def _f(x: Any, digits: int = 3) -> str:
    return "–" if x is None else f"{float(x):.{digits}g}"


def synchrony_rows(doc: MetricsDocument) -> tuple[list[str], list[list[str]]] | None:
    """(header, rows) of the table, or None when no system has speech timing."""
    systems = doc.get("systems") or {}
    if not any((s.get("synchrony") or {}).get("status") == "ok" for s in systems.values()):
        return None
    header = ["system", "beat alignment", "control (speech shifted)", "lag (s)", "recordings",
              "kinematic / speech beats"]  # fmt: skip
    rows = []
    for name, s in systems.items():
        sy = s.get("synchrony") or {"status": "no speech"}
        label = "human (every recording with speech)" if name == "human" else None
        if sy.get("status") != "ok":
            rows.append([system_label(doc, name), "no speech", "", "", "", ""])
            continue
        rows.append([
            label or system_label(doc, name), _f(sy["beat_alignment"]),
            _f(sy["control_beat_alignment"]), _f(sy["lag_s"], 2), str(sy["recordings"]),
            f"{sy['motion_beats']} / {sy['speech_beats']}",
        ])  # fmt: skip
    return header, rows
