"""Words of the report that say what its rows, columns, symbols and figures are.

Everything here reads the report document (the content of ``metrics.json``) and returns text, so
the Markdown and HTML writers (:mod:`gesturedata.report.render`) and ``gesturedata evaluate``'s
printed tables use the same names: a row is named by what it is ("human, other speakers (train
part)", not "human"), a count says what it counts, and a symbol is defined where it is used.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from typing import Any

from gesturedata.evaluation.document import MetricsDocument, SpaceRecord, SplitDescription
from gesturedata.report.fold_battery import fold_batteries
from gesturedata.report.records import QuestionnaireRecord

__all__ = [
    "HUMAN_EARLIER",
    "HUMAN_OTHER_SPEAKERS",
    "TABLE1_NOTE",
    "audits_note",
    "battery_note",
    "clipped_text",
    "figure_caption",
    "fits_text",
    "fmt",
    "fold_batteries",
    "how_to_read",
    "human_label",
    "protocol_text",
    "sentence",
    "space_note",
    "statue_warning",
    "system_label",
    "systems_rows",
    "table2_legend",
    "table3_note",
]


def _split(doc: MetricsDocument) -> SplitDescription:
    split: SplitDescription = (doc.get("protocol") or {}).get("split") or SplitDescription()
    return split


HUMAN_OTHER_SPEAKERS = "human, other speakers (train part)"
"""The ``human`` row when whole speakers are held out (leave one speaker out, by speaker)."""
HUMAN_EARLIER = "human, same speakers, earlier in time (train part)"
"""The ``human`` row of a by-time split (the first part of every recording)."""


def human_label(doc: MetricsDocument) -> str:
    """What the ``human`` row is: the train part of the split — other speakers (leave one
    speaker out, by speaker) or the same speakers' earlier motion (by time)."""
    spl = _split(doc)
    n_folds = int((doc.get("protocol") or {}).get("n_folds") or 1)
    if n_folds == 1 and spl.get("method") == "by-time":
        return HUMAN_EARLIER
    return HUMAN_OTHER_SPEAKERS


def system_label(doc: MetricsDocument, name: str) -> str:
    """The name a table shows for system ``name`` (``human`` says which humans)."""
    return human_label(doc) if name == "human" else name


def systems_rows(doc: MetricsDocument, names: Sequence[str]) -> tuple[list[str], list[list[str]]]:
    """One row per system: the name the tables use, what it is, and what it was trained on."""
    rows = []
    for name in names:
        s = doc["systems"][name]
        units = s.get("trained_on_units")
        trained = (
            f"{' / '.join(str(u) for u in units)} train units"
            + (" (per fold)" if len(units) > 1 else "")
            if units
            else "—"
        )
        rows.append([system_label(doc, name), str(s.get("kind", "")), trained])
    return ["system (column of Table 1, row of Table 2)", "what it is", "trained on"], rows


def clipped_text(clipped: dict[str, int], frames: int) -> tuple[str, str]:
    """(label, value) of the data summary's clipped count: joint-frames, not frames — one joint
    in one frame that a position or velocity limit changed, summed over the joints."""
    total = sum(int(v) for v in clipped.values())
    joints = len(clipped)
    label = "joint-frames changed by a limit (one joint in one frame; summed over joints)"
    if not joints:
        return label, str(total)
    most = sorted(((n, j) for j, n in clipped.items() if n), reverse=True)[:3]
    top = ", ".join(f"{j} {n}" for n, j in most)
    value = f"{total} of {frames * joints} ({frames} frames × {joints} joints)"
    return label, value + (f"; most: {top}" if top else "")


def fits_text(info: SpaceRecord, fits_requested: int) -> str:
    """How many fits a space's numbers come from, in words: "fitted once" for a space whose fit
    uses no random numbers, "identical over 3 fits" when the fits agree to the last digit, else
    the spread of the noise floor over fits."""
    per_fit = info.get("per_fit") or []
    values = [float(v) for v in (info.get("noise_floor") or {}).get("values") or []]
    n = len(per_fit) or len(values)
    if n <= 1:
        if fits_requested > 1:
            return (
                "the space is fitted once (its fit uses no random numbers: every fit seed "
                "gives the same fit)"
            )
        return "one fit"
    if values and max(values) - min(values) == 0.0:
        return f"identical over {n} fits (every fit seed gave the same noise floor)"
    if len(values) < 2:
        return f"the mean over {n} fits"
    sd = _sd(values)
    return f"the mean over {n} fits (the noise floor's standard deviation over fits: {sd:.3g})"


def _sd(values: Sequence[float]) -> float:
    m = sum(values) / len(values)
    return math.sqrt(sum((v - m) ** 2 for v in values) / (len(values) - 1))


def sentence(text: str) -> str:
    """``text`` as a sentence: a capital first letter and a final full stop ('' stays '')."""
    text = text.strip()
    if not text:
        return ""
    text = text[0].upper() + text[1:]
    return text if text.endswith((".", "!", "?")) else text + "."


def figure_caption(doc: MetricsDocument, key: str) -> str:
    """What a figure shows, and of which fold (the figures are drawn from the first fold)."""
    folds = doc.get("folds") or []
    human = human_label(doc)
    if len(folds) > 1:
        f = folds[0]
        which = (
            f"Fold 1 of {len(folds)} (test speaker {', '.join(f.get('test_speakers', []))}; "
            f"'{human}' is that fold's train part: {', '.join(f.get('train_speakers', []))})."
        )
    else:
        which = f"The split of the Protocol section ('{human}' is its train part)."
    what = {
        "elbow_clouds": (
            "Each dot is one frame's elbow position seen from the front, in the torso frame "
            "(y to the robot's left, z up, metres; blue the left elbow, red the right); every "
            "panel has the same axes, so clouds can be compared in size and place."
        ),
        "joint_curves": (
            "The first 20 s of four joints of each system, in radians; every row has the same "
            "time and angle axes."
        ),
        "speed_histograms": (
            "Speed of both hands (m/s, from forward kinematics), as a density per system; the "
            "last bin holds every faster value."
        ),
        "loss_curves": (
            "Training curves of the generators that log them (the GAN): per epoch, the mean "
            "binary cross-entropy losses of the discriminator D and the generator G (nats; "
            "lower is better for each, and they pull against each other), and D's mean output "
            "on real and on generated units (D's probability that a unit is real, 0 to 1: not "
            "a loss; 0.5 on both means D cannot tell them apart)."
        ),
    }.get(key, "")
    return f"{what} {which}".strip()


def fmt(value: Any, digits: int = 4) -> str:
    """A number as the tables print it: 4 decimals (``digits``), 3 significant digits below
    1e-3 or from 1e5 on, a dash for None and NaN."""
    if value is None:
        return "—"
    if isinstance(value, float):
        if value != value:  # NaN
            return "—"
        if value != 0 and (abs(value) < 1e-3 or abs(value) >= 1e5):
            return f"{value:.3g}"
        return f"{value:.{digits}f}"
    return str(value)


def how_to_read(doc: MetricsDocument) -> str:
    return (
        "Every system is scored against people it was not trained on: with "
        "leave-one-speaker-out each speaker is held out once, the generators are trained on the "
        "other speakers, and the score of a system is the mean over the folds. FGD (Fréchet "
        "Gesture Distance) is a distance between the feature distributions of a system and of "
        f"the held-out person (lower is closer); '{human_label(doc)}' is what real people who "
        "are not the test speaker score — a system close to that row moves like a person. The "
        "95 % interval (95% CI, confidence interval) of a pooled score treats the held-out "
        "speaker as the unit (Student's t over folds), so it says how much the score moves "
        "with the person scored against; within one split it comes from a block bootstrap "
        "over contiguous stretches. A feature space ranks systems only when it passes the "
        "sanity battery in every fold; a space that fails is shown greyed. A pair of systems "
        "is 'distinguishable' only when its difference has the same sign in every fold and is "
        "significant (Holm) in every fold; 'unresolved' means the sign changes with the "
        "held-out speaker."
    )


TABLE1_NOTE = (
    "Positions of the hands (LHand, RHand) and elbows (LElbow, RElbow) from the robot's forward "
    "kinematics in the torso frame; mean jerk is the mean magnitude of the third time "
    "derivative of a position (m/s³; head rows: of the joint angle, rad/s³); a step between "
    "units is the motion from one unit's last pose to the next unit's first; — (a dash): does "
    "not apply."
)


def audits_note(doc: MetricsDocument) -> str:
    """How to open the audits: a real file of this report as the example."""
    first = next(iter((doc.get("audits") or {}).values()), "audit/FILE.rrd")
    return (
        "One rerun recording per system (the datasets of the figures' fold). Open one in the "
        f"rerun viewer from the report's folder, e.g. rerun {first} (rerun is installed in the "
        "project's .venv/bin)."
    )


def table2_legend(doc: MetricsDocument) -> str:
    n_folds = int(doc["protocol"].get("n_folds") or 1)
    ci = (
        f"Student's t interval over the {n_folds} folds (t with {n_folds - 1} degrees of "
        "freedom; the held-out speaker is the unit)"
        if n_folds > 1
        else "bias-shifted percentile interval of the block bootstrap"
    )
    return (
        f"Columns of Table 2: FGD, the mean over folds; 95% CI low / high: {ci}; range over "
        "folds: the smallest and largest fold's FGD; diversity: the mean distance between two "
        "of a system's items (rad, over all joint values of an item); memorisation: FLAGGED "
        "when the system's units lie closer to its train part than new motion of the train "
        "speakers does (Memorisation check below); — (a dash): not checked or does not apply."
    )


def battery_note(doc: MetricsDocument) -> str:
    folds = [f.get("name", "") for f in doc.get("folds") or []]
    order = f", in the fold order {' · '.join(folds)}" if len(folds) > 1 else ""
    return (
        "Each cell is a degradation's FGD as a multiple of that fold's noise floor (the first "
        "half of the held-out speaker against the second half; × noise floor: 1 is the floor), "
        f"one number per fold separated by ·{order}. A space passes when, in every fold, every "
        "gross degradation (frozen first pose, mean pose, noise of 0.05 rad and more, shuffled "
        "poses, a 0.5 Hz sine at the human's amplitude, uniform random) is further from the "
        "held-out speaker than real motion of other people (the human row), every degradation "
        "(time-reversed windows, arms swapped, noise of 0.01 and 0.02 rad included) lies above "
        "the noise floor's 95 % upper bound, and the FGD rises with the noise level. '!' marks "
        "a check that failed."
    )


def protocol_text(doc: MetricsDocument) -> str:
    pr = doc["protocol"]
    spl = pr["split"]
    folds = doc.get("folds") or []
    if len(folds) > 1:
        split = (
            f"leave-one-speaker-out over {len(folds)} speakers "
            f"({', '.join(f['name'] for f in folds)}): each is the test part once, the "
            "generators are trained per fold on the other speakers"
        )
        agree = pr.get("rank_agreement")
        split += (
            f"; rank agreement between folds (mean Kendall τ of the systems' order in two folds, "
            f"default space; 1: the same order in every fold, 0: unrelated, −1: reversed): "
            f"{fmt(agree, 2)}"
            if agree is not None
            else ""
        )
    else:
        split = (
            f"{spl['method']} ({spl['why']}); train speakers {', '.join(spl['train_speakers'])}, "
            f"test speakers {', '.join(spl['test_speakers'])}; {spl['train_units']} train units, "
            f"{spl['test_units']} test units"
        )
        if spl.get("fallback"):
            split += f" — {spl['fallback']}"
    matched = pr["matched_n"]
    matched_s = " / ".join(str(m) for m in matched) if isinstance(matched, list) else str(matched)
    per_fold = " (one number per fold)" if isinstance(matched, list) else ""
    n_seeds = len(pr["fit_seeds"])
    once = [sp for sp, info in (doc.get("spaces") or {}).items()
            if info.get("status") == "ok" and len(info.get("per_fit") or []) == 1]  # fmt: skip
    fits = (
        f"with {n_seeds} fit seeds shared by all systems"
        if n_seeds > 1
        else "with one fit seed shared by all systems"
    )
    if once and n_seeds > 1:
        fits += (
            f" (fitted once: {', '.join(once)}, whose fit uses no random numbers, so every seed "
            "gives the same fit)"
        )
    return (
        f"Split: {split}. Every system is scored against the held-out human test part at one "
        f"sample size, matched_n = {matched_s} items per system{per_fold}, drawn without "
        "replacement. "
        f"Unit-based systems are played with transition '{pr['transition']}' "
        "(gesturedata.generators.playback), within the robot's position and velocity limits. "
        f"Feature spaces are fitted on the reference set only, {fits}. Within a fold, "
        f"intervals and p values come from B = {pr['n_boot']} paired block-bootstrap draws "
        f"(stretches of {fmt(pr.get('block_s'), 1)} s resampled whole; p = 2(k + 1)/(B + 1), "
        "k the number of draws whose difference lies on the far side of zero) in the spaces "
        "that pass the sanity battery (enough draws for Holm's first threshold), and "
        f"B = {pr.get('n_boot_requested', pr['n_boot'])} in the others, which do not rank."
    )


def statue_warning(doc: MetricsDocument, space: str) -> str:
    """Words for the degradations that score closer to the held-out speaker than the human row
    in some fold of ``space`` ('' when none)."""
    from gesturedata.evaluation.sanity import DEGRADATIONS, GROSS

    found: dict[str, list[str]] = {}
    for b in fold_batteries(doc, space):
        for k in DEGRADATIONS:
            if k in b.fgd and not b.worse_than_human_train[k]:
                found.setdefault(k, []).append(b.fold or "the split")
    if not found:
        return ""

    def words(keys: list[str]) -> str:
        return "; ".join(f"{k.replace('_', ' ')} (in {', '.join(found[k])})" for k in keys)

    gross = [k for k in found if k in GROSS]
    subtle = [k for k in found if k not in GROSS]
    parts = []
    if gross:
        parts.append(
            f"Warning: in space '{space}' motion that is plainly not a person's scores closer to "
            f"the held-out speaker than real motion of other people does: {words(gross)}. A "
            "score in this space can rank such motion above people."
        )
    if subtle:
        parts.append(
            ("Also" if gross else f"In space '{space}'")
            + f" these slightly degraded copies of the held-out speaker score closer than other "
            f"people do (allowed: a copy of the person with a small flaw can be closer than "
            f"another person): {words(subtle)}."
        )
    return " ".join(parts)


def space_note(doc: MetricsDocument, space: str, info: SpaceRecord) -> str:
    nf = info["noise_floor"]
    win = "" if info["window"] is None else f" of {info['window']} frames"
    diag = (info.get("diagnostics") or {}).get("all")
    extra = ""
    if diag:
        extra = (
            f" GMM-posterior diagnostics (test part and all systems): mean max posterior "
            f"{diag['mean_max_posterior']:.3f}, {diag['components_used']} of "
            f"{diag['n_components']} components used, mean entropy "
            f"{diag['mean_entropy']:.3g} nats."
        )
        warning = sentence(str(diag.get("warning") or ""))
        extra += f" {warning}" if warning else ""
    fits = fits_text(info, len(doc["protocol"].get("fit_seeds") or []))
    return (
        f"Noise floor (first fold; first half of the test part in time against the second): "
        f"{fmt(nf['mean'])}, 95 % interval [{fmt(nf['ci95'][0])}, {fmt(nf['ci95'][1])}]; "
        f"{fits}. Features: {info['description'].get('kind')}, {info['items']}{win}; "
        f"{info['n_reference_items']} reference items.{extra}"
    )


def table3_note(q: QuestionnaireRecord) -> str:
    """What Table 3's columns and symbols are (n, zeros, mean ± SD, V, p), the correction, the
    method and the source of the ratings."""
    a, b = q["systems"]
    zeros = (
        "zeros dropped: pairs with equal ratings, left out of the test (R's rule; the test ran "
        "on n minus them)"
        if str(q.get("zero_method", "wilcox")) == "wilcox"
        else "zeros kept: pairs with equal ratings, kept in the ranks"
    )
    files = ", ".join(str(f) for f in q.get("files", []))
    note = str(q.get("note") or "").strip()
    return (
        f"n: participants who rated both systems; {zeros}; mean ± SD: the mean rating over "
        "those participants ± its sample standard deviation (n − 1 in the denominator); V: the "
        "Wilcoxon signed-rank statistic, the sum of the ranks of the positive differences "
        f"{a} − {b} (R's V); p: two-sided; p adjusted: after the correction. "
        f"{str(q['correction']).capitalize()} correction over {q['n_comparisons']} items: "
        f"α = {q['alpha']} (family-wise) → α per test = {fmt(q['alpha_per_test'])}. "
        f"Method: {q['method']}. Source: {files}" + (f" — {note}" if note else ".")
    )
