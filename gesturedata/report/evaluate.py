"""Evaluate gesture systems against real data: the seed's Tables 1 and 2.

For each system (a dataset folder of robot motion): the motion battery (jerk and path length of the
hands and elbows from forward kinematics, angular jerk of the head) and the Fréchet Gesture
Distance of its units to the real data's units, in the posterior space of a Gaussian mixture
fitted on an independent reference set of robot animations (seed 000, section 4.1).

References
----------
Zabala et al., "Modeling and evaluating beat gestures for social robots", section 4.1, Tables 1–2.
"""

from __future__ import annotations

import tempfile
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import Any

import numpy as np

from gesturedata._files import sha256_path
from gesturedata.errors import GestureDataError, MetricsError
from gesturedata.trajectory import select_joints
from gesturedata.types import JointTrajectory, UnitSet

__all__ = [
    "EvaluationResult",
    "concat_trajectories",
    "evaluate_systems",
    "load_reference_units",
]

EFFECTORS = ("LHand", "RHand", "LElbow", "RElbow")


@dataclass(frozen=True)
class EvaluationResult:
    """Tables 1 and 2 for every system, with the parameters that produced them.

    Attributes
    ----------
    systems
        NAME → ``{"effectors": {LHand|RHand|LElbow|RElbow: {"jerk", "path_length",
        "path_length_per_min", ...}}, "head": {"pitch_jerk", "yaw_jerk"}, "duration_s",
        "fgd": {"mean", "std", "values", ...}}``.
    parameters
        Units, frame, hand point, K, covariance type, unit length, repeats, seeds, input hashes.
    """

    systems: dict[str, dict[str, Any]]
    parameters: dict[str, Any] = field(default_factory=dict)

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready view with the keys documented above."""
        return {"systems": self.systems, "parameters": self.parameters}


def concat_trajectories(trajs: Sequence[JointTrajectory]) -> JointTrajectory:
    """Join trajectories one after another, each keeping its own segments (never differenced
    across a join): times are shifted so they increase, segment ids renumbered."""
    if not trajs:
        raise MetricsError("no trajectories to evaluate")
    joints = trajs[0].joints
    times, qs, segs, clips = [], [], [], []
    offset, next_seg = 0.0, 0
    for tr in trajs:
        tr = tr if tr.joints == joints else select_joints(tr, joints)
        if tr.n_frames == 0:
            continue
        t = tr.times - tr.times[0] + offset
        seg = tr.segment_ids()
        _, inverse = np.unique(seg, return_inverse=True)
        times.append(t)
        qs.append(tr.q)
        segs.append(inverse.astype(np.int32) + next_seg)
        clips.append(tr.clipped if tr.clipped is not None else np.zeros(tr.q.shape, dtype=bool))
        next_seg = int(segs[-1].max()) + 1
        step = float(np.median(np.diff(tr.times))) if tr.n_frames > 1 else 1.0
        offset = float(t[-1]) + step
    if not times:
        raise MetricsError("every trajectory to evaluate is empty (0 frames)")
    return replace(
        trajs[0],
        times=np.concatenate(times),
        q=np.concatenate(qs),
        segments=np.concatenate(segs),
        clipped=np.concatenate(clips),
        start_ns=0,
    )


def load_reference_units(
    spec: str | Sequence[str | Path],
    *,
    rate_hz: float,
    unit_length: int,
    joints: tuple[str, ...],
    stride: int = 1,
    seed: int = 0,
) -> tuple[UnitSet, dict[str, Any]]:
    """Units of movement of the reference set the FGD's mixture is fitted on.

    Parameters
    ----------
    spec
        ``"builtin"`` (the project's designed gesture library, see
        :mod:`gesturedata.reference_library`), a dataset folder, or animation files / folders
        (``.qianim``, ``.xar``, Choregraphe ``.py``).
    rate_hz
        Rate the animations are resampled to (the evaluated datasets' rate), Hz.
    unit_length
        Poses per unit (the evaluated datasets' unit length).
    joints
        Joints of the evaluated datasets; a reference animation that does not move one of them
        holds Pepper's rest value for it (stated in the returned description).
    stride
        Stride of the reference units (1: every window, the most units from a small library).
    seed
        Seed of the built-in library's variants.

    Returns
    -------
    (UnitSet, dict)
        The units and a description (source, files and their hashes, frames, units, filled joints).
    """
    from gesturedata.animations import read_reference_set
    from gesturedata.dataset import cut_units, read_dataset
    from gesturedata.reference_library import REST_POSE_DEG, write_reference_library

    rest = {
        k: (v if k.endswith("Hand") else float(np.deg2rad(v))) for k, v in REST_POSE_DEG.items()
    }
    if (
        isinstance(spec, (str, Path))
        and str(spec) != "builtin"
        and Path(spec).is_dir()
        and (Path(spec) / "manifest.json").exists()
    ):
        ds = read_dataset(spec, check_sources=False)
        trajs = list(ds.trajectories().values())
        desc: dict[str, Any] = {"source": str(spec), "kind": "dataset", "sha256": sha256_path(spec)}
    else:
        with tempfile.TemporaryDirectory(prefix="gesturedata-reference-") as tmp:
            if str(spec) == "builtin":
                files = write_reference_library(Path(tmp) / "library", seed=seed)
                desc = {"source": "builtin", "kind": "designed library", "seed": seed}
            else:
                items = [spec] if isinstance(spec, (str, Path)) else list(spec)
                files = [Path(p) for p in items]
                desc = {"source": [str(p) for p in files], "kind": "animations"}
            trajs = read_reference_set(files, rate_hz=rate_hz)
            desc["files"] = len(trajs)
            desc["sha256"] = {Path(t.provenance.file).name: t.provenance.sha256 for t in trajs}
    if not trajs:
        raise MetricsError(
            f"the reference set {desc.get('source')} holds no animation; point it at .qianim, "
            ".xar or Choregraphe .py files, or a dataset folder",
            field="reference",
        )
    filled = sorted({j for t in trajs for j in joints if j not in t.joints})
    trajs = [select_joints(t, joints, fill=rest) for t in trajs]
    unit_sets = [cut_units(t, length=unit_length, stride=stride, joints=joints)[0] for t in trajs]
    if not any(u.n_units for u in unit_sets):
        raise MetricsError(
            f"no reference animation of {desc.get('source')} is {unit_length} frames long at "
            f"{rate_hz:g} Hz; use longer animations or a shorter unit length",
            field="reference",
        )
    units = np.concatenate([u.units for u in unit_sets if u.n_units], axis=0)
    import polars as pl

    index = pl.DataFrame(
        {
            "unit_id": np.arange(units.shape[0]),
            "recording": [
                Path(t.provenance.file).stem
                for t, u in zip(trajs, unit_sets, strict=True)
                for _ in range(u.n_units)
            ],
        }
    )
    desc.update(
        frames=int(sum(t.n_frames for t in trajs)),
        units=int(units.shape[0]),
        unit_stride=stride,
        filled_joints=filled,
    )
    return UnitSet(units, joints, trajs[0].robot or "pepper", rate_hz, index), desc


def evaluate_systems(
    real: Any,
    systems: Mapping[str, Any],
    reference: UnitSet,
    *,
    n_components: int = 16,
    covariance_type: str = "full",
    repeats: int = 10,
    seed: int = 0,
    reference_description: Mapping[str, Any] | None = None,
) -> EvaluationResult:
    """Tables 1 and 2 for each system against the real data.

    Parameters
    ----------
    real
        The real (human, retargeted) :class:`~gesturedata.dataset.Dataset`.
    systems
        NAME → :class:`~gesturedata.dataset.Dataset` of the system's motion (the real data may be
        one of them, e.g. ``"human"``).
    reference
        Reference units (independent robot animations), same joints and unit length as ``real``.
    n_components, covariance_type
        The feature space's Gaussian mixture.
    repeats, seed
        FGD repetitions and the seed they derive from.
    reference_description
        Where the reference came from (recorded in the parameters).
    """
    from gesturedata.metrics.gesture_distance import GMMPosteriorSpace

    real_units: UnitSet = real.units
    if reference.joints != real_units.joints:
        missing = [j for j in real_units.joints if j not in reference.joints]
        raise MetricsError(
            f"the reference set's joints differ from the real dataset's; missing {missing}",
            field="joints",
            value=missing,
        )
    if reference.unit_length != real_units.unit_length:
        raise MetricsError(
            f"reference units have {reference.unit_length} poses, the real dataset's "
            f"{real_units.unit_length}; cut the reference with the same unit length",
            field="unit_length",
        )
    space = GMMPosteriorSpace(n_components=n_components, covariance_type=covariance_type)
    results: dict[str, dict[str, Any]] = {}
    hashes: dict[str, str] = {"real": sha256_path(Path(real.path) / "units.parquet")}
    for name, ds in systems.items():
        try:
            results[name] = _evaluate_one(name, ds, real_units, reference, space, repeats, seed)
        except GestureDataError as err:
            # one system's bad data must not sink the others: report it and go on
            results[name] = {"status": "failed", "error": f"{type(err).__name__}: {err}"}
            continue
        hashes[name] = sha256_path(Path(ds.path) / "units.parquet")
    parameters = {
        "units": {"jerk": "m/s^3", "path_length": "m", "head_jerk": "rad/s^3", "fgd": "1"},
        "frame": "torso",
        "rate_hz": real_units.rate_hz,
        "unit_length": real_units.unit_length,
        "joints": list(real_units.joints),
        "fgd": {
            "space": "GMM posteriors (sum-to-zero projection)",
            "n_components": n_components,
            "covariance_type": covariance_type,
            "repeats": repeats,
            "seed": seed,
            "reference": dict(reference_description or {}),
            "n_reference_units": reference.n_units,
        },
        "input_sha256": hashes,
    }
    return EvaluationResult(results, parameters)


def _evaluate_one(
    name: str,
    ds: Any,
    real_units: UnitSet,
    reference: UnitSet,
    space: Any,
    repeats: int,
    seed: int,
) -> dict[str, Any]:
    """Table 1 measures and the FGD of one system."""
    from gesturedata.metrics._battery import motion_battery
    from gesturedata.metrics.gesture_distance import fgd

    units: UnitSet = ds.units
    if units.joints != real_units.joints:
        raise MetricsError(
            f"system {name!r} has joints {list(units.joints)}, the real data "
            f"{list(real_units.joints)}",
            field="joints",
        )
    if units.n_units < 2:
        raise MetricsError(
            f"system {name!r} has {units.n_units} unit(s); the FGD needs at least 2",
            field="units",
        )
    traj = concat_trajectories(list(ds.trajectories().values()))
    battery = motion_battery(traj).to_dict()
    res = fgd(
        real_units.flat().astype(np.float64),
        units.flat().astype(np.float64),
        reference=reference.flat().astype(np.float64),
        space=space,
        repeats=repeats,
        seed=seed,
    )
    battery["fgd"] = {
        "mean": float(res.mean),
        "std": float(res.std),
        "values": [float(v) for v in res.values],
        "parameters": dict(res.parameters),
    }
    battery["n_units"] = units.n_units
    return battery
