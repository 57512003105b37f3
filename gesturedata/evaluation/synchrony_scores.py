"""Speech–gesture synchrony of a dataset whose recordings carry speech timing.

For every recording with speech (``speech.envelope`` / ``speech.onset`` in ``frames.parquet``,
written by ``convert`` from a sidecar), the robot's hand speed (both hands' speeds summed, m/s, by
forward kinematics of the recorded joints, per segment) is scored against the speech with
:func:`gesturedata.metrics.synchrony.beat_alignment` (kinematic beats = hand-speed minima; speech
beats = the envelope's onsets, plus the word onsets of a TextGrid) and
:func:`gesturedata.metrics.synchrony.speech_lag`. The *shifted-speech control* scores the same
motion against the same speech moved in time (circular shifts by seeded fractions between 0.25
and 0.75 of the recording, :data:`CONTROL_SHIFTS` of them, averaged): what chance alignment
gives at the same beat rates. A system without speech timing (a generator that is not given
speech, the recorded robot) gets ``{"status": "no speech"}``.
"""

from __future__ import annotations

from collections.abc import Mapping
from typing import TYPE_CHECKING

import numpy as np
import numpy.typing as npt

from gesturedata.evaluation.document import SynchronyRecord, SystemRecord
from gesturedata.metrics.synchrony import (
    SIGMA_S,
    beat_alignment,
    envelope_onsets,
    kinematic_beats,
    speech_lag,
)
from gesturedata.types import F64

if TYPE_CHECKING:
    from gesturedata.dataset import Dataset

__all__ = ["CONTROL_SHIFTS", "NO_SPEECH", "add_synchrony", "dataset_synchrony"]


CONTROL_SHIFTS = 20
"""Shifts of the control per recording (its score is their mean)."""

NO_SPEECH: SynchronyRecord = {"status": "no speech"}
"""The record of a system whose motion has no speech timing."""


def _hand_speed(ds: Dataset, name: str) -> tuple[F64, float]:
    from gesturedata.robots import get_robot

    traj = ds.trajectory(name)
    pos = get_robot(traj.robot).forward_kinematics(traj.q, traj.joints)
    rate = float(ds.rate_hz)
    seg = traj.segment_ids()
    speed = np.zeros(traj.n_frames)
    for hand in ("LHand", "RHand"):
        step = np.linalg.norm(np.diff(pos[hand], axis=0), axis=1) * rate
        step[seg[1:] != seg[:-1]] = 0.0  # no speed across a gap between segments
        speed[1:] += step
    speed[0] = speed[1] if speed.size > 1 else 0.0
    return speed, rate


def _speech_beats(env: F64, onset: npt.NDArray[np.bool_], rate: float) -> F64:
    beats = [np.flatnonzero(onset) / rate]
    ok = np.isfinite(env)
    if ok.sum() >= 3 and np.ptp(env[ok]) > 0:
        filled = np.where(ok, env, 0.0)
        beats.append(envelope_onsets(filled, rate))
    return np.unique(np.concatenate(beats))


def dataset_synchrony(ds: Dataset, *, seed: int = 0) -> SynchronyRecord:
    """Beat alignment and lag of a dataset's recordings with their speech (module docstring).

    Parameters
    ----------
    ds
        A :class:`~gesturedata.dataset.Dataset`.
    seed
        Seed of the control's time shifts.

    Returns
    -------
    SynchronyRecord
        ``status`` (``"ok"`` or ``"no speech"``); with speech: ``beat_alignment`` (pooled over
        the kinematic beats of every recording, 0..1), ``control_beat_alignment`` (the same
        against shifted speech), ``lag_s`` (median over recordings of the hand-speed lag behind
        the envelope, s; None without envelopes), ``recordings``, ``motion_beats``,
        ``speech_beats``, ``sigma_s``, ``seed``.
    """
    rng = np.random.default_rng(seed)
    scores: list[tuple[int, float, float]] = []  # (motion beats, score, control score)
    lags: list[float] = []
    n_speech = 0
    for name in ds.recording_names():
        got = ds.speech(name)
        if got is None:
            continue
        env, onset = got
        speed, rate = _hand_speed(ds, name)
        if speed.size < 3:
            continue
        beats = _speech_beats(env, onset, rate)
        motion = kinematic_beats(speed, rate)
        if beats.size == 0 or motion.size == 0:
            continue
        span = speed.size / rate
        control = [
            beat_alignment(motion, np.sort((beats + shift) % span))
            for shift in rng.uniform(0.25, 0.75, size=CONTROL_SHIFTS) * span
        ]
        scores.append((motion.size, beat_alignment(motion, beats), float(np.mean(control))))
        n_speech += beats.size
        ok = np.isfinite(env)
        if ok.all() and np.ptp(env) > 0 and speed.std() > 0:
            lags.append(speech_lag(speed, env, rate)[0])
    if not scores:
        return NO_SPEECH.copy()
    w = np.array([s[0] for s in scores], dtype=np.float64)
    return {
        "status": "ok",
        "beat_alignment": float(np.average([s[1] for s in scores], weights=w)),
        "control_beat_alignment": float(np.average([s[2] for s in scores], weights=w)),
        "lag_s": float(np.median(lags)) if lags else None,
        "recordings": len(scores),
        "motion_beats": int(w.sum()),
        "speech_beats": int(n_speech),
        "sigma_s": SIGMA_S,
        "seed": int(seed),
    }


def add_synchrony(
    systems: Mapping[str, SystemRecord],
    human: Dataset,
    datasets: Mapping[str, Dataset] | None = None,
    *,
    seed: int = 0,
) -> None:
    """Set ``systems[name]["synchrony"]`` of every system record: the human recordings' speech
    for ``human`` (the whole dataset: every fold's train and test part), a system's own dataset
    where ``datasets`` names one (it has speech timing only when its recordings had sidecars),
    ``no speech`` otherwise (generators that are not given speech, played units)."""
    for name, res in systems.items():
        if not isinstance(res, dict):
            continue
        if name == "human":
            res["synchrony"] = dataset_synchrony(human, seed=seed)
            res["synchrony"]["over"] = "every human recording"
        elif datasets is not None and name in datasets:
            res["synchrony"] = dataset_synchrony(datasets[name], seed=seed)
        else:
            res["synchrony"] = NO_SPEECH.copy()
