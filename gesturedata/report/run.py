"""``gesturedata report``: recordings → dataset → split → generators → evaluation → report.

Stages (each timed, the times stated in the report; see :mod:`gesturedata.report.stages`):
convert the recordings into the human dataset; split it (train / test,
:mod:`gesturedata.evaluation.split`); convert the recorded robot; the reference set; the
``human (units shuffled)`` control and the uniform-random baseline; train every generator on the
train part and sample it (a failing generator is reported and the others go on); evaluate
(:mod:`gesturedata.evaluation`: Tables 1 and 2, sanity battery, pairwise table, memorisation);
questionnaire statistics (Table 3); figures; rerun audits; render (a :class:`ReportDocument`
goes from the stages to the renderers).

Everything is written into a temporary folder inside the output folder and moved into place at
the end, so an interrupted run (Ctrl-C) leaves the previous report intact.
"""

from __future__ import annotations

import contextlib
import copy
import dataclasses
import json
import os
import platform
import shutil
import tempfile
import time
from collections.abc import Callable, Iterable, Iterator, Sequence
from dataclasses import dataclass, field
from importlib import metadata
from pathlib import Path
from typing import TYPE_CHECKING, Any, Literal, cast

import numpy as np

from gesturedata.errors import GestureDataError
from gesturedata.evaluation.cross_validation import CrossValidation, FoldEvaluator
from gesturedata.evaluation.document import (
    FoldRecord,
    MetricsDocument,
    PairwiseRow,
    ParametersRecord,
    PooledSanity,
    ProtocolRecord,
    ReferenceDescription,
    SpaceRecord,
    SystemRecord,
)
from gesturedata.evaluation.motion_scores import SystemMotion
from gesturedata.evaluation.split import Split
from gesturedata.report import stages
from gesturedata.report.config import ConfigRecord, ReportConfig
from gesturedata.report.data_summary import DataSummary, data_summary
from gesturedata.report.records import QuestionnaireRecord

if TYPE_CHECKING:
    from gesturedata.dataset import Dataset
    from gesturedata.dataset.conversion import ConvertSummary

__all__ = ["ReportDocument", "ReportResult", "run_report"]

ProgressFactory = Callable[[str, int], Callable[[int, int], None] | None]
"""``factory(description, total)`` → ``callback(done, total)`` (a progress bar) or None."""

_OUTPUTS = ("report.md", "report.html", "metrics.json", "figures", "tables", "audit", "work")


@dataclass
class ReportDocument:
    """The report's content, between ``run`` and ``render`` (``metrics.json`` is its
    :meth:`to_dict`).

    Attributes
    ----------
    config, data, reference
        The configuration, the data summary (recordings, frames, units), the reference set.
    protocol
        The split, ``matched_n``, transition, fit seeds, bootstrap, noise floors.
    systems
        Name → Table 1 measures, ``fgd`` (default space), ``fgd_spaces``, ``memorisation``.
    sanity, spaces, pairwise
        The sanity battery per space (passed in every fold), each space's description and
        diagnostics, the pooled pairwise table of the default space (empty when it fails).
    questionnaire
        Table 3 or None.
    parameters, figures, audits, timings_s, versions
        Units and frame, figure and audit paths, stage times (s), package versions.
    folds
        One entry per fold: the held-out speaker(s), each system's FGD per space, the fold's
        sanity battery and pairwise tables.
    pairwise_spaces
        The pooled pairwise table of every space fit to rank systems.
    """

    config: ConfigRecord
    data: DataSummary
    reference: ReferenceDescription
    protocol: ProtocolRecord
    systems: dict[str, SystemRecord]
    sanity: dict[str, PooledSanity]
    spaces: dict[str, SpaceRecord]
    pairwise: list[PairwiseRow]
    questionnaire: QuestionnaireRecord | None
    parameters: ParametersRecord
    figures: dict[str, str]
    audits: dict[str, str]
    timings_s: dict[str, float]
    versions: dict[str, str]
    gesturedata_version: str = ""
    tables: dict[str, str] = field(default_factory=dict)
    folds: list[FoldRecord] = field(default_factory=list)
    pairwise_spaces: dict[str, list[PairwiseRow]] = field(default_factory=dict)

    def to_dict(self) -> MetricsDocument:
        """The JSON document (``metrics.json``; a deep copy: sections in field order)."""
        doc: MetricsDocument = {
            "generated_by": "gesturedata report",
            "config": self.config,
            "data": self.data,
            "reference": self.reference,
            "protocol": self.protocol,
            "systems": self.systems,
            "sanity": self.sanity,
            "spaces": self.spaces,
            "pairwise": self.pairwise,
            "questionnaire": self.questionnaire,
            "parameters": self.parameters,
            "figures": self.figures,
            "audits": self.audits,
            "timings_s": self.timings_s,
            "versions": self.versions,
            "gesturedata_version": self.gesturedata_version,
            "tables": self.tables,
            "folds": self.folds,
            "pairwise_spaces": self.pairwise_spaces,
        }
        return copy.deepcopy(doc)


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
    document: MetricsDocument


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
    progress: ProgressFactory | None = None,
    map_fn: Callable[..., Iterable[Any]] = map,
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
    progress
        Progress bars for GAN epochs and the evaluation (the CLI passes tqdm bars on a
        terminal, None otherwise); folds run in worker processes print throttled lines on
        stderr instead (:mod:`gesturedata.report.progress`). None: nothing prints while a
        stage runs.
    map_fn
        ``map_fn(fn, tasks)`` for the evaluation's tasks (per-system measures, feature-space
        fits and bootstrap draws): the built-in :func:`map`, or an executor's ordered map
        (``--executor ray``); the numbers do not depend on it.
    """
    from gesturedata import __version__

    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    tmp = Path(tempfile.mkdtemp(prefix=".report-partial-", dir=out))
    try:
        document = _run_stages(
            config, tmp, say=say, audits=audits, progress=progress, map_fn=map_fn,
            final_root=out.resolve(),
        )  # fmt: skip
        document.gesturedata_version = __version__
        from gesturedata.report.render import write_html, write_markdown, write_tables

        document.tables = write_tables(document.to_dict(), tmp / "tables")
        from gesturedata.util.json_round import round_for_json

        # rates to 1e-9 Hz, times to 1 µs (as every JSON the CLI prints)
        doc = round_for_json(_jsonable(document.to_dict()))
        (tmp / "metrics.json").write_text(
            json.dumps(doc, indent=2, sort_keys=False, allow_nan=False) + "\n",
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
    config: ReportConfig,
    tmp: Path,
    *,
    say: Callable[[str], None],
    audits: bool,
    progress: ProgressFactory | None,
    map_fn: Callable[..., Iterable[Any]] = map,
    final_root: Path | None = None,
) -> ReportDocument:
    """The stages, written into ``tmp``; provenance names the paths under ``final_root`` that
    ``tmp``'s outputs will have once moved into place (default: ``tmp``'s own)."""
    from gesturedata.evaluation import load_reference_trajectories

    timer = _Timer(say)
    work = tmp / "work"
    ds_dir = work / "datasets"
    summary, human, folds = _human_and_folds(config, ds_dir, timer, say)
    robot_sys, failed = _robot_system(config, ds_dir, timer)
    with timer.stage("reference set"):
        ref_spec: Any = (
            config.reference if isinstance(config.reference, str) else list(config.reference)
        )
        reference, ref_desc = load_reference_trajectories(
            ref_spec, rate_hz=human.units.rate_hz, joints=human.units.joints,
            seed=config.fgd.seed,
        )  # fmt: skip
    evaluator = FoldEvaluator(reference, stages.evaluation_protocol(config), ref_desc)
    context = stages.FoldContext(
        config, work, robot_sys, evaluator, None if final_root is None else (tmp, final_root)
    )
    jobs = _fold_jobs(context, folds, ds_dir, live=progress is not None)
    evaluated = _run_folds(jobs, timer, say=say, progress=progress, map_fn=map_fn)
    pooled, runs = evaluated.document, [r.built for r in evaluated.folds]
    results = _pooled_systems(pooled["systems"], runs, jobs, failed)
    questionnaire = None
    if config.questionnaire_files:
        with timer.stage("questionnaire statistics"):
            questionnaire = _questionnaire(config)
    first = runs[0]
    with timer.stage("figures"):
        figs = stages.figures(
            config, first.systems, first.loss_logs, tmp, loss_groups=first.loss_groups
        )
    audit_links: dict[str, str] = {}
    if audits:
        with timer.stage("audits"):
            audit_links = _audits(config, first, ds_dir, tmp)
    order = ["human", stages.SHUFFLED, "robot", *config.generators, "random"]
    results = {n: results[n] for n in order if n in results}
    with timer.stage("speech-gesture synchrony"):
        from gesturedata.evaluation.synchrony_scores import add_synchrony

        add_synchrony(results, human, seed=config.fgd.seed)
    for gen in config.generators:
        if gen in results and results[gen].get("status") == "ok":
            results[gen]["trained_on_units"] = [r.received.get(gen, 0) for r in runs]
    return ReportDocument(
        config=config.to_dict(),
        data=data_summary(summary, human),
        reference=ref_desc,
        protocol=pooled["protocol"],
        systems=results,
        sanity=pooled["sanity"],
        spaces=pooled["spaces"],
        pairwise=pooled["pairwise"],
        questionnaire=questionnaire,
        parameters=pooled["parameters"],
        figures=figs,
        audits=audit_links,
        timings_s=timer.times,
        versions=_versions(),
        folds=pooled["folds"],
        pairwise_spaces=pooled["pairwise_spaces"],
    )


def _human_and_folds(
    config: ReportConfig, ds_dir: Path, timer: _Timer, say: Callable[[str], None]
) -> tuple[ConvertSummary, Dataset, list[Split]]:
    """The recordings converted into the human dataset (its conversion summary and the dataset
    read back) and its folds."""
    from gesturedata.dataset.folder import read_dataset
    from gesturedata.evaluation import make_folds

    with timer.stage("convert recordings"):
        summary = stages.convert_dataset(config, list(config.recordings), ds_dir / "human")
        human = read_dataset(ds_dir / "human", check_sources=True)
    with timer.stage("split"):
        folds = make_folds(human, config.split)
    if "fallback" in folds[0].description:
        say(f"[report] split: {folds[0].description['fallback']}")
    return summary, human, folds


def _robot_system(
    config: ReportConfig, ds_dir: Path, timer: _Timer
) -> tuple[SystemMotion | None, dict[str, stages.FailedSystem]]:
    """The recorded robot as a system (None without one), or its failure by name."""
    from gesturedata.dataset.folder import read_dataset
    from gesturedata.evaluation import system_from_dataset

    failed: dict[str, stages.FailedSystem] = {}
    if config.robot_recording is None:
        return None, failed
    with timer.stage("convert robot recording"):
        try:
            stages.convert_dataset(config, [config.robot_recording], ds_dir / "robot")
            robot = system_from_dataset(
                "robot", "recorded robot (/joint_states), as recorded",
                read_dataset(ds_dir / "robot"), transition=config.transition,
            )  # fmt: skip
            return robot, failed
        except GestureDataError as err:
            failed["robot"] = {"status": "failed", "kind": "recorded robot", "error": str(err)}
    return None, failed


def _fold_jobs(
    context: stages.FoldContext, folds: list[Split], ds_dir: Path, *, live: bool
) -> list[_FoldJob]:
    """One job per fold, with its tag (``" (fold k/n: test SPEAKER)"``, empty for one split)
    and its datasets folder."""
    jobs = []
    for k, fold in enumerate(folds):
        tag = "" if len(folds) == 1 else f" (fold {k + 1}/{len(folds)}: test " + ", ".join(
            fold.description["test_speakers"]) + ")"  # fmt: skip
        fold_dir = (
            ds_dir if len(folds) == 1 else context.work / "folds" / f"fold_{k + 1}" / "datasets"
        )
        jobs.append(_FoldJob(context, fold, fold_dir, tag, live=live))
    return jobs


def _run_folds(
    jobs: list[_FoldJob],
    timer: _Timer,
    *,
    say: Callable[[str], None],
    progress: ProgressFactory | None,
    map_fn: Callable[..., Iterable[Any]],
) -> CrossValidation[stages.FoldRun]:
    """Every fold, pooled (:func:`~gesturedata.evaluation.evaluate_cross_validated`): in worker
    processes when there are cores for it and the evaluation's map is the built-in one,
    otherwise here one after another (feature spaces fitted once)."""
    from gesturedata.evaluation import evaluate_cross_validated
    from gesturedata.evaluation.spaces import runtime_registered

    protocol = jobs[0].context.evaluator.protocol
    workers = min(len(jobs), os.cpu_count() or 1, _MAX_FOLD_WORKERS)
    # spaces registered at run time (register_space) exist in this process only
    local_only = set(jobs[0].context.config.fgd.spaces) & set(runtime_registered())
    if workers > 1 and map_fn is map and not local_only:
        # folds are independent (own train part, generators, seeds): a process each, as many at
        # once as there are cores; the numbers are those of running them one after another.
        # Spawned, not forked: polars and torch threads already ran in this process
        from gesturedata.executors import LocalExecutor

        pool = LocalExecutor(workers=workers, start_method="spawn")

        def in_workers(
            fn: Callable[[_FoldJob], stages.FoldRun], folds: Sequence[_FoldJob]
        ) -> Iterator[stages.FoldRun]:
            with timer.stage(f"{len(folds)} folds, {workers} at a time"):
                for run in pool.map(fn, folds):
                    for line in run.lines:
                        say(line)
                    timer.times.update(run.times)
                    yield run

        return evaluate_cross_validated(jobs, _run_fold_job, protocol, map_folds=in_workers)
    hooks = stages.FoldHooks(
        timer=timer, say=say, progress=progress, map_fn=map_fn, bar=_bar_wrapper(progress),
        fit_cache={},
    )  # fmt: skip

    def here(job: _FoldJob) -> stages.FoldRun:
        return stages.run_fold(job.context, job.fold, job.fold_dir, tag=job.tag, hooks=hooks)

    return evaluate_cross_validated(jobs, here, protocol)


def _pooled_systems(
    pooled: dict[str, SystemRecord],
    runs: list[stages.FoldSystems],
    jobs: list[_FoldJob],
    failed: dict[str, stages.FailedSystem],
) -> dict[str, SystemRecord]:
    """The pooled systems, with the human row named for folds and the generators that failed in
    any fold (and the recorded robot, when it failed) marked failed."""
    results = dict(pooled)
    if "human" in results and len(runs) > 1:
        results["human"]["kind"] = (
            "human, other speakers (the train part of each fold), as recorded"
        )
    for r, job in zip(runs, jobs, strict=True):
        for gen, why in r.failed.items():
            # a generator that failed in any fold has no score over all speakers: failed
            if gen not in results or results[gen].get("status") != "failed":
                where = job.tag.strip(" ()") or "the split"
                results[gen] = _failed(why, f"{where}: {why['error']}")
    results.update({k: _failed(v, v["error"]) for k, v in failed.items() if k not in results})
    return results


def _failed(why: stages.FailedSystem, error: str) -> SystemRecord:
    """A system's entry of ``systems`` when it could not be scored."""
    return {"status": why["status"], "kind": why["kind"], "error": error}


def _audits(
    config: ReportConfig, first: stages.FoldSystems, ds_dir: Path, tmp: Path
) -> dict[str, str]:
    """A rerun audit per system of the first fold; the people as recorded (their 3-D keypoints
    beside the robot's retargeted motion): the train part of a split keeps joints only, so the
    whole human dataset is shown."""
    from gesturedata.audit import write_audit

    links: dict[str, str] = {}
    rel = "audit/human_recordings.rrd"
    write_audit(ds_dir / "human", tmp / rel, robot=config.robot)
    links["human"] = rel
    for name, folder in first.folders.items():
        if name == "human":
            continue
        if name in first.systems and (folder / "manifest.json").exists():
            rel = f"audit/{folder.name}.rrd"
            write_audit(folder, tmp / rel, robot=config.robot)
            links[name] = rel
    return links


_MAX_FOLD_WORKERS = 4
"""At most this many folds run at once (each holds its generators and a GAN in memory)."""


@dataclass(frozen=True, eq=False)
class _FoldJob:
    """What one fold needs (picklable: it runs in a worker process)."""

    context: stages.FoldContext
    fold: Split
    fold_dir: Path
    tag: str
    live: bool = False
    """Print stage and progress lines on stderr as they happen (the caller asked for progress:
    a terminal); otherwise the lines come back with the fold and nothing prints meanwhile."""


def _run_fold_job(job: _FoldJob) -> stages.FoldRun:
    """One fold in a worker: its run, with its stage timings and its progress lines (none when
    they were printed live)."""
    from gesturedata.report.progress import LineProgress, print_line

    lines: list[str] = []
    say: Callable[[str], None] = print_line if job.live else lines.append
    progress: ProgressFactory | None = LineProgress(job.tag) if job.live else None
    timer = _Timer(say)
    hooks = stages.FoldHooks(
        timer=timer, say=say, progress=progress, map_fn=map, bar=_bar_wrapper(progress),
        fit_cache={},
    )  # fmt: skip
    run = stages.run_fold(job.context, job.fold, job.fold_dir, tag=job.tag, hooks=hooks)
    return dataclasses.replace(run, times=dict(timer.times), lines=tuple(lines))


def _bar_wrapper(progress: ProgressFactory | None) -> Any:
    """``progress(iterable, desc, total)`` for the evaluation, from a bar factory."""

    def wrap(items: Any, desc: str, total: int) -> Any:
        cb = progress(desc, total) if progress else None
        for i, item in enumerate(items):
            if cb is not None:
                cb(i + 1, total)
            yield item

    return wrap


def _questionnaire(config: ReportConfig) -> QuestionnaireRecord:
    from gesturedata.metrics.stats.compare import compare_systems
    from gesturedata.metrics.stats.questionnaire import parse_scale, read_questionnaire

    table = read_questionnaire(list(config.questionnaire_files), scale=parse_scale(config.scale))
    a, b = config.questionnaire_systems
    correction: Literal["bonferroni", "holm"] = (
        "holm" if config.correction == "holm" else "bonferroni"
    )
    # StatsReport.to_dict's keys, which QuestionnaireRecord names (with the three set below)
    rep = cast(
        QuestionnaireRecord,
        compare_systems(table, a, b, alpha=config.alpha, correction=correction).to_dict(),
    )
    rep["systems"] = [a, b]
    rep["files"] = [str(p) for p in config.questionnaire_files]
    rep["note"] = _questionnaire_note(config)
    return rep


def _questionnaire_note(config: ReportConfig) -> str:
    """Say plainly when the ratings are declared simulated (``[questionnaire] simulated = true``);
    nothing is guessed from file names."""
    if config.questionnaire_simulated:
        names = ", ".join(p.name for p in config.questionnaire_files)
        return (
            f"{names}: SIMULATED ratings (declared in the configuration, [questionnaire] "
            "simulated = true) to show the table's shape; not data from people."
        )
    return ""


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
