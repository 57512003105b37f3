"""``write_demo``: every demo file from one seed, plus the truth behind them."""

from __future__ import annotations

import json
import math
from pathlib import Path
from typing import Any

import numpy as np
import numpy.typing as npt

from gesturedata import __version__ as _version
from gesturedata.demo import _rosmsgs, _stream_writers, camera
from gesturedata.demo._rosfiles import make_readable, write_bag1, write_mcap
from gesturedata.demo._seeds import stream_rng, stream_seed
from gesturedata.demo.depth import render_depth_mm
from gesturedata.demo.faults import FaultPlan, Observations, observe, plan_faults
from gesturedata.demo.openpose_json import write_openpose_json
from gesturedata.demo.robot import PEPPER_JOINTS, RobotMotion
from gesturedata.demo.speaker import demo_speaker
from gesturedata.demo.speech_track import write_speech_envelope
from gesturedata.errors import GestureDataError
from gesturedata.ingest.msgdefs import typestore
from gesturedata.util.files import atomic_file, sha256_path

F64 = npt.NDArray[np.float64]

__all__ = [
    "DEMO_FILES",
    "DEPTH_HZ",
    "JOINT_STATES_HZ",
    "KEYPOINT_HZ",
    "MANIFEST_NAME",
    "demo_observations",
    "missing_files",
    "true_keypoints",
    "write_demo",
]

DEMO_FILES: tuple[str, ...] = (
    "speaker_a.mcap",
    "speaker_b.bag",
    "speaker_c_openpose",
    "speaker_d_openpose",
    "robot_joint_states.mcap",
)
"""Names of the demo recordings inside the output folder (fixed: other stages rely on them)."""
QUESTIONNAIRE_NAME = "questionnaire_example.csv"
"""SIMULATED Likert ratings shaped like Zabala et al.'s study, for the report's Table 3 example."""
COMMANDS_LABELS = "commands/labels.csv"
"""Labels of the seed-003 command recordings (``commands/``) for ``gesturedata recognize``."""
MANIFEST_NAME = "demo_manifest.json"
KEYPOINT_HZ = 30.0
"""Rate of the keypoint streams (and OpenPose frames), Hz."""
DEPTH_HZ = 15.0
"""Rate of the depth streams, Hz."""
JOINT_STATES_HZ = 50.0
"""Rate of the robot ``/joint_states``, Hz."""
_MIN_DURATION_S = 20.0
_MAX_DURATION_S = 3600.0
_SPEAKER_FILES = {
    "speaker_a": "speaker_a.mcap",
    "speaker_b": "speaker_b.bag",
    "speaker_c": "speaker_c_openpose",
    "speaker_d": "speaker_d_openpose",
}


def speech_name(recording: str) -> str:
    """The speech sidecar of a demo recording (``speaker_a.mcap`` -> ``speaker_a.envelope.csv``,
    a folder ``speaker_c_openpose`` -> ``speaker_c_openpose.envelope.csv``)."""
    return f"{Path(recording).stem}.envelope.csv"


SPEECH_FILES: tuple[str, ...] = tuple(speech_name(f) for f in _SPEAKER_FILES.values())
"""The speakers' speech envelopes, beside their recordings (found by ``convert``)."""
#: Speakers recorded as OpenPose JSON folders (the others as ROS recordings with depth): two per
#: capture pipeline, so that no held-out speaker is the only one of their pipeline.
_OPENPOSE_SPEAKERS = ("speaker_c", "speaker_d")
_N_DEPTH_DROPPED = 2


def _check_args(seed: int, duration_s: float) -> tuple[int, float]:
    if isinstance(seed, bool) or not isinstance(seed, (int, np.integer)) or seed < 0:
        raise GestureDataError(
            f"demo seed must be a non-negative integer, got {seed!r}", field="seed", value=seed
        )
    d = float(duration_s)
    if not math.isfinite(d) or not _MIN_DURATION_S <= d <= _MAX_DURATION_S:
        raise GestureDataError(
            f"demo duration must be between {_MIN_DURATION_S:g} and {_MAX_DURATION_S:g} s "
            f"(room for its faults), got {duration_s!r}; pass --duration in that range",
            field="duration_s",
            value=duration_s,
        )
    return int(seed), d


def _frame_times(duration_s: float, rate_hz: float) -> F64:
    return np.arange(round(duration_s * rate_hz)) / rate_hz


def _plan(name: str, seed: int, duration_s: float) -> FaultPlan:
    return plan_faults(stream_rng(seed, name, "faults"), duration_s)


def demo_observations(name: str, *, seed: int = 0, duration_s: float = 120.0) -> Observations:
    """The detections (faults included) written for speaker ``name`` by ``write_demo``.

    Parameters
    ----------
    name
        ``"speaker_a"`` … ``"speaker_d"``.
    seed, duration_s
        As given to :func:`write_demo`.

    Returns
    -------
    The :class:`~gesturedata.demo.faults.Observations` at :data:`KEYPOINT_HZ`: pixels and
    probabilities exactly as serialised (before the JSON writer's rounding), and the truth.
    """
    seed, duration_s = _check_args(seed, duration_s)
    motion = demo_speaker(name, seed=seed, duration_s=duration_s)
    return observe(
        motion,
        _plan(name, seed, duration_s),
        _frame_times(duration_s, KEYPOINT_HZ),
        stream_rng(seed, name, "detect"),
        stamp_faults=name == "speaker_a",
    )


def true_keypoints(
    name: str, *, seed: int = 0, duration_s: float = 120.0, rate_hz: float = KEYPOINT_HZ
) -> tuple[F64, F64]:
    """The true 3-D keypoints of a demo speaker.

    Parameters
    ----------
    name
        ``"speaker_a"`` … ``"speaker_d"``.
    seed, duration_s
        As given to :func:`write_demo`.
    rate_hz
        Sampling rate; the default gives the keypoint frames of the files (frame ``i`` is stamped
        ``start + i / rate_hz``; see ``demo_manifest.json`` for ``start_ns``).

    Returns
    -------
    times_s
        (T,) seconds from the start of the recording.
    points_m
        (T, 67, 3) BODY_25+HANDS points (body, left hand, right hand) in the camera optical frame
        (z forward, x right, y down), metres.
    """
    seed, duration_s = _check_args(seed, duration_s)
    times = _frame_times(duration_s, rate_hz)
    return times, demo_speaker(name, seed=seed, duration_s=duration_s).keypoints(times)


def _windows(pairs: Any) -> list[list[Any]]:
    return [[round(float(v), 6) if not isinstance(v, str) else v for v in p] for p in pairs]


def _speaker_file(out: Path, name: str, seed: int, duration_s: float) -> dict[str, Any]:
    obs = demo_observations(name, seed=seed, duration_s=duration_s)
    plan = _plan(name, seed, duration_s)
    target = out / _SPEAKER_FILES[name]
    info: dict[str, Any] = {
        "speaker": name,
        "motion_seed": stream_seed(seed, name, "motion"),
        "keypoint_hz": KEYPOINT_HZ,
        "faults": {
            "missed_s": _windows(plan.missed),
            "low_confidence_hand_s": _windows(plan.low_conf),
            "passerby_s": _windows(
                [(plan.passerby.start_s, plan.passerby.start_s + plan.passerby.duration_s)]
            ),
            "passerby_frames": int(obs.passerby_present.sum()),
            "dropped_frames": np.flatnonzero(obs.dropped).tolist(),
            "duplicated_frames": np.flatnonzero(obs.duplicated).tolist(),
            "swapped_frames": np.flatnonzero(obs.swapped).tolist(),
        },
    }
    if name in _OPENPOSE_SPEAKERS:
        info["format"] = "openpose_json"
        info["files"] = write_openpose_json(target, name, obs, stream_rng(seed, name, "noise3d"))
        return info
    ros = 2 if name == "speaker_a" else 1
    store = typestore(ros)
    motion = demo_speaker(name, seed=seed, duration_s=duration_s)
    d_times = _frame_times(duration_s, DEPTH_HZ)
    pb = plan.passerby
    people = [
        (
            motion.keypoints(d_times),
            np.ones(d_times.shape, dtype=bool),
            motion.profile.body.height_m / 1.75,
        ),
        (pb.keypoints(d_times), pb.visible(d_times), pb.body.height_m / 1.75),
    ]
    d_dropped = np.zeros(d_times.shape, dtype=bool)
    d_rng = stream_rng(seed, name, "depth")
    d_dropped[d_rng.choice(np.arange(5, len(d_times) - 5), _N_DEPTH_DROPPED, replace=False)] = True
    messages = _stream_writers.speaker_messages(
        store,
        ros,
        obs,
        render_depth_mm(people, d_rng),
        d_times,
        d_dropped,
        stream_rng(seed, name, "latency"),
        compressed_depth=ros == 2,
        duration_s=duration_s,
    )
    writer = write_mcap if ros == 2 else write_bag1
    info["format"] = "mcap" if ros == 2 else "rosbag1"
    info["depth_hz"] = DEPTH_HZ
    info["faults"]["dropped_depth_frames"] = np.flatnonzero(d_dropped).tolist()
    info["topics"] = writer(target, messages, store)
    return info


def _robot_file(out: Path, seed: int, duration_s: float) -> dict[str, Any]:
    motion = RobotMotion.draw(duration_s=duration_s, seed=stream_seed(seed, "robot", "motion"))
    times = _frame_times(duration_s, JOINT_STATES_HZ)
    q = motion.positions(times)
    dq = np.gradient(q, times, axis=0)
    stamps = _stream_writers.stamps_ns(times)
    store = typestore(2)
    messages = (
        _stream_writers.Message(
            int(s) + 2_000_000,
            _stream_writers.JOINT_STATES_TOPIC,
            "sensor_msgs/msg/JointState",
            _rosmsgs.joint_state_msg(store, 2, int(s), PEPPER_JOINTS, q[i], dq[i]),
        )
        for i, s in enumerate(stamps)
    )
    counts = write_mcap(out / "robot_joint_states.mcap", messages, store)
    return {
        "format": "mcap",
        "robot": "pepper",
        "joint_states_hz": JOINT_STATES_HZ,
        "joints": list(PEPPER_JOINTS),
        "motion_seed": motion.seed,
        "topics": counts,
    }


def missing_files(out_dir: str | Path) -> list[str]:
    """Names of :data:`DEMO_FILES` (and the manifest) absent from ``out_dir``."""
    out = Path(out_dir)
    names = (*DEMO_FILES, *SPEECH_FILES, QUESTIONNAIRE_NAME, COMMANDS_LABELS, MANIFEST_NAME)
    return [n for n in names if not (out / n).exists()]


def write_demo(out_dir: str | Path, *, seed: int = 0, duration_s: float = 120.0) -> list[Path]:
    """Write the demo recordings into ``out_dir`` (created if needed; demo files replaced).

    Each file is written to a temporary name and renamed into place, so an interrupted run never
    leaves a half file. The same ``seed`` and ``duration_s`` give byte-identical files.

    Parameters
    ----------
    out_dir
        Output folder.
    seed
        Non-negative integer seed of every random choice (recorded in the manifest).
    duration_s
        Length of each recording, seconds (20 to 3600).

    Returns
    -------
    Paths of the :data:`DEMO_FILES`, in that order, then of their :data:`SPEECH_FILES`, of the
    simulated questionnaire
    ``questionnaire_example.csv``, of the seed-003 command recordings in ``commands/``
    (:func:`gesturedata.demo.commands.write_commands`) and of ``demo_manifest.json``.

    Raises
    ------
    GestureDataError
        A bad seed or duration, or an output folder that cannot be created.
    """
    seed, duration_s = _check_args(seed, duration_s)
    out = Path(out_dir)
    try:
        out.mkdir(parents=True, exist_ok=True)
    except OSError as err:
        raise GestureDataError(f"cannot create the demo folder {out}: {err}", path=out) from err
    files: dict[str, dict[str, Any]] = {}
    for name, file in _SPEAKER_FILES.items():
        files[file] = _speaker_file(out, name, seed, duration_s)
        speech = speech_name(file)
        write_speech_envelope(
            out / speech,
            demo_speaker(name, seed=seed, duration_s=duration_s).schedule,
            duration_s,
            stream_seed(seed, name, "speech"),
        )
        files[speech] = {"speaker": name, "what": "speech envelope, onsets on the beats' apexes"}
    files["robot_joint_states.mcap"] = _robot_file(out, seed, duration_s)
    from gesturedata.metrics.stats.example import write_example_questionnaire

    write_example_questionnaire(out / QUESTIONNAIRE_NAME, seed=seed)
    files[QUESTIONNAIRE_NAME] = {"simulated": True, "what": "simulated Likert ratings"}
    from gesturedata.demo.commands import write_commands

    commands = write_commands(out, seed=seed)
    for file, info in files.items():
        info["sha256"] = sha256_path(out / file)
    manifest = {
        "generator": "gesturedata demo",
        "gesturedata_version": _version,
        "seed": seed,
        "duration_s": duration_s,
        "start_ns": _stream_writers.START_NS,
        "camera": {
            "width": camera.WIDTH,
            "height": camera.HEIGHT,
            "K": camera.camera_matrix().tolist(),
            "distortion_model": "plumb_bob",
            "D": [0.0] * 5,
            "frame_id": camera.CAMERA_FRAME,
        },
        "layout": "BODY_25+HANDS",
        "files": {f: files[f] for f in (*DEMO_FILES, *SPEECH_FILES, QUESTIONNAIRE_NAME)},
    }
    with atomic_file(out / MANIFEST_NAME) as tmp:
        tmp.write_text(json.dumps(manifest, indent=2, sort_keys=False) + "\n")
        make_readable(tmp)
    return [
        *(out / f for f in DEMO_FILES),
        *(out / f for f in SPEECH_FILES),
        out / QUESTIONNAIRE_NAME,
        *commands,
        out / MANIFEST_NAME,
    ]
