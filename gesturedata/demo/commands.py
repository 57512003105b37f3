"""Demo recordings of Yan et al.'s seven gestural commands, by several synthetic users.

``write_commands(out_dir)`` writes, deterministically, into ``out_dir/commands/``:

- ``<user>_body_world.csv`` per user: a MediaPipe Pose world-landmark export (``time`` in ms, then
  33 landmarks × X, Y, Z, visibility; metres, hip-centred, x image right, y down, z away from the
  camera), read by :func:`gesturedata.ingest.read` like the real ``mediapipe_flesh`` trials;
- ``labels.csv``: one row per performed command, ``recording,user,label,start_s,stop_s`` — the
  half-open interval ``[start_s, stop_s)`` (seconds from the recording start) from the moment the
  arm leaves the initial position to the moment it is back;
- ``commands_manifest.json``: seed, rate, users with their parameters, file hashes.

The commands (Yan et al. (2012) section IV, Fig. 10), all with the right arm from and back to the
initial
position (a) — upper arm down, forearm forward:

- ``right``: to the right (b), hold briefly, return; ``left``: across the body to the left, hold,
  return;
- ``forward``: onward to (c), on to (d) (raised forward), short pause, return;
  ``backward``: down and back to (e), on to (f), return;
- ``stop``: forearm up, palm forward (g), held about a second (shorter than the segmenter's
  ``min_rest_s``), return;
- ``slow`` / ``fast``: to (h), wave the forearm slowly (about 0.8 Hz) or rapidly (about 2.8 Hz),
  return.

Users differ in body proportions, tempo (durations scaled 0.85–1.2), amplitude (0.85–1.15 of
every excursion), keypoint noise (1–2 mm) and rest posture; every repetition varies again
(±10 % amplitude, ±12 % timing). Commands come in a random order, separated by 2.2–3.0 s
(times the tempo) of rest.
Random streams come from :func:`gesturedata.demo._seeds.stream_rng` (seed recorded in the manifest).

References
----------
Yan et al. (2012), section IV and Fig. 10 (the gestural commands), Table 4 (users).
"""

from __future__ import annotations

import csv
import json
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import numpy.typing as npt

from gesturedata.demo._seeds import stream_rng
from gesturedata.demo.skeleton import Proportions, pose_points
from gesturedata.errors import GestureDataError
from gesturedata.layouts import BODY_25, HAND_21, MEDIAPIPE_33
from gesturedata.util.files import atomic_file, sha256_path

F64 = npt.NDArray[np.float64]

__all__ = ["COMMANDS", "COMMANDS_HZ", "DEMO_USERS", "LABELS_NAME", "UserStyle", "write_commands"]

COMMANDS: tuple[str, ...] = ("left", "right", "forward", "backward", "stop", "slow", "fast")
"""The seven commands of Yan et al. (2012) section IV."""
COMMANDS_HZ = 30.0
"""Frame rate of the command recordings, Hz (a Kinect's)."""
LABELS_NAME = "labels.csv"
_DEG = np.pi / 180.0
_CH = ("sh_flex", "sh_abd", "sh_rot", "elbow", "pron")

# right-arm poses, degrees of (sh_flex, sh_abd, sh_rot, elbow, pron); (a) the initial position
_INITIAL = np.array([12.0, 10.0, 10.0, 75.0, 0.0])
_POSES = {
    "b": np.array([20.0, 55.0, -45.0, 70.0, -20.0]),  # right
    "l": np.array([35.0, 15.0, 65.0, 86.0, 10.0]),  # left, across the body
    "c": np.array([70.0, 10.0, 0.0, 40.0, -10.0]),  # forward, reaching
    "d": np.array([105.0, 12.0, 0.0, 30.0, -10.0]),  # forward, raised
    "e": np.array([-25.0, 15.0, 10.0, 30.0, 0.0]),  # backward, down and back
    "f": np.array([-42.0, 22.0, 15.0, 70.0, 0.0]),  # backward, further
    "g": np.array([55.0, 25.0, -25.0, 88.0, -30.0]),  # stop: forearm up, palm forward
    "h": np.array([65.0, 40.0, -10.0, 80.0, -20.0]),  # speed: the waving position
}
# per command: (pose, move time s, hold time s) after leaving (a); then back to (a)
_PLANS: dict[str, tuple[tuple[str, float, float], ...]] = {
    "right": (("b", 0.55, 0.35),),
    "left": (("l", 0.55, 0.35),),
    "forward": (("c", 0.45, 0.0), ("d", 0.4, 0.3)),
    "backward": (("e", 0.45, 0.0), ("f", 0.4, 0.3)),
    "stop": (("g", 0.6, 0.7),),
    "slow": (("h", 0.55, 0.0),),
    "fast": (("h", 0.55, 0.0),),
}
_WAVE = {"slow": (0.8, 1.5), "fast": (2.8, 4.0)}  # Hz, cycles
_WAVE_AMP = np.array([0.0, 14.0, 10.0, 0.0, 0.0])  # degrees of the wave per channel
_RETURN_S = 0.55


@dataclass(frozen=True)
class UserStyle:
    """How one synthetic user performs the commands.

    Parameters
    ----------
    name
        File stem (``user_1``...).
    body
        Body proportions.
    tempo
        Factor on every duration (> 1 slower).
    amplitude
        Factor on every excursion from the initial position.
    noise_m
        Standard deviation of the white keypoint noise, metres.
    rest_offset_deg
        Offset of this user's initial position, degrees per channel (sh_flex, sh_abd, sh_rot,
        elbow, pron).
    """

    name: str
    body: Proportions
    tempo: float
    amplitude: float
    noise_m: float
    rest_offset_deg: tuple[float, float, float, float, float]


DEMO_USERS: tuple[UserStyle, ...] = (
    UserStyle("user_1", Proportions(1.75), 1.0, 1.0, 0.0015, (0, 0, 0, 0, 0)),
    UserStyle(
        "user_2",
        Proportions(1.62, shoulder_scale=0.93, arm_scale=1.03),
        0.88,
        1.1,
        0.001,
        (4, -3, 5, -6, 0),
    ),
    UserStyle(
        "user_3",
        Proportions(1.86, shoulder_scale=1.05, arm_scale=0.97),
        1.15,
        0.88,
        0.002,
        (-3, 4, -4, 5, 5),
    ),
    UserStyle(
        "user_4",
        Proportions(1.70, arm_scale=1.06, hip_scale=1.08),
        0.95,
        1.12,
        0.0015,
        (2, 2, -6, 8, -5),
    ),
    UserStyle(
        "user_5",
        Proportions(1.58, shoulder_scale=0.9, arm_scale=0.95),
        1.2,
        0.9,
        0.0018,
        (-4, -2, 6, -4, 0),
    ),
)
"""The five demo users (proportions, tempo, amplitude, noise, rest posture)."""


def _knots(
    user: UserStyle, command: str, rng: np.random.Generator, rest: F64, t0: float
) -> tuple[list[float], list[F64], float]:
    """Key times and poses (deg) of one performance starting at ``t0``; returns its end time."""
    amp = user.amplitude * rng.uniform(0.9, 1.1)
    times, poses = [t0], [rest]
    t = t0
    for pose, move_s, hold_s in _PLANS[command]:
        target = rest + amp * (_POSES[pose] + rng.normal(0.0, 3.0, 5) - _INITIAL)
        t += move_s * user.tempo * rng.uniform(0.88, 1.12)
        times.append(t)
        poses.append(target)
        if hold_s > 0:
            t += hold_s * user.tempo * rng.uniform(0.88, 1.12)
            times.append(t)
            poses.append(target)
    if command in _WAVE:
        hz, cycles = _WAVE[command]
        hz *= rng.uniform(0.9, 1.1) / user.tempo
        t += cycles / hz
        times.append(t)
        poses.append(poses[-1])
    t += _RETURN_S * user.tempo * rng.uniform(0.88, 1.12)
    times.append(t)
    poses.append(rest)
    return times, poses, t


def _eased(t: F64, key_t: F64, key_v: F64) -> F64:
    """Cosine-eased interpolation through keys (zero velocity at every key); (T, C)."""
    j = np.clip(np.searchsorted(key_t, t, side="right") - 1, 0, len(key_t) - 2)
    span = np.maximum(key_t[j + 1] - key_t[j], 1e-9)
    u = np.clip((t - key_t[j]) / span, 0.0, 1.0)
    w = (0.5 - 0.5 * np.cos(np.pi * u))[:, None]
    out: F64 = key_v[j] + w * (key_v[j + 1] - key_v[j])
    return out


def _performance(
    user: UserStyle, reps: int, rng: np.random.Generator
) -> tuple[F64, dict[str, F64], list[tuple[str, float, float]]]:
    order = [c for c in COMMANDS for _ in range(reps)]
    order = [order[i] for i in rng.permutation(len(order))]
    rest = _INITIAL + np.asarray(user.rest_offset_deg, dtype=np.float64)
    key_t: list[float] = [0.0]
    key_v: list[F64] = [rest]
    labels: list[tuple[str, float, float]] = []
    waves: list[tuple[float, float, float, float]] = []  # start, stop, Hz, amplitude factor
    t = rng.uniform(1.5, 2.0)
    for command in order:
        times, poses, end = _knots(user, command, rng, rest, t)
        key_t += times
        key_v += poses
        if command in _WAVE:
            waves.append(
                (
                    times[-3],
                    times[-2],
                    (_WAVE[command][1]) / (times[-2] - times[-3]),
                    user.amplitude * rng.uniform(0.9, 1.1),
                )
            )
        labels.append((command, times[0], end))
        t = end + rng.uniform(2.2, 3.0) * user.tempo
    key_t.append(t)
    key_v.append(rest)
    frames = np.arange(int(np.ceil(t * COMMANDS_HZ))) / COMMANDS_HZ
    arm = _eased(frames, np.asarray(key_t), np.stack(key_v))
    for start, stop, hz, a in waves:
        inside = (frames >= start) & (frames < stop)
        ph = 2 * np.pi * hz * (frames[inside] - start)
        arm[inside] += a * np.sin(ph)[:, None] * _WAVE_AMP  # starts and ends at 0 (whole cycles/2)
    # a slow drift of the resting arms and the torso (well under the segmentation threshold)
    drift = 1.5 * np.sin(2 * np.pi * 0.15 * frames[:, None] + rng.uniform(0, 6.3, 5))
    ch = {f"r_{c}": (arm[:, i] + drift[:, i]) * _DEG for i, c in enumerate(_CH)}
    left = np.array([5.0, 8.0, 8.0, 50.0, 0.0])
    for i, c in enumerate(_CH):
        ch[f"l_{c}"] = (left[i] + 0.7 * drift[:, (i + 2) % 5]) * _DEG + 0 * frames
    ch["r_close"] = ch["l_close"] = np.full(frames.shape, 0.3)
    ch["torso_pitch"] = 2.0 * _DEG + 0.01 * np.sin(2 * np.pi * 0.1 * frames)
    ch["head_pitch"] = 3.0 * _DEG + 0 * frames
    ch["l_knee"] = ch["r_knee"] = np.full(frames.shape, 3.0 * _DEG)
    return frames, ch, labels


def _mediapipe_points(body25_hands: F64) -> F64:
    """(T, 67, 3) BODY_25+HANDS body-frame points → (T, 33, 3) MediaPipe world landmarks."""
    b = {n: i for i, n in enumerate(BODY_25)}
    lh, rh = len(BODY_25), len(BODY_25) + len(HAND_21)
    h = {n: i for i, n in enumerate(HAND_21)}
    p = body25_hands
    src: dict[str, F64] = {n: p[:, b[n]] for n in BODY_25}
    for side, base in (("L", lh), ("R", rh)):
        src[f"{side}Pinky"] = p[:, base + h["Pinky1"]]
        src[f"{side}Index"] = p[:, base + h["Index1"]]
        src[f"{side}Thumb"] = p[:, base + h["Thumb3"]]
        src[f"{side}EyeInner"] = 0.7 * src[f"{side}Eye"] + 0.3 * src["Nose"]
        src[f"{side}EyeOuter"] = 0.7 * src[f"{side}Eye"] + 0.3 * src[f"{side}Ear"]
        src[f"{side}FootIndex"] = src[f"{side}BigToe"]
    down = src["MidHip"] - src["Neck"]
    down = down / np.linalg.norm(down, axis=1, keepdims=True)
    for side, other in (("L", "R"), ("R", "L")):
        lateral = 0.25 * (src[f"{side}Ear"] - src[f"{other}Ear"])
        src[f"Mouth{side}"] = src["Nose"] + 0.035 * down + lateral
    pts = np.stack([src[n] for n in MEDIAPIPE_33], axis=1)
    hip = 0.5 * (src["LHip"] + src["RHip"])
    rel = pts - hip[:, None]
    # body frame (x forward, y left, z up), the person facing the camera -> MediaPipe world
    out: F64 = np.stack([rel[..., 1], -rel[..., 2], -rel[..., 0]], axis=-1)
    return out


def _write_csv(path: Path, frames: F64, pts: F64) -> None:
    t, k = pts.shape[:2]
    rows = np.concatenate([pts, np.ones((t, k, 1))], axis=2).reshape(t, -1)
    header = ["time"] + [f"{a}_{n}" for n in MEDIAPIPE_33 for a in ("X", "Y", "Z", "visibility")]
    fmt = ",".join(["%.3f"] + ["%.3f,%.3f,%.3f,%.0f"] * k)  # mm; visibility 1
    with atomic_file(path) as tmp, tmp.open("w") as f:
        f.write(",".join(header) + "\n")
        np.savetxt(f, np.concatenate([frames[:, None] * 1000.0, rows], axis=1), fmt=fmt)


def write_commands(
    out_dir: str | Path,
    *,
    seed: int = 0,
    users: int = 5,
    repetitions: int = 3,
) -> list[Path]:
    """Write the command recordings and their labels into ``out_dir/commands/``.

    Parameters
    ----------
    out_dir
        Folder that gets (or already has) a ``commands/`` subfolder; files there are replaced.
    seed
        Non-negative integer seed of every random choice (recorded in the manifest).
    users
        How many of :data:`DEMO_USERS` perform (1 to 5).
    repetitions
        Performances of each command per user (1 to 20).

    Returns
    -------
    list of Path
        ``labels.csv``, then one ``<user>_body_world.csv`` per user, then
        ``commands_manifest.json``.

    Raises
    ------
    GestureDataError
        A bad seed, user or repetition count, or a folder that cannot be written.
    """
    for name, v, lo, hi in (
        ("users", users, 1, len(DEMO_USERS)),
        ("repetitions", repetitions, 1, 20),
    ):
        if isinstance(v, bool) or not isinstance(v, (int, np.integer)) or not lo <= v <= hi:
            raise GestureDataError(
                f"write_commands: {name} must be an integer from {lo} to {hi}, got {v!r}",
                field=name,
                value=v,
            )
    if isinstance(seed, bool) or not isinstance(seed, (int, np.integer)) or seed < 0:
        raise GestureDataError(
            f"demo seed must be a non-negative integer, got {seed!r}", field="seed", value=seed
        )
    out = Path(out_dir) / "commands"
    try:
        out.mkdir(parents=True, exist_ok=True)
    except OSError as err:
        raise GestureDataError(f"cannot create {out}: {err}", path=out) from err
    files: list[Path] = []
    label_rows: list[list[str]] = []
    info: list[dict[str, object]] = []
    for user in DEMO_USERS[:users]:
        rng = stream_rng(int(seed), f"commands/{user.name}", "motion")
        frames, ch, labels = _performance(user, int(repetitions), rng)
        pts = _mediapipe_points(pose_points(user.body, ch))
        noise = stream_rng(int(seed), f"commands/{user.name}", "noise")
        pts = pts + noise.normal(0.0, user.noise_m, pts.shape)
        path = out / f"{user.name}_body_world.csv"
        _write_csv(path, frames, pts)
        files.append(path)
        label_rows += [[path.name, user.name, c, f"{a:.4f}", f"{b:.4f}"] for c, a, b in labels]
        info.append(
            {
                "user": user.name,
                "file": path.name,
                "sha256": sha256_path(path),
                "frames": int(frames.size),
                "tempo": user.tempo,
                "amplitude": user.amplitude,
                "noise_m": user.noise_m,
                "height_m": user.body.height_m,
                "gestures": len(labels),
            }
        )
    labels_path = out / LABELS_NAME
    with atomic_file(labels_path) as tmp, tmp.open("w", newline="") as f:
        w = csv.writer(f)
        w.writerow(["recording", "user", "label", "start_s", "stop_s"])
        w.writerows(label_rows)
    manifest = out / "commands_manifest.json"
    doc = {
        "generator": "gesturedata demo (commands, Yan et al. (2012))",
        "seed": int(seed),
        "rate_hz": COMMANDS_HZ,
        "repetitions": int(repetitions),
        "commands": list(COMMANDS),
        "layout": "MEDIAPIPE_33",
        "users": info,
    }
    with atomic_file(manifest) as tmp:
        tmp.write_text(json.dumps(doc, indent=2) + "\n")
    return [labels_path, *files, manifest]
