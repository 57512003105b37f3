"""The reference set the feature spaces are fitted on, and joining trajectories.

The reference set is independent robot animations (the project's designed library, Choregraphe
files, or a dataset folder); it plays the role of Inception's training set in FID (Zabala et al.,
section 4.1). It is read once per process and cached by its description.

References
----------
Zabala et al., "Modeling and evaluating beat gestures for social robots", section 4.1, Tables 1–2.
"""

from __future__ import annotations

import tempfile
from collections.abc import Sequence
from dataclasses import replace
from pathlib import Path

import numpy as np

from gesturedata.errors import MetricsError
from gesturedata.evaluation.document import ReferenceDescription
from gesturedata.types import JointTrajectory, UnitSet
from gesturedata.util.files import sha256_path
from gesturedata.util.trajectory import select_joints

__all__ = ["concat_trajectories", "load_reference_trajectories", "load_reference_units"]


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


_REFERENCE_CACHE: dict[
    tuple[str, float, tuple[str, ...], int], tuple[list[JointTrajectory], ReferenceDescription]
] = {}


def load_reference_trajectories(
    spec: str | Sequence[str | Path],
    *,
    rate_hz: float,
    joints: tuple[str, ...],
    seed: int = 0,
) -> tuple[list[JointTrajectory], ReferenceDescription]:
    """The reference animations as joint trajectories at ``rate_hz`` over ``joints``.

    Parameters are those of :func:`load_reference_units`. Results are cached per process by
    (spec, rate, joints, seed): building the designed library takes seconds.

    Returns
    -------
    (list of JointTrajectory, ReferenceDescription)
        The trajectories (joints a reference animation does not move hold Pepper's rest value)
        and a description (source, files and hashes, filled joints).
    """
    from gesturedata.dataset import read_dataset
    from gesturedata.ingest.animations import read_reference_set
    from gesturedata.ingest.animations.library import REST_POSE_DEG, write_reference_library

    key = (repr(spec), float(rate_hz), tuple(joints), int(seed))
    if key in _REFERENCE_CACHE:
        cached, cdesc = _REFERENCE_CACHE[key]
        return list(cached), cdesc.copy()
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
        desc: ReferenceDescription = {
            "source": str(spec), "kind": "dataset", "sha256": sha256_path(spec)
        }  # fmt: skip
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
    desc["filled_joints"] = sorted({j for t in trajs for j in joints if j not in t.joints})
    desc["frames"] = int(sum(t.n_frames for t in trajs))
    trajs = [select_joints(t, joints, fill=rest) for t in trajs]
    _REFERENCE_CACHE[key] = (list(trajs), desc.copy())
    return trajs, desc


def load_reference_units(
    spec: str | Sequence[str | Path],
    *,
    rate_hz: float,
    unit_length: int,
    joints: tuple[str, ...],
    stride: int = 1,
    seed: int = 0,
) -> tuple[UnitSet, ReferenceDescription]:
    """Units of movement of the reference set the feature spaces are fitted on.

    Parameters
    ----------
    spec
        ``"builtin"`` (the project's designed gesture library, see
        :mod:`gesturedata.ingest.animations.library`), a dataset folder, or animation files /
        folders (``.qianim``, ``.xar``, Choregraphe ``.py``).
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
    (UnitSet, ReferenceDescription)
        The units and a description (source, files and their hashes, frames, units, filled joints).
    """
    from gesturedata.dataset import cut_units

    trajs, desc = load_reference_trajectories(spec, rate_hz=rate_hz, joints=joints, seed=seed)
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
    desc["units"] = int(units.shape[0])
    desc["unit_stride"] = stride
    return UnitSet(units, joints, trajs[0].robot or "pepper", rate_hz, index), desc
