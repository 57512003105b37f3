"""The report's stages between the recordings and the evaluation: datasets, the split, the
generators (trained on the train part only), the control rows and baselines, and figures.

Each stage is a function of the configuration and the previous stages' outputs; ``run.py`` times
them and assembles the report document.
"""

from __future__ import annotations

import json
import traceback
from collections.abc import Callable, Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, TypedDict

import numpy as np

from gesturedata.evaluation.cross_validation import FoldEvaluation, FoldEvaluator
from gesturedata.evaluation.document import SplitDescription
from gesturedata.evaluation.evaluate import EvaluationResult, Protocol
from gesturedata.evaluation.motion_scores import SystemMotion
from gesturedata.evaluation.provenance import TrainedOn
from gesturedata.evaluation.space_runs import FitCache
from gesturedata.evaluation.split import Split, write_part
from gesturedata.evaluation.systems import system_from_dataset
from gesturedata.report.config import ReportConfig

__all__ = [
    "FailedSystem",
    "FoldContext",
    "FoldHooks",
    "FoldRun",
    "FoldSystems",
    "GeneratorRun",
    "control_rows",
    "convert_dataset",
    "evaluation_protocol",
    "figures",
    "final_path",
    "run_fold",
    "train_and_generate",
]

SHUFFLED = "human (units shuffled)"
"""Name of the control row: human train units in random order, played like a generator's."""

ProgressFactory = Callable[[str, int], Callable[[int, int], None] | None]

_EARLIER = "earlier in time"
"""In the human row's description of a by-time split (the figures name the row by it)."""


@dataclass
class GeneratorRun:
    """What training and sampling one generator gave."""

    name: str
    dataset: Any = None
    error: str | None = None
    curves: dict[str, list[float]] = field(default_factory=dict)
    received_units: int = 0
    curve_groups: dict[str, list[str]] = field(default_factory=dict)


def convert_dataset(config: ReportConfig, paths: list[Path], out: Path) -> Any:
    """``convert`` with the report's dataset parameters."""
    from gesturedata.dataset.conversion import convert
    from gesturedata.dataset.convert_options import ConvertOptions
    from gesturedata.retarget import RetargetParams

    options = ConvertOptions(
        robot=config.robot, rate_hz=config.rate_hz, unit_length=config.unit_length,
        stride=config.stride, fps=config.fps,
        retarget=RetargetParams(velocity_plan=config.velocity == "plan"),
    )  # fmt: skip
    return convert(paths, out, options, force=True)


Moved = tuple[Path, Path] | None
"""``(temporary root, final root)``: the report writes into a temporary folder and moves it into
place at the end; paths recorded in provenance are the final ones (:func:`final_path`)."""


def final_path(path: Path, moved: Moved) -> Path:
    """Where ``path`` will be once the temporary folder is moved into place (``path`` itself
    when nothing moves or it lies outside the temporary folder)."""
    if moved is None:
        return path
    tmp, final = moved
    try:
        return final / path.relative_to(tmp)
    except ValueError:
        return path


def train_and_generate(
    config: ReportConfig,
    gen: str,
    train_dataset: Path,
    work: Path,
    *,
    progress: ProgressFactory | None = None,
    out_dir: Path | None = None,
    moved: Moved = None,
) -> GeneratorRun:
    """Train generator ``gen`` on the train part of the split and sample ``config.seconds``.

    A generator that fails in any way is reported (the traceback goes to ``work/logs``), not
    raised, so the others go on. The model and the generated dataset record the final paths of
    the training dataset and of the model (``moved``), never the temporary folder's.
    """
    from gesturedata.dataset import read_dataset
    from gesturedata.generators.train import generate, train

    try:
        cb = progress(f"train {gen}", 0) if progress else None
        model = Path(
            train(
                train_dataset, gen, work / "models" / gen, seed=config.seed,
                params=config.generator_params.get(gen, {}), force=True, progress=cb,
                dataset_recorded_as=final_path(train_dataset, moved),
            )
        )  # fmt: skip
        out = out_dir or work / "datasets" / gen
        generate(
            model, seconds=config.seconds, out=out, seed=config.seed, force=True,
            model_recorded_as=final_path(model, moved),
        )  # fmt: skip
        meta: _ModelJson = json.loads((model / "model.json").read_text(encoding="utf-8"))
        return GeneratorRun(
            gen,
            # its sources are named by their final paths (``moved``), which exist only once the
            # report is in place, or hold the previous report's model (a GAN's differs run to
            # run): there is nothing to check them against yet
            dataset=read_dataset(out, check_sources=moved is None),
            curves=_curves(meta),
            received_units=int(meta.get("dataset", {}).get("n_units", 0)),
            curve_groups=_curve_groups(meta),
        )
    except Exception as err:  # a plug-in may fail in any way: report it, go on with the others
        (work / "logs").mkdir(parents=True, exist_ok=True)
        (work / "logs" / f"{gen}.log").write_text(traceback.format_exc(), encoding="utf-8")
        return GeneratorRun(gen, error=f"{type(err).__name__}: {err}")


class _Training(TypedDict, total=False):
    """``training`` of a model's ``model.json``: its curves (name → one value per epoch) and
    how to group them into panels (y label → curve names)."""

    curves: dict[str, list[float]]
    curve_groups: dict[str, list[str]]


class _ModelJson(TypedDict, total=False):
    """What the report reads of a model's ``model.json`` (:mod:`gesturedata.generators.train`
    writes it; read back from JSON, so each value is checked before use)."""

    training: _Training
    dataset: TrainedOn


def _curves(meta: _ModelJson) -> dict[str, list[float]]:
    training = meta.get("training")
    log = training.get("curves", {}) if isinstance(training, dict) else {}
    return {
        k: [float(x) for x in v]
        for k, v in log.items()
        if isinstance(v, list) and len(v) > 1 and all(isinstance(x, (int, float)) for x in v)
    }


def _curve_groups(meta: _ModelJson) -> dict[str, list[str]]:
    """A model's ``training.curve_groups``: panel y label → curve names (the GAN's losses, in
    nats, apart from D's mean output, a probability)."""
    training = meta.get("training")
    groups = training.get("curve_groups", {}) if isinstance(training, dict) else {}
    if not isinstance(groups, dict):
        return {}
    return {str(k): [str(c) for c in v] for k, v in groups.items() if isinstance(v, list)}


def control_rows(config: ReportConfig, split: Split, ds_dir: Path) -> dict[str, SystemMotion]:
    """The ``human (units shuffled)`` control and the uniform-random baseline as systems.

    The shuffled row holds every train unit once, in the order
    ``default_rng(config.seed).permutation``, played by the same function as every generator's
    units (:func:`~gesturedata.evaluation.played_system`): the units themselves, so its jerk
    within units is the human's; the random baseline is ``ceil(seconds · rate / L)`` units
    uniform within the position limits, seeded by ``config.seed``. Both are also written as
    datasets (for the audits).
    """
    from gesturedata.evaluation.systems import (
        played_system,
        random_units,
        shuffled_units,
        write_units_dataset,
    )

    u = split.train_units
    rate, joints, robot = float(u.rate_hz), tuple(u.joints), str(u.robot)
    n = int(np.ceil(config.seconds * u.rate_hz / u.unit_length - 1e-9))
    out: dict[str, SystemMotion] = {}
    for name, kind, units, params in (
        (SHUFFLED, "human train units in random order, played like a generator's",
         shuffled_units(split, config.seed),
         {"control": "human train units, shuffled", "seed": config.seed}),
        ("random", "uniform random joint values within the limits (baseline)",
         random_units(u, n, config.seed),
         {"baseline": "uniform random joint values within the limits", "seed": config.seed}),
    ):  # fmt: skip
        folder = ds_dir / ("human_shuffled" if name == SHUFFLED else name)
        write_units_dataset(
            folder, units, name=name.split(" ")[0], params=params, rate_hz=rate, joints=joints,
            robot=robot,
        )  # fmt: skip
        out[name] = played_system(
            name, kind, units, rate_hz=rate, joints=joints, robot=robot,
            transition=config.transition,
        )  # fmt: skip
    return out


class FailedSystem(TypedDict):
    """A system that could not be scored: ``status`` ``failed``, what it is, and why."""

    status: str
    kind: str
    error: str


@dataclass
class FoldSystems:
    """What one fold of the report built: its split, systems, where their datasets are, the
    generators that failed, and each generator's training units and curves."""

    split: Split
    systems: dict[str, SystemMotion]
    folders: dict[str, Path]
    failed: dict[str, FailedSystem] = field(default_factory=dict)
    loss_logs: dict[str, dict[str, list[float]]] = field(default_factory=dict)
    received: dict[str, int] = field(default_factory=dict)
    loss_groups: dict[str, dict[str, list[str]]] = field(default_factory=dict)


@dataclass(frozen=True, eq=False)
class FoldRun:
    """One fold of the report: what it built and its evaluation (an
    :class:`~gesturedata.evaluation.EvaluatedFold`); from a worker process, also its stage
    times and the progress lines it did not print.

    Attributes
    ----------
    built
        The fold's systems and datasets.
    evaluation
        The fold's systems scored (:class:`~gesturedata.evaluation.FoldEvaluator`).
    times
        Stage name → seconds, of a fold run in a worker (empty when the caller's timer has them).
    lines
        Progress lines to print, of a fold run in a worker that did not print them live.
    """

    built: FoldSystems
    evaluation: FoldEvaluation
    times: Mapping[str, float] = field(default_factory=dict)
    lines: tuple[str, ...] = ()

    @property
    def description(self) -> SplitDescription:
        """The fold's split description."""
        return self.evaluation.description

    @property
    def result(self) -> EvaluationResult:
        """The fold's evaluation."""
        return self.evaluation.result


@dataclass(frozen=True, eq=False)
class FoldContext:
    """What every fold of a report shares (picklable: a fold may run in a worker process).

    Attributes
    ----------
    config
        The report configuration.
    work
        The report's work folder (the recorded robot's dataset is ``work/datasets/robot``).
    robot
        The recorded robot as a system, or None.
    evaluator
        Scores a fold's systems (the reference set, where it came from, the protocol).
    moved
        See :func:`final_path`.
    """

    config: ReportConfig
    work: Path
    robot: SystemMotion | None
    evaluator: FoldEvaluator
    moved: Moved = None


@dataclass(frozen=True, eq=False)
class FoldHooks:
    """How one fold reports and runs its work.

    Attributes
    ----------
    timer
        Times the stages (``timer.stage(name)``, a context manager).
    say
        Called with a line per event (a failed generator).
    progress
        Progress bars for GAN epochs, or None.
    map_fn, bar
        The evaluation's ``map_fn`` and ``progress`` (:func:`~gesturedata.evaluation.
        evaluate_systems`).
    fit_cache
        Feature spaces fitted by earlier folds, or None.
    """

    timer: Any
    say: Callable[[str], None]
    progress: ProgressFactory | None
    map_fn: Callable[..., Any]
    bar: Any
    fit_cache: FitCache | None = None


def run_fold(
    context: FoldContext, split: Split, ds_dir: Path, *, tag: str, hooks: FoldHooks
) -> FoldRun:
    """Train part, controls, generators (trained on this fold's train part) and the evaluation
    of one fold (``hooks.fit_cache``: feature spaces fitted by earlier folds, see
    :func:`~gesturedata.evaluation.evaluate_systems`; ``context.moved``: see
    :func:`final_path`)."""
    config, timer = context.config, hooks.timer
    with timer.stage(f"train part and controls{tag}"):
        train_path = write_part(
            split, "train", ds_dir / "human_train", unit_length=config.unit_length,
            stride=config.stride,
        )  # fmt: skip
        controls = control_rows(config, split, ds_dir)
    systems = {"human": _human_row(split)}
    if context.robot is not None:
        systems["robot"] = context.robot
    folders = {"human": ds_dir / "human_train", "robot": context.work / "datasets" / "robot",
               SHUFFLED: ds_dir / "human_shuffled", "random": ds_dir / "random"}  # fmt: skip
    run = FoldSystems(split, systems, folders)
    for gen in config.generators:
        with timer.stage(f"train and generate {gen}{tag}"):
            res = train_and_generate(
                config, gen, train_path, ds_dir.parent, progress=hooks.progress,
                out_dir=ds_dir / gen, moved=context.moved,
            )  # fmt: skip
        _add_generator(run, res, ds_dir, tag, hooks.say, config.transition)
    systems.update(controls)
    with timer.stage(f"evaluate{tag}"):
        evaluation = context.evaluator(
            split, systems, progress=hooks.bar, map_fn=hooks.map_fn, fit_cache=hooks.fit_cache
        )
    return FoldRun(run, evaluation)


def _human_row(split: Split) -> SystemMotion:
    """The human train part as the real-data row, named by which humans it holds."""
    from gesturedata.evaluation import continuous_system

    speakers = ", ".join(split.description.get("train_speakers", []))
    who = (
        f"human, the same speakers ({speakers}) {_EARLIER}"
        if split.description.get("method") == "by-time"
        else f"human, other speakers ({speakers})"
    )
    return continuous_system(
        "human", f"{who}: the train part, as recorded", split.train, split.train_units
    )


def _add_generator(
    run: FoldSystems,
    res: GeneratorRun,
    ds_dir: Path,
    tag: str,
    say: Callable[[str], None],
    transition: str,
) -> None:
    """A generator's system, folder, units and curves into ``run`` (or its failure)."""
    gen = res.name
    if res.error is not None:
        run.failed[gen] = {"status": "failed", "kind": f"generator '{gen}'", "error": res.error}
        say(f"[report] generator {gen} failed{tag}: {res.error}")
        return
    run.systems[gen] = system_from_dataset(
        gen, f"generator '{gen}' (trained on the other speakers)", res.dataset,
        transition=transition,
    )  # fmt: skip
    run.folders[gen] = ds_dir / gen
    run.received[gen] = res.received_units
    if res.curves:
        run.loss_logs[gen] = res.curves
        if res.curve_groups:
            run.loss_groups[gen] = res.curve_groups


def evaluation_protocol(config: ReportConfig) -> Protocol:
    """The :class:`~gesturedata.evaluation.Protocol` of a report configuration."""
    return config.fgd.protocol(config.transition)


def figures(
    config: ReportConfig,
    systems: dict[str, SystemMotion],
    loss_logs: dict[str, dict[str, list[float]]],
    tmp: Path,
    *,
    loss_groups: dict[str, dict[str, list[str]]] | None = None,
) -> dict[str, str]:
    """The report's figures (elbow clouds, joint curves, hand speeds, training curves, one
    panel per curve group of ``loss_groups``)."""
    from gesturedata.evaluation.reference import concat_trajectories
    from gesturedata.report import figures as fig
    from gesturedata.robots import get_robot

    robot = get_robot(config.robot)
    # panels are named as the tables name them: which humans the human row is
    trajs = {_panel_name(n, s): concat_trajectories(list(s.trajectories))
             for n, s in systems.items()}  # fmt: skip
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
        out["loss_curves"] = fig.loss_curves(
            loss_logs, tmp / "figures" / "loss_curves.png", groups=loss_groups
        )
    return {k: str(p.relative_to(tmp)) for k, p in out.items()}


def _panel_name(name: str, system: SystemMotion) -> str:
    from gesturedata.report.wording import HUMAN_EARLIER, HUMAN_OTHER_SPEAKERS

    if name != "human":
        return name
    return HUMAN_EARLIER if _EARLIER in system.kind else HUMAN_OTHER_SPEAKERS
