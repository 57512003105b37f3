"""``gesturedata recognize``: fit, predict and evaluate gesture recognition (Yan et al.'s LAN)."""

from __future__ import annotations

import contextlib
import dataclasses
import functools
import tempfile
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import Any, TypedDict

import click

from gesturedata.cli._common import (
    METHODS,
    RATE_HZ,
    emit_json,
    json_option,
    output_option,
    seed_option,
)

__all__ = ["command"]


def _params(
    threshold: float | None,
    min_rest: float | None,
    m: int | None,
    rate: float | None,
    method: str | None,
) -> dict[str, float | str]:
    """The overrides of the recognition pipeline's parameters given (``threshold_rad_s``,
    ``min_rest_s``, ``m``, ``rate_hz``, ``method``; a method's ``-`` as ``_``)."""
    out: dict[str, float | str] = {}
    for key, v in (
        ("threshold_rad_s", threshold),
        ("min_rest_s", min_rest),
        ("m", m),
        ("rate_hz", rate),
        ("method", method),
    ):
        if v is not None:
            out[key] = v.replace("-", "_") if isinstance(v, str) else v
    return out


def _sigma(value: str) -> float | str:
    if value in ("pooled", "per-class", "per_class"):
        return value.replace("-", "_")
    try:
        return float(value)
    except ValueError as err:
        raise click.BadParameter(f"{value!r}: a number, 'pooled' or 'per-class'") from err


_pipeline_options = [
    click.option(
        "--threshold-rad-s",
        "threshold",
        type=click.FloatRange(min=0, min_open=True),
        help="Absolute segmentation threshold, rad/s (default: relative to each recording's rest).",
    ),
    click.option(
        "--min-rest", type=click.FloatRange(min=0), help="Still time that ends a gesture, s."
    ),
    click.option("--m", "m", type=click.IntRange(min=1), help="FFT frequencies per joint."),
    click.option(
        "--rate",
        type=RATE_HZ,
        help="Joint trajectory rate, Hz (default 30, the recognition pipeline's).",
    ),
    # the recognition features are defined on Yan et al. (2012)'s pan-tilt inverse: the
    # pipeline's own default, not DEFAULT_METHOD (a model keeps the method it was fitted with)
    click.option(
        "--method",
        type=click.Choice(METHODS),
        help="Arm inverse kinematics (default pantilt, the recognition pipeline's).",
    ),
]
_lan_options = [
    click.option(
        "--sigma",
        default="pooled",
        show_default=True,
        help="Attractor width: a number (rad), 'pooled' or 'per-class'.",
    ),
    click.option(
        "--sigma-z",
        type=click.FloatRange(min=0, min_open=True),
        default=0.1,
        show_default=True,
        help="Observation unreliability sigma_z (rad).",
    ),
    click.option(
        "--k",
        "k",
        type=click.IntRange(min=1),
        default=3,
        show_default=True,
        help="Neighbours of the k-NN baseline.",
    ),
]


class _LanKwargs(TypedDict):
    """Keyword arguments of :func:`~gesturedata.recognition.workflow.fit` and ``evaluate``: the
    attractor width (rad, or ``pooled`` / ``per_class``), sigma_z (rad), the k-NN baseline's
    neighbours and the pipeline's overrides (:func:`_params`)."""

    sigma: float | str
    sigma_z: float
    k: int
    params: dict[str, float | str]


@dataclass(frozen=True)
class _LanArgs:
    """The segmentation and LAN options of ``fit`` and ``evaluate``, as given."""

    threshold: float | None
    min_rest: float | None
    m: int | None
    rate: float | None
    method: str | None
    sigma: str
    sigma_z: float
    k: int

    def kwargs(self) -> _LanKwargs:
        """The keyword arguments of :func:`~gesturedata.recognition.workflow.fit` and
        ``evaluate`` (``--sigma`` checked here)."""
        return {
            "sigma": _sigma(self.sigma),
            "sigma_z": self.sigma_z,
            "k": self.k,
            "params": _params(self.threshold, self.min_rest, self.m, self.rate, self.method),
        }


def _lan_arguments(f: Callable[..., None]) -> Callable[..., None]:
    """The options of :class:`_LanArgs`, passed to ``f`` as one ``lan`` argument."""

    @functools.wraps(f)
    def wrapper(**kw: Any) -> None:
        names = [field.name for field in dataclasses.fields(_LanArgs)]
        lan = _LanArgs(**{name: kw.pop(name) for name in names})
        f(lan=lan, **kw)

    out: Callable[..., None] = wrapper
    for o in reversed(_pipeline_options + _lan_options):
        out = o(out)
    return out


@click.group("recognize")
def command() -> None:
    """Gesture segmentation and recognition with localist attractor networks (Yan et al.)."""


@command.command("fit")
@click.argument("demos", nargs=-1, required=True)
@output_option("Model folder to write.", dest="output")
@click.option("--force", is_flag=True, help="Replace an existing model folder.")
@_lan_arguments
@json_option
def fit_cmd(
    demos: tuple[str, ...], output: Path, force: bool, lan: _LanArgs, as_json: bool
) -> None:
    """Fit a model from DEMOS: labels CSVs (recording,label,start_s,stop_s[,user]) or recordings
    per label (LABEL=PATH, or PATH named after its label)."""
    from gesturedata.recognition.workflow import fit

    model = fit(demos, **lan.kwargs())
    model.save(output, force=force)
    counts = model.params["demos_per_label"]
    doc = {
        "output": str(output),
        "labels": list(model.labels),
        "demos_per_label": counts,
        "sigma": model.sigma.tolist(),
        "sigma_z": model.sigma_z,
        "features": int(model.attractors.shape[1]),
    }
    if as_json:
        emit_json(doc)
        return
    click.echo(
        f"{output}: {len(model.labels)} attractors ("
        + ", ".join(f"{lb} ×{c}" for lb, c in counts.items())
        + f"), {doc['features']} features, sigma {model.sigma.min():.4g}–{model.sigma.max():.4g}"
        f" rad, sigma_z {model.sigma_z:g} rad"
    )


@command.command("predict")
@click.argument("model", type=click.Path(exists=True, file_okay=False, path_type=Path))
@click.argument("recording", type=click.Path(exists=True, path_type=Path))
@click.option(
    "--reject",
    is_flag=True,
    help="Label a gesture 'unknown' when it is farther from its nearest class centre than that "
    "label's demonstrations are from theirs (1.2 x the largest, leave-one-out).",
)
@click.option(
    "--reject-distance",
    type=click.FloatRange(min=0, min_open=True),
    help="One reject distance for every label, rad (RMS per feature dimension); implies --reject.",
)
@json_option
def predict_cmd(
    model: Path, recording: Path, reject: bool, reject_distance: float | None, as_json: bool
) -> None:
    """Segment RECORDING and label every gesture with MODEL; each label comes with a confidence
    (the posterior probability of the nearest class)."""
    from gesturedata.recognition.model import load_model
    from gesturedata.recognition.workflow import predict

    m = load_model(model)
    limit: Any = reject_distance
    if limit is None and reject:
        limit = m.reject_distance()
        if not (limit > 0).all():
            raise click.UsageError(
                "--reject needs a model with two or more demonstrations of some label; pass "
                "--reject-distance instead"
            )
    doc = predict(m, recording, reject=limit)
    if as_json:
        emit_json(doc)
        return
    for s in doc["segments"]:
        if s["label"] is None:
            click.echo(f"[{s['start_s']:7.2f}, {s['stop_s']:7.2f}) s  skipped ({s['skipped']})")
            continue
        near = sorted(s["distances"].items(), key=lambda kv: kv[1])[:3]
        click.echo(
            f"[{s['start_s']:7.2f}, {s['stop_s']:7.2f}) s  {s['label']:<10} "
            f"confidence {s['confidence']:.2f}, distance {s['distance']:.3g} rad  "
            f"{s['iterations']:3d} iterations  nearest: "
            + ", ".join(f"{k} {v:.3g}" for k, v in near)
            + f"  (centroid {s['nearest_centroid']}, k-NN {s['knn']})"
        )


@command.command("evaluate")
@click.argument("data", nargs=-1)
@click.option("--demo", is_flag=True, help="Evaluate on freshly written demo command recordings.")
@seed_option("Seed of the --demo recordings.")
@click.option("--train-users", help="Comma-separated users to train on (default: first half).")
@click.option("--test-users", help="Comma-separated users to test on (default: the others).")
@_lan_arguments
@json_option
def evaluate_cmd(
    data: tuple[str, ...],
    demo: bool,
    seed: int,
    train_users: str | None,
    test_users: str | None,
    lan: _LanArgs,
    as_json: bool,
) -> None:
    """Train on some users and test on held-out users: accuracy, confusion table and per-user
    table (Yan et al. (2012) Tables 3–4) for the LAN and the baselines. DATA: labels CSVs with a
    user column; or --demo."""
    from gesturedata.recognition.workflow import evaluate, format_tables

    if demo == bool(data):
        raise click.UsageError("give labels CSVs as DATA or --demo (one of them)")

    with contextlib.ExitStack() as stack:
        sources = list(data)
        if demo:
            from gesturedata.demo.commands import write_commands

            tmp = stack.enter_context(tempfile.TemporaryDirectory(prefix="gesturedata-commands-"))
            sources = [str(write_commands(tmp, seed=seed)[0])]
        result = evaluate(
            sources,
            train_users=train_users.split(",") if train_users else None,
            test_users=test_users.split(",") if test_users else None,
            **lan.kwargs(),
        )
    if demo:
        result["demo_seed"] = seed
    if as_json:
        emit_json(result)
        return
    click.echo(format_tables(result))


@command.command("segment")
@click.argument("recording", type=click.Path(exists=True, path_type=Path))
@click.option(
    "--threshold-m-s",
    "threshold",
    type=click.FloatRange(min=0, min_open=True),
    help="Absolute wrist speed that starts a gesture, m/s (default: relative to the recording's "
    "rest).",
)
@click.option("--enter", type=click.FloatRange(min=0, min_open=True), help="Start level, × rest.")
@click.option("--leave", type=click.FloatRange(min=0, min_open=True), help="End level, × rest.")
@click.option("--min-rest", type=click.FloatRange(min=0), help="Still time that ends one, s.")
@click.option("--min-length", type=click.FloatRange(min=0), help="Shortest gesture kept, s.")
@click.option("--max-gap", type=click.FloatRange(min=0), help="Longest timestamp gap bridged, s.")
@click.option("--topic", help="Keypoint topic (bags with several).")
@click.option(
    "--fps",
    type=RATE_HZ,
    help="Frame rate of inputs without timestamps (OpenPose JSON folders), Hz.",
)
@click.option(
    "--phases",
    is_flag=True,
    help="Also label the five gesture phases inside each gesture (Preparation, Stroke, Hold, "
    "Retraction; Rest outside) from the hands' speed and distance from rest.",
)
@json_option
def segment_cmd(
    recording: Path,
    threshold: float | None,
    enter: float | None,
    leave: float | None,
    min_rest: float | None,
    min_length: float | None,
    max_gap: float | None,
    topic: str | None,
    fps: float | None,
    phases: bool,
    as_json: bool,
) -> None:
    """Print the gesture intervals of RECORDING (start, stop, peak wrist speed, confidence), found
    from the wrists' speed with thresholds relative to the recording's rest level. Intervals are
    half-open, in seconds from the recording start; confidence is 1 − enter / peak (0 at the
    level that starts a gesture)."""
    from gesturedata.ingest import read
    from gesturedata.recognition.recording import segment_recording
    from gesturedata.recognition.segment import DEFAULT_KEYPOINT_PARAMS

    params = DEFAULT_KEYPOINT_PARAMS.with_(
        threshold=threshold,
        enter=enter,
        leave=leave,
        min_rest_s=min_rest,
        min_length_s=min_length,
        max_gap_s=max_gap,
    )
    res = segment_recording(read(recording, topic=topic, fps=fps), params, phases=phases)
    if as_json:
        emit_json(res.as_dict())
        return
    lv = res.levels
    click.echo(
        f"{recording}: {len(res.segments)} gestures in {res.duration_s:.2f} s "
        f"(points {', '.join(res.points)}, {res.frame} frame; rest level {lv['rest_level']:.3g} "
        f"m/s, enter {lv['enter']:.3g} / leave {lv['leave']:.3g} m/s)"
    )
    doc = res.as_dict()
    for s, d in zip(res.segments, doc["segments"], strict=True):
        click.echo(
            f"[{s.start_s:7.2f}, {s.stop_s:7.2f}) s  {s.duration_s:5.2f} s  "
            f"peak {s.peak_speed:.2f} m/s ({s.peak_channel}), {d['above_rest']:.1f}× rest, "
            f"confidence {d['confidence']:.2f}"
        )
    for run in doc.get("phases", []):
        click.echo(f"  {run['phase']:<11} [{run['start_s']:7.2f}, {run['stop_s']:7.2f}) s")
