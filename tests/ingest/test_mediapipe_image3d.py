"""MediaPipe image landmarks lifted to metric 3-D (issue 25).

Oracles: the world landmarks MediaPipe wrote for the same shared FLESH trials (the arm joint
angles after retargeting, image vs world), and image landmarks projected here from those world
landmarks with an aspect and depth scale chosen by the test (the estimate must recover them).
"""

from __future__ import annotations

import json
import shutil
import warnings
from pathlib import Path

import numpy as np
import pytest
from click.testing import CliRunner

from gesturedata.cli import _group
from gesturedata.errors import GestureDataWarning, IngestError
from gesturedata.ingest import ReadOptions, read, read_mediapipe
from gesturedata.ingest._mediapipe_lift import SHOULDER_WIDTH_M, estimate_lift, lift_landmarks
from gesturedata.pipeline import PipelineOptions, recording_to_trajectory

ARM = tuple(
    f"{s}{j}" for s in "LR" for j in ("ShoulderPitch", "ShoulderRoll", "ElbowYaw", "ElbowRoll")
)
TRIAL = "0_1_trial_24_p0_lopen_combinatie_video_raw_cam2.avi"


def _flesh(shared_data: Path) -> Path:
    return shared_data / "keypoints" / "mediapipe_flesh"


def _csv(path: Path) -> np.ndarray:
    """A MediaPipe CSV's numbers (header skipped; empty cells NaN)."""
    lines = path.read_text().splitlines()[1:]
    rows = [[float(c) if c.strip() else np.nan for c in ln.split(",")] for ln in lines if ln]
    return np.array(rows)


def _arm_angles(path: Path, **read_options: object) -> np.ndarray:
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", GestureDataWarning)
        opts = PipelineOptions(read=ReadOptions(**read_options))  # type: ignore[arg-type]
        traj = recording_to_trajectory(path, opts).trajectory
    return traj.q[:, [traj.joints.index(j) for j in ARM]]


@pytest.mark.parametrize("image_size", [None, (1080, 1920)], ids=["estimated", "given"])
def test_arm_angles_from_image_landmarks_match_the_world_landmarks(
    shared_data: Path, image_size: tuple[int, int] | None
) -> None:
    """Every shared trial: image landmarks lifted vs MediaPipe's world landmarks, retargeted the
    same way; the issue asks for 8 degrees at the median (measured 3.9 estimated, 3.1 given)."""
    diffs = []
    for body in sorted(_flesh(shared_data).glob("*_body.csv")):
        world = _arm_angles(body)
        options = {"image_coords": True} | ({"image_size": image_size} if image_size else {})
        image = _arm_angles(body, **options)
        assert image.shape == world.shape
        diffs.append(np.degrees(np.abs(image - world)))
    d = np.concatenate(diffs)
    assert np.median(d) < 8.0, np.median(d)
    assert np.median(d) < (4.5 if image_size is None else 3.6)  # the documented figures
    assert np.percentile(d, 95) < 20.0


def _stick_figure(n: int, rng: np.random.Generator) -> np.ndarray:
    """(n, 33, 3) metres of a moving body of constant bone lengths (camera axes: x right, y down,
    z away): the torso turns about the vertical, the arms swing in every direction; 3 mm noise.
    Only the landmarks the lift uses are placed (shoulders, elbows, wrists, hips)."""
    t = np.arange(n) / 30.0
    yaw = 0.5 * np.sin(2 * np.pi * 0.13 * t)
    across = np.stack([np.cos(yaw), np.zeros(n), np.sin(yaw)], axis=-1)  # the body's left
    pts = np.zeros((n, 33, 3))
    for side, sign in ((0, 1.0), (1, -1.0)):
        shoulder = sign * 0.19 * across + np.array([0.0, -0.5, 0.0])
        phase = rng.uniform(0, 2 * np.pi, 4)
        up_a = 0.9 + 0.8 * np.sin(2 * np.pi * 0.31 * t + phase[0])  # from hanging down
        up_b = sign * 0.6 + 0.9 * np.sin(2 * np.pi * 0.23 * t + phase[1])
        upper = np.stack(
            [np.sin(up_a) * np.cos(up_b), np.cos(up_a), np.sin(up_a) * np.sin(up_b)], -1
        )
        fo_a = 1.2 + 0.9 * np.sin(2 * np.pi * 0.41 * t + phase[2])
        fo_b = 1.0 * np.sin(2 * np.pi * 0.19 * t + phase[3])
        fore = np.stack(
            [np.sin(fo_a) * np.cos(fo_b), np.cos(fo_a), np.sin(fo_a) * np.sin(fo_b)], -1
        )
        pts[:, 11 + side] = shoulder
        pts[:, 13 + side] = shoulder + 0.30 * upper
        pts[:, 15 + side] = pts[:, 13 + side] + 0.27 * fore
        pts[:, 23 + side] = sign * 0.12 * across
    return pts + rng.normal(0.0, 0.003, pts.shape)


@pytest.mark.parametrize("aspect", [16 / 9, 9 / 16, 4 / 3])
def test_the_aspect_and_depth_scale_of_projected_landmarks_are_recovered(aspect: float) -> None:
    rng = np.random.default_rng(7)
    body = _stick_figure(600, rng)
    height_m, k = 2.4, 0.28  # the picture spans 2.4 m vertically; z in units of a * k heights
    width_m = height_m * aspect
    img = np.ones((body.shape[0], 33, 4))
    img[..., 0] = body[..., 0] / width_m + 0.5
    img[..., 1] = body[..., 1] / height_m + 0.5
    img[..., 2] = body[..., 2] / (width_m * k)
    lift = estimate_lift(img)
    assert lift.aspect_source == "estimated" and lift.frames_used == 600
    assert lift.aspect == pytest.approx(aspect, rel=0.03)
    assert lift.depth_scale == pytest.approx(k, rel=0.06)
    assert lift.aspect_range[0] <= aspect <= lift.aspect_range[1]
    assert lift.confidence == "high"
    # metric scale: the prior over this body's shoulder width (0.38 m)
    assert lift.metres_per_height == pytest.approx(height_m * SHOULDER_WIDTH_M / 0.38, rel=0.02)
    # lifted, the body has its bone lengths back (up to the prior's scale)
    lifted, _ = lift_landmarks(img, np.full((img.shape[0], 42, 3), np.nan), lift)
    fore = np.linalg.norm(lifted[:, 15] - lifted[:, 13], axis=-1) * 0.38 / SHOULDER_WIDTH_M
    assert np.median(fore) == pytest.approx(0.27, rel=0.03) and np.std(fore) < 0.01


def test_a_trial_without_world_files_reads_as_metric_3d_with_its_lift_recorded(
    shared_data: Path, tmp_path: Path
) -> None:
    for suffix in ("_body.csv", "_hands.csv"):
        shutil.copy(_flesh(shared_data) / f"{TRIAL}{suffix}", tmp_path / f"{TRIAL}{suffix}")
    rec = read(tmp_path / f"{TRIAL}_body.csv", ReadOptions(image_size=(1080, 1920)))
    seq = rec.people
    assert seq is not None and seq.space == "metric" and seq.points.shape[-1] == 3
    step = next(s for s in seq.provenance.steps if s["step"] == "monocular_lift")
    assert step["aspect"] == pytest.approx(0.5625) and step["aspect_source"] == "image_size"
    assert step["depth"] == "monocular" and step["scale_prior"].startswith("shoulder width")
    shoulders = np.linalg.norm(seq.points[:, 0, 11] - seq.points[:, 0, 12], axis=-1)
    ok = (seq.confidence[:, 0, 11] > 0.8) & (seq.confidence[:, 0, 12] > 0.8)
    assert np.median(shoulders[ok]) == pytest.approx(SHOULDER_WIDTH_M, rel=0.02)
    # hands lifted with the body: each hand's wrist lies near the body's wrist of its side
    for lo, wrist in ((33, 15), (54, 16)):
        both = (seq.confidence[:, 0, lo] > 0) & (seq.confidence[:, 0, wrist] > 0.5)
        gap = np.linalg.norm(seq.points[both, 0, lo] - seq.points[both, 0, wrist], axis=-1)
        assert both.sum() > 50 and np.median(gap) < 0.05
    # world=False still gives the image coordinates as they are
    raw = read_mediapipe(tmp_path / TRIAL, world=False).people
    assert raw is not None and raw.space == "normalized" and raw.points.shape[-1] == 2


def test_too_few_frames_with_both_arms_asks_for_the_image_size(
    shared_data: Path, tmp_path: Path
) -> None:
    lines = (_flesh(shared_data) / f"{TRIAL}_body.csv").read_text().splitlines()
    (tmp_path / f"{TRIAL}_body.csv").write_text("\n".join(lines[:21]) + "\n")  # 20 frames
    with pytest.raises(IngestError, match=r"only 20 frames show both arms.*--image-size"):
        read(tmp_path / f"{TRIAL}_body.csv")
    # with the size given, the depth scale falls back to the documented prior
    rec = read(tmp_path / f"{TRIAL}_body.csv", ReadOptions(image_size=(1080, 1920)))
    assert rec.people is not None
    step = next(s for s in rec.people.provenance.steps if s["step"] == "monocular_lift")
    assert step["depth_source"] == "prior"


def test_cli_image_options_reach_the_reader_and_the_shape_error_says_monocular(
    shared_data: Path, tmp_path: Path
) -> None:
    body = _flesh(shared_data) / f"{TRIAL}_body.csv"
    bad = CliRunner().invoke(
        _group, ["retarget", str(body), "-o", str(tmp_path / "t.parquet"), "--image-size", "1080"]
    )
    assert bad.exit_code == 2 and "is not WIDTHxHEIGHT" in bad.output
    out = tmp_path / "t.parquet"
    args = ["retarget", str(body), "-o", str(out), "--image-coords", "--image-size", "1080x1920"]
    res = CliRunner().invoke(_group, [*args, "--json"])
    assert res.exit_code == 0, res.output
    doc = json.loads(res.stdout)
    assert {se["depth"] for se in doc["shape_error"].values()} == {"monocular"}
    lift = next(s for s in doc["steps"] if s["step"] == "monocular_lift")
    assert lift["aspect_source"] == "image_size"
    # without --image-coords the world landmarks are read: no lift, no monocular depth
    res = CliRunner().invoke(_group, ["retarget", str(body), "-o", str(out), "--force", "--json"])
    doc = json.loads(res.stdout)
    assert not any(s["step"] == "monocular_lift" for s in doc["steps"])
    assert all("depth" not in se for se in doc["shape_error"].values())
