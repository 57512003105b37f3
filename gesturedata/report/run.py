"""``gesturedata report``: recordings → dataset → generators → evaluation → report.

Stages (each timed, the times stated in the report): convert the recordings into the human
dataset; convert the recorded robot; build the reference units; train and sample every generator
(a failing generator is reported and the others go on); a uniform-random baseline; evaluate
(Tables 1 and 2); questionnaire statistics (Table 3); figures; rerun audits; render.

Everything is written into a temporary folder inside the output folder and moved into place at
the end, so an interrupted run (Ctrl-C) leaves the previous report intact.
"""

from __future__ import annotations

import contextlib
import itertools
import json
import os
import platform
import shutil
import tempfile
import time
import traceback
from collections.abc import Callable, Iterator
from dataclasses import dataclass
from importlib import metadata
from pathlib import Path
from typing import Any, Literal

import numpy as np

from gesturedata.errors import GestureDataError
from gesturedata.report.config import ReportConfig

__all__ = ["ReportResult", "run_report"]

_OUTPUTS = ("report.md", "report.html", "metrics.json", "figures", "tables", "audit", "work")


@dataclass(frozen=True)
class ReportResult:
    """Where the report went and what it holds.

    Attributes
    ----------
    html, markdown, metrics
        Paths of ``report.html``, ``report.md`` and ``metrics.json``.
    document
        The report document (the content of ``metrics.json``).
    """

    html: Path
    markdown: Path
    metrics: Path
    document: dict[str, Any]


class _Timer:
    def __init__(self, say: Callable[[str], None]) -> None:
        self.times: dict[str, float] = {}
        self._say = say

    @contextlib.contextmanager
    def stage(self, name: str) -> Iterator[None]:
        self._say(f"[report] {name} ...")
        t0 = time.perf_counter()
        try:
            yield
        finally:
            self.times[name] = round(time.perf_counter() - t0, 3)


def _versions() -> dict[str, str]:
    out = {"python": platform.python_version()}
    for dist in (
        "gesturedata",
        "numpy",
        "scipy",
        "polars",
        "mcap",
        "rosbags",
        "rerun-sdk",
        "torch",
    ):
        with contextlib.suppress(metadata.PackageNotFoundError):
            out[dist] = metadata.version(dist)
    return out


def run_report(
    config: ReportConfig,
    out: str | Path,
    *,
    say: Callable[[str], None] = lambda _msg: None,
    audits: bool = True,
) -> ReportResult:
    """Run every stage and write the report into ``out``.

    Parameters
    ----------
    config
        A validated configuration (:func:`gesturedata.report.config.load_config`).
    out
        Output folder (``reports/``); existing report files in it are replaced only at the end.
    say
        Called with a line of progress per stage (the CLI prints it on stderr).
    audits
        Write a rerun audit per system.
    """
    from gesturedata import __version__

    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    tmp = Path(tempfile.mkdtemp(prefix=".report-partial-", dir=out))
    try:
        doc = _run_stages(config, tmp, say=say, audits=audits)
        doc["gesturedata_version"] = __version__
        from gesturedata.report.render import write_html, write_markdown, write_tables

        doc["tables"] = write_tables(doc, tmp / "tables")
        (tmp / "metrics.json").write_text(
            json.dumps(_jsonable(doc), indent=2, sort_keys=False, allow_nan=False) + "\n",
            encoding="utf-8",
        )
        write_markdown(doc, tmp / "report.md")
        write_html(doc, tmp / "report.html", root=tmp)
        _swap_into_place(tmp, out)
    finally:
        shutil.rmtree(tmp, ignore_errors=True)
    return ReportResult(out / "report.html", out / "report.md", out / "metrics.json", doc)


def _swap_into_place(tmp: Path, out: Path) -> None:
    """Move the finished outputs from ``tmp`` into ``out``, replacing the previous ones."""
    trash = Path(tempfile.mkdtemp(prefix=".report-old-", dir=out))
    try:
        for name in _OUTPUTS:
            new, old = tmp / name, out / name
            if not new.exists():
                continue
            if old.exists():
                os.replace(old, trash / name)
            os.replace(new, old)
    finally:
        shutil.rmtree(trash, ignore_errors=True)


def _run_stages(
    config: ReportConfig, tmp: Path, *, say: Callable[[str], None], audits: bool
) -> dict[str, Any]:
    from gesturedata.dataset.conversion import convert
    from gesturedata.dataset.folder import read_dataset
    from gesturedata.report.evaluate import evaluate_systems, load_reference_units

    timer = _Timer(say)
    work = tmp / "work"
    ds_dir = work / "datasets"

    def _convert(paths: list[Path], out: Path) -> Any:
        return convert(
            paths,
            out,
            robot=config.robot,
            rate_hz=config.rate_hz,
            unit_length=config.unit_length,
            stride=config.stride,
            fps=config.fps,
            force=True,
        )

    with timer.stage("convert recordings"):
        summary = _convert(list(config.recordings), ds_dir / "human")
        human = read_dataset(ds_dir / "human", check_sources=True)
    datasets: dict[str, Any] = {"human": human}
    kinds: dict[str, str] = {"human": "human motion, retargeted (direct)"}
    systems: dict[str, dict[str, Any]] = {}
    if config.robot_recording is not None:
        with timer.stage("convert robot recording"):
            try:
                _convert([config.robot_recording], ds_dir / "robot")
                datasets["robot"] = read_dataset(ds_dir / "robot")
                kinds["robot"] = "recorded robot (/joint_states)"
            except GestureDataError as err:
                systems["robot"] = {"status": "failed", "error": str(err)}

    with timer.stage("reference set"):
        ref_spec: Any = (
            config.reference if isinstance(config.reference, str) else list(config.reference)
        )
        reference, ref_desc = load_reference_units(
            ref_spec,
            rate_hz=human.units.rate_hz,
            unit_length=human.units.unit_length,
            joints=human.units.joints,
            stride=1,
            seed=int(config.fgd["seed"]),
        )

    loss_logs: dict[str, dict[str, list[float]]] = {}
    for gen in config.generators:
        try:
            with timer.stage(f"train {gen}"):
                model = _train(config, gen, human.path, work / "models" / gen)
            with timer.stage(f"generate {gen}"):
                _generate(config, model, ds_dir / gen)
                datasets[gen] = read_dataset(ds_dir / gen)
            kinds[gen] = f"generator '{gen}'"
            log = _training_log(model)
            if log:
                loss_logs[gen] = log
        except Exception as err:  # a plug-in may fail in any way: report it, go on with the others
            (work / "logs").mkdir(parents=True, exist_ok=True)
            (work / "logs" / f"{gen}.log").write_text(traceback.format_exc(), encoding="utf-8")
            systems[gen] = {"status": "failed", "error": f"{type(err).__name__}: {err}"}
            say(f"[report] generator {gen} failed: {err}")

    with timer.stage("uniform random baseline"):
        seconds = config.seconds
        datasets["random"] = _random_baseline(config, human, ds_dir / "random", seconds)
        kinds["random"] = "uniform random joint values within the limits (baseline)"

    with timer.stage("evaluate"):
        ev = evaluate_systems(
            human,
            datasets,
            reference,
            n_components=int(config.fgd["n_components"]),
            covariance_type=str(config.fgd["covariance_type"]),
            repeats=int(config.fgd["repeats"]),
            seed=int(config.fgd["seed"]),
            reference_description=ref_desc,
        )
        for name, res in ev.systems.items():
            if res.get("status") == "failed":
                systems[name] = {"kind": kinds[name], **res}
            else:
                systems[name] = {"status": "ok", "kind": kinds[name], **res}
        if systems.get("human", {}).get("status") == "ok":
            held = _held_out_half(config, human, reference)
            systems["human"]["fgd"] = held
            systems["human"]["n_units"] = held["parameters"]["n_generated"]
    sanity = _sanity(systems)

    questionnaire = None
    if config.questionnaire_files:
        with timer.stage("questionnaire statistics"):
            questionnaire = _questionnaire(config)

    figures: dict[str, str] = {}
    with timer.stage("figures"):
        figures = _figures(config, datasets, loss_logs, tmp)

    audit_links: dict[str, str] = {}
    if audits:
        from gesturedata.audit import write_audit

        with timer.stage("audits"):
            for name, ds in datasets.items():
                rel = f"audit/{name}.rrd"
                write_audit(ds.path, tmp / rel, robot=config.robot)
                audit_links[name] = rel

    order = ["human", "robot", *config.generators, "random"]
    systems = {n: systems[n] for n in order if n in systems}
    return {
        "generated_by": "gesturedata report",
        "config": config.to_dict(),
        "data": _data_summary(summary, human),
        "reference": ref_desc,
        "systems": systems,
        "fgd_sanity": sanity,
        "questionnaire": questionnaire,
        "parameters": ev.parameters,
        "figures": figures,
        "audits": audit_links,
        "timings_s": timer.times,
        "versions": _versions(),
    }


def _train(config: ReportConfig, gen: str, dataset: Path, model_dir: Path) -> Path:
    from gesturedata.generators.train import train

    return Path(
        train(
            dataset, gen, model_dir, seed=config.seed, params=config.generator_params.get(gen, {})
        )
    )


def _generate(config: ReportConfig, model: Path, out: Path) -> Path:
    from gesturedata.generators.train import generate

    return Path(generate(model, seconds=config.seconds, out=out, seed=config.seed))


def _training_log(model: Path) -> dict[str, list[float]]:
    """Loss curves from a model folder's ``model.json`` training log, when it has any."""
    meta_path = model / "model.json"
    if not meta_path.exists():
        return {}
    training = json.loads(meta_path.read_text(encoding="utf-8")).get("training", {}) or {}
    log = training.get("curves", {}) if isinstance(training, dict) else {}
    curves = {
        k: [float(x) for x in v]
        for k, v in log.items()
        if isinstance(v, list) and len(v) > 1 and all(isinstance(x, (int, float)) for x in v)
    }
    return curves


def _random_baseline(config: ReportConfig, human: Any, out: Path, seconds: float) -> Any:
    """Uniform random joint values within the robot's limits, as units played one after another."""
    from gesturedata.dataset import DatasetRecording, play_units, read_dataset, write_dataset
    from gesturedata.robots import get_robot

    units = human.units
    robot = get_robot(units.robot)
    lower, upper, _ = robot.limits(units.joints)
    n = int(np.ceil(seconds * units.rate_hz / units.unit_length))
    rng = np.random.default_rng(config.seed)
    values = rng.uniform(lower, upper, size=(n, units.unit_length, len(units.joints)))
    traj = play_units(
        values.astype(np.float32), rate_hz=units.rate_hz, joints=units.joints, robot=units.robot
    )
    rec = DatasetRecording(
        name="random",
        speaker="random",
        trajectory=traj,
        keypoints=None,
        source={"path": "", "sha256": "", "topic": None, "layout": None, "format": "generated",
                "frames": traj.n_frames, "generator": "uniform random within limits",
                "seed": config.seed},
    )  # fmt: skip
    write_dataset(
        out,
        [rec],
        unit_length=units.unit_length,
        stride=units.unit_length,
        params={"baseline": "uniform random within joint limits", "seed": config.seed},
        force=True,
    )
    return read_dataset(out)


def _held_out_half(config: ReportConfig, human: Any, reference: Any) -> dict[str, Any]:
    """FGD between two random halves of the human units (the floor any system is compared to)."""
    from gesturedata.metrics.gesture_distance import GMMPosteriorSpace, fgd

    x = human.units.flat().astype(np.float64)
    rng = np.random.default_rng(int(config.fgd["seed"]))
    perm = rng.permutation(x.shape[0])
    half = x.shape[0] // 2
    res = fgd(
        x[perm[:half]],
        x[perm[half:]],
        reference=reference.flat().astype(np.float64),
        space=GMMPosteriorSpace(
            n_components=int(config.fgd["n_components"]),
            covariance_type=str(config.fgd["covariance_type"]),
        ),
        repeats=int(config.fgd["repeats"]),
        seed=int(config.fgd["seed"]),
    )
    return {
        "mean": float(res.mean),
        "std": float(res.std),
        "values": [float(v) for v in res.values],
        "parameters": {**dict(res.parameters), "compared": "random half vs the other half of the "
                       "human units (split seeded by fgd.seed)"},
    }  # fmt: skip


def _sanity(systems: dict[str, dict[str, Any]]) -> dict[str, Any]:
    """FGD(held-out half) < FGD(gmm) < FGD(uniform random), when those systems ran."""
    vals = {
        n: systems[n]["fgd"]["mean"]
        for n in ("human", "gmm", "random")
        if systems.get(n, {}).get("status") == "ok"
    }
    names = [n for n in ("human", "gmm", "random") if n in vals]
    missing = [n for n in ("human", "gmm", "random") if n not in vals]
    holds = not missing and all(vals[a] < vals[b] for a, b in itertools.pairwise(names))
    labels = {"human": "held-out half of human", "gmm": "gmm", "random": "uniform random"}
    statement = " < ".join(f"FGD({labels[n]}) = {vals[n]:.4g}" for n in names)
    verdict = "holds" if holds else "DOES NOT HOLD"
    if missing:
        verdict = f"cannot be checked: {', '.join(missing)} did not run"
    return {
        "values": vals,
        "holds": holds,
        "missing": missing,
        "statement": f"{statement}: {verdict}",
    }


def _questionnaire(config: ReportConfig) -> dict[str, Any]:
    from gesturedata.metrics.stats.compare import compare_systems
    from gesturedata.metrics.stats.questionnaire import parse_scale, read_questionnaire

    table = read_questionnaire(list(config.questionnaire_files), scale=parse_scale(config.scale))
    a, b = config.questionnaire_systems
    correction: Literal["bonferroni", "holm"] = (
        "holm" if config.correction == "holm" else "bonferroni"
    )
    rep = compare_systems(table, a, b, alpha=config.alpha, correction=correction).to_dict()
    rep["systems"] = [a, b]
    rep["files"] = [str(p) for p in config.questionnaire_files]
    rep["note"] = _questionnaire_note(config)
    return rep


def _questionnaire_note(config: ReportConfig) -> str:
    """Say plainly when the ratings are the project's simulated example."""
    simulated = [p.name for p in config.questionnaire_files if "example" in p.name]
    if simulated:
        return (
            f"{', '.join(simulated)}: SIMULATED ratings written by `gesturedata demo` to show the "
            "table's shape; not data from people."
        )
    return ""


def _figures(
    config: ReportConfig, datasets: dict[str, Any], loss_logs: dict[str, dict[str, list[float]]],
    tmp: Path,
) -> dict[str, str]:  # fmt: skip
    from gesturedata.report import figures as fig
    from gesturedata.report.evaluate import concat_trajectories
    from gesturedata.robots import get_robot

    robot = get_robot(config.robot)
    trajs = {n: concat_trajectories(list(ds.trajectories().values())) for n, ds in datasets.items()}
    clouds, speeds = {}, {}
    for name, tr in trajs.items():
        pos = robot.forward_kinematics(tr.q, tr.joints)
        clouds[name] = {"LElbow": pos["LElbow"], "RElbow": pos["RElbow"]}
        seg = tr.segment_ids()
        same = seg[1:] == seg[:-1]
        dt = np.diff(tr.times)[same]
        v = [np.linalg.norm(np.diff(pos[h], axis=0)[same], axis=1) / dt for h in ("LHand", "RHand")]
        speeds[name] = np.concatenate(v)
    out = {
        "elbow_clouds": fig.elbow_clouds(clouds, tmp / "figures" / "elbow_clouds.png"),
        "joint_curves": fig.joint_curves(trajs, tmp / "figures" / "joint_curves.png"),
        "speed_histograms": fig.speed_histograms(speeds, tmp / "figures" / "speed_histograms.png"),
    }
    if loss_logs:
        out["loss_curves"] = fig.loss_curves(loss_logs, tmp / "figures" / "loss_curves.png")
    return {k: str(p.relative_to(tmp)) for k, p in out.items()}


def _data_summary(summary: Any, human: Any) -> dict[str, Any]:
    """The report's data section from the conversion summary and the dataset manifest."""
    from gesturedata.report.shape_table import shape_error_rows

    man = human.manifest
    per_rec = {r["name"]: r for r in man.get("recordings", [])}
    recs = []
    for src in man.get("sources", []):
        name = src.get("name", Path(src.get("path", "")).name)
        rec = per_rec.get(name, {})
        dropped = sum(int(st.get("dropped_frames", 0)) for st in rec.get("steps", []))
        recs.append(
            {
                "name": name,
                "speaker": src.get("speaker", name),
                "path": src.get("path", ""),
                "format": src.get("format", ""),
                "sha256": src.get("sha256", ""),
                "source_frames": int(src.get("frames", 0)),
                "frames": int(rec.get("frames", 0)),
                "segments": int(rec.get("segments", 0)),
                "units": int(rec.get("units", 0)),
                "dropped_frames": dropped,
            }
        )
    s = summary.to_dict() if hasattr(summary, "to_dict") else dict(summary)
    return {
        "recordings": recs,
        "frames": int(s.get("frames", 0)),
        "units": int(human.units.n_units),
        "rate_hz": float(human.units.rate_hz),
        "dropped_frames": int(s.get("dropped_frames", 0)),
        "clipped_frames": {k: int(v) for k, v in (s.get("clipped_frames") or {}).items()},
        "failures": [[f["path"], f["reason"]] for f in s.get("failures", [])],
        "skipped": [[f["path"], f["reason"]] for f in s.get("skipped", [])],
        "shape_error": shape_error_rows(man),  # issue 12: per recording and arm
    }


def _jsonable(obj: Any) -> Any:
    if isinstance(obj, dict):
        return {str(k): _jsonable(v) for k, v in obj.items()}
    if isinstance(obj, (list, tuple)):
        return [_jsonable(v) for v in obj]
    if isinstance(obj, np.generic):
        return _jsonable(obj.item())
    if isinstance(obj, np.ndarray):
        return _jsonable(obj.tolist())
    if isinstance(obj, float) and not np.isfinite(obj):
        return None
    if isinstance(obj, Path):
        return str(obj)
    return obj
