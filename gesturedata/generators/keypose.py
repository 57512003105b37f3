"""Human motion imitated through key postures (De Silva et al.) as a generator for the report.

``fit`` plays the training units back as continuous motion, recording by recording and segment by
segment (units carry their recording, segment and start time), picks each stretch's key postures
and regenerates it by natural cubic splines within the robot's limits
(:func:`gesturedata.keypose.imitate`); the regenerated motion is cut again into units of the same
length. ``sample`` returns consecutive units of that motion from a random start (wrapping around),
so the report compares the key-posture imitation with direct retargeting on the same recordings.

References
----------
De Silva P. R. S. et al. "The extraction of symbolic postures to transfer social cues into robot"
(De Silva et al.).
"""

from __future__ import annotations

from pathlib import Path
from typing import Any, ClassVar, Self

import numpy as np
import numpy.typing as npt

from gesturedata.errors import ModelError
from gesturedata.generators.base import GeneratorBase, check_units, read_versioned_json, write_json
from gesturedata.types import JointTrajectory, UnitSet

__all__ = ["KeyPoseGenerator", "continuous_stretches"]

_FORMAT = 1
_META = "keypose_generator.json"
_UNITS = "regenerated_units.npy"


def continuous_stretches(units: UnitSet) -> list[tuple[str, npt.NDArray[np.float64]]]:
    """The units played back as continuous stretches of motion.

    Units of one recording and segment are placed at their start frame
    (``round(start_s · rate)``); overlapping units agree, and frames no unit covers split the
    motion into separate stretches.

    Returns
    -------
    list
        (label ``recording/segment``, (T, J) float64 joint values) per stretch, in index order.
    """
    import polars as pl

    arr = np.asarray(units.units, dtype=np.float64)
    n, length, n_joints = arr.shape
    index = units.index
    if index is None or index.height != n:
        return [("units", arr.reshape(n * length, n_joints))]
    rate = float(units.rate_hz)
    out: list[tuple[str, npt.NDArray[np.float64]]] = []
    table = index.with_columns(pl.int_range(0, n).alias("_row"))
    for (rec, seg), group in table.group_by(["recording", "segment"], maintain_order=True):
        rows = group["_row"].to_numpy()
        starts = np.rint(group["start_s"].to_numpy() * rate).astype(np.int64)
        order = np.argsort(starts, kind="stable")
        rows, starts = rows[order], starts[order]
        base = starts[0]
        frames = int(starts[-1] - base + length)
        q = np.full((frames, n_joints), np.nan)
        covered = np.zeros(frames, dtype=bool)
        pos = (starts - base)[:, None] + np.arange(length)[None, :]
        q[pos.ravel()] = arr[rows].reshape(-1, n_joints)
        covered[pos.ravel()] = True
        cuts = np.flatnonzero(np.diff(covered.astype(np.int8)) != 0) + 1
        for a, b in zip(np.r_[0, cuts], np.r_[cuts, frames], strict=True):
            if covered[a]:
                out.append((f"{rec}/{seg}", q[a:b]))
    return out


class KeyPoseGenerator(GeneratorBase):
    """Key-posture imitation of the training recordings (De Silva et al.).

    Parameters
    ----------
    threshold
        Candidate threshold on eq. 1 over consecutive posture changes, in [0, 2).
    epsilon
        Exploration probability of the ε-greedy read-out of the learned Q matrix.
    limits
        Apply the robot's position and velocity limits to the regenerated motion.
    """

    name: ClassVar[str] = "keypose"
    defaults: ClassVar[dict[str, Any]] = {"threshold": 0.8, "epsilon": 0.0, "limits": True}

    def __init__(self, **params: Any) -> None:
        super().__init__(**params)
        p = self.params
        if not (0.0 <= p["threshold"] < 2.0):
            raise ModelError(
                f"keypose threshold must be in [0, 2), got {p['threshold']}",
                field="threshold",
                value=p["threshold"],
            )
        if not (0.0 <= p["epsilon"] < 1.0):
            raise ModelError(
                f"keypose epsilon must be in [0, 1), got {p['epsilon']}",
                field="epsilon",
                value=p["epsilon"],
            )
        self._units: npt.NDArray[np.float32] | None = None

    def fit(self, units: UnitSet, rng: np.random.Generator) -> dict[str, Any]:
        """Regenerate the training motion through its key postures; the read-out draws ``rng``.

        Returns
        -------
        dict
            ``stretches``, ``frames``, ``key_postures``, ``keys_per_second`` (1/s),
            ``rmse_rad`` (mean over joints), ``jerk_before_rad_s3``, ``jerk_after_rad_s3``,
            ``units`` (regenerated units), ``seed`` (of the read-out).
        """
        from gesturedata.keypose import MIN_FRAMES, imitate

        arr = check_units(self.name, units)
        length = arr.shape[1]
        seed = int(rng.integers(0, 2**31 - 1))
        rate = float(units.rate_hz)
        pieces: list[npt.NDArray[np.float64]] = []
        n_keys, frames, seconds = 0, 0, 0.0
        rmse: list[float] = []
        jerk: list[tuple[float, float, int]] = []
        for i, (label, q) in enumerate(continuous_stretches(units)):
            frames += q.shape[0]
            if q.shape[0] < MIN_FRAMES:
                pieces.append(q)
                n_keys += q.shape[0]
                continue
            traj = JointTrajectory(
                times=np.arange(q.shape[0], dtype=np.float64) / rate,
                q=q,
                joints=tuple(units.joints),
                robot=units.robot,
            )
            res = imitate(
                traj,
                threshold=self.params["threshold"],
                epsilon=self.params["epsilon"],
                seed=seed + i,
                limits=self.params["limits"],
            )
            pieces.append(res.trajectory.q)
            n_keys += int(res.keys.size)
            seconds += float(traj.times[-1])
            rmse.append(float(np.mean(list(res.rmse_per_joint_rad.values()))))
            jerk.append((res.jerk_before, res.jerk_after, q.shape[0]))
            del label
        cut = [p[: (p.shape[0] // length) * length].reshape(-1, length, p.shape[1]) for p in pieces]
        regenerated = np.concatenate(cut, axis=0).astype(np.float32)
        if regenerated.shape[0] == 0:
            raise ModelError(
                f"keypose: no stretch of the training data is {length} frames long; "
                "build the dataset with stride equal to the unit length",
                field="units",
            )
        self._units = regenerated
        w = np.array([n for *_, n in jerk], dtype=np.float64)
        return {
            "stretches": len(pieces),
            "frames": frames,
            "key_postures": n_keys,
            "keys_per_second": n_keys / seconds if seconds > 0 else None,
            "rmse_rad": float(np.mean(rmse)) if rmse else None,
            "jerk_before_rad_s3": float(np.sum([b for b, _, _ in jerk] * w) / w.sum())
            if jerk
            else None,
            "jerk_after_rad_s3": float(np.sum([a for _, a, _ in jerk] * w) / w.sum())
            if jerk
            else None,
            "units": int(regenerated.shape[0]),
            "seed": seed,
        }

    def sample(self, n: int, rng: np.random.Generator) -> npt.NDArray[np.float32]:
        """``n`` consecutive regenerated units from a random start (wrapping), (n, L, J)."""
        if self._units is None:
            raise ModelError("the keypose generator is not trained; call fit or load first")
        if n < 0:
            raise ModelError(f"cannot sample {n} units", field="n", value=n)
        start = int(rng.integers(0, self._units.shape[0]))
        idx = (start + np.arange(n)) % self._units.shape[0]
        out: npt.NDArray[np.float32] = self._units[idx].copy()
        return out

    def save(self, folder: Path) -> None:
        """Write ``keypose_generator.json`` and ``regenerated_units.npy``."""
        if self._units is None:
            raise ModelError("the keypose generator is not trained; nothing to save")
        folder = Path(folder)
        np.save(folder / _UNITS, self._units, allow_pickle=False)
        write_json(folder / _META, {"format": _FORMAT, "params": self.params})

    @classmethod
    def load(cls, folder: Path) -> Self:
        """Read what :meth:`save` wrote."""
        folder = Path(folder)
        meta = read_versioned_json(folder / _META, "the keypose model", _FORMAT, wording="expected")
        model = cls(**meta["params"])
        try:
            units = np.load(folder / _UNITS, allow_pickle=False)
        except (OSError, ValueError) as err:
            raise ModelError(
                f"{folder / _UNITS} cannot be read ({err}); train the model again",
                path=folder / _UNITS,
            ) from err
        if units.ndim != 3 or units.shape[0] == 0:
            raise ModelError(
                f"{folder / _UNITS} holds an array of shape {units.shape}; train again",
                path=folder / _UNITS,
            )
        model._units = units.astype(np.float32)
        return model
