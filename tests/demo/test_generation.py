"""Determinism, the truth behind the demo, argument checks and the CLI verb."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

from gesturedata.cli import main
from gesturedata.demo import (
    DEMO_FILES,
    MANIFEST_NAME,
    QUESTIONNAIRE_NAME,
    demo_speaker,
    missing_files,
    true_keypoints,
    write_demo,
)
from gesturedata.demo.camera import camera_info, project
from gesturedata.errors import GestureDataError
from gesturedata.layouts import bones, index
from gesturedata.util.files import sha256_path

LAYOUT = "BODY_25+HANDS"


@pytest.mark.slow
def test_same_seed_gives_identical_bytes_other_seed_other_bytes(tmp_path: Path) -> None:
    # short recordings take every code path of the full two minutes (all faults included)
    first = write_demo(tmp_path / "first", seed=7, duration_s=20.0)
    again = write_demo(tmp_path / "again", seed=7, duration_s=20.0)
    other = write_demo(tmp_path / "other", seed=8, duration_s=20.0)
    assert [p.name for p in first[: len(DEMO_FILES)]] == list(DEMO_FILES)
    for p, q, r in zip(first, again, other, strict=True):
        assert sha256_path(p) == sha256_path(q), p.name
        if p.name != "demo_manifest.json":
            assert sha256_path(p) != sha256_path(r), p.name
    manifest = json.loads((tmp_path / "first" / "demo_manifest.json").read_text())
    assert manifest["seed"] == 7 and manifest["duration_s"] == 20.0
    assert all(
        manifest["files"][f]["sha256"] == sha256_path(p)
        for f, p in zip(DEMO_FILES, first, strict=False)
    )


def test_truth_has_rigid_bones_and_faces_the_camera() -> None:
    times, pts = true_keypoints("speaker_b", duration_s=30.0)
    assert pts.shape == (900, 67, 3) and np.all(np.isfinite(pts))
    np.testing.assert_allclose(np.diff(times), 1 / 30)
    upper = {index(LAYOUT, n) for n in ("Neck", "RShoulder", "LShoulder")}
    lower = {index(LAYOUT, n) for n in ("MidHip", "RHip", "LHip")}
    for a, b in bones(LAYOUT):
        if (a in upper and b in lower) or (a in lower and b in upper):
            continue  # the pelvis turns under the torso: chest-to-hip bones are not rigid
        length = np.linalg.norm(pts[:, a] - pts[:, b], axis=1)
        assert np.ptp(length) < 1e-9, (a, b)
    left, right = pts[:, index(LAYOUT, "LShoulder")], pts[:, index(LAYOUT, "RShoulder")]
    assert np.all(left[:, 0] > right[:, 0])  # person's left = image right (optical x right)
    nose, neck = pts[:, index(LAYOUT, "Nose")], pts[:, index(LAYOUT, "Neck")]
    assert np.all(nose[:, 2] < neck[:, 2])  # the face is toward the camera
    assert 1.8 < np.median(pts[:, index(LAYOUT, "MidHip"), 2]) < 2.6
    px = project(pts[:, :8])
    assert np.all((px[..., 0] > 0) & (px[..., 0] < camera_info().width))


def test_beats_move_the_hands_in_front_of_the_torso() -> None:
    motion = demo_speaker("speaker_a", duration_s=60.0)
    s = motion.schedule
    assert np.all((s.beat_duration_s >= 0.5) & (s.beat_duration_s <= 1.0))
    assert len(s.beat_start_s) > 25  # a conversational rhythm: a beat every second or two
    assert s.phrase_hands.all(axis=1).any() and (~s.phrase_hands.all(axis=1)).any()
    t = np.arange(0.0, 60.0, 1 / 30)
    pts = motion.keypoints(t)
    wrist, shoulder = pts[:, index(LAYOUT, "RWrist")], pts[:, index(LAYOUT, "RShoulder")]
    in_phrase = np.zeros(t.shape, bool)
    for a, b, (_, right) in zip(s.phrase_start_s, s.phrase_stop_s, s.phrase_hands, strict=True):
        in_phrase |= right & (t >= a + 0.5) & (t < b - 0.6)
    forward = shoulder[:, 2] - wrist[:, 2]  # how far the wrist is in front of the shoulder
    assert np.median(forward[in_phrase]) > 0.15 > np.median(forward[~in_phrase])
    speed = np.linalg.norm(np.diff(wrist, axis=0), axis=1) * 30
    assert speed.max() < 3.0 and np.quantile(speed[in_phrase[1:]], 0.9) > 0.2  # m/s


def test_bad_arguments_are_gesturedata_errors(tmp_path: Path) -> None:
    with pytest.raises(GestureDataError, match="duration"):
        write_demo(tmp_path, duration_s=5.0)
    with pytest.raises(GestureDataError, match="seed"):
        write_demo(tmp_path, seed=-3)
    with pytest.raises(GestureDataError, match="speaker_a, speaker_b, speaker_c"):
        demo_speaker("speaker_z")
    assert not any(tmp_path.iterdir())  # nothing written


def test_cli_if_missing_skips_a_complete_folder(
    demo_recordings: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    before = {p.name: p.stat().st_mtime_ns for p in demo_recordings.iterdir()}
    main(["demo", "-o", str(demo_recordings), "--if-missing", "--json"])
    doc = json.loads(capsys.readouterr().out)
    assert doc["skipped"] is True and doc["written"] == []
    assert {p.name: p.stat().st_mtime_ns for p in demo_recordings.iterdir()} == before
    assert missing_files(demo_recordings) == []


@pytest.mark.slow  # several seconds: the fuller target (make test-slow, CI)
def test_cli_writes_into_an_empty_folder(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    out = tmp_path / "rec"
    main(["demo", "-o", str(out), "--duration", "20", "--seed", "4", "--if-missing", "--json"])
    doc = json.loads(capsys.readouterr().out)
    written = {Path(p).name for p in doc["written"]}
    assert doc["skipped"] is False
    assert {*DEMO_FILES, QUESTIONNAIRE_NAME, "labels.csv", MANIFEST_NAME} <= written
    assert missing_files(out) == []


def test_cli_usage_error_exits_2(tmp_path: Path) -> None:
    with pytest.raises(SystemExit) as exc:
        main(["demo", "-o", str(tmp_path), "--duration", "1"])
    assert exc.value.code == 2
