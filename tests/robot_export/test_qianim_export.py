"""qianim export: read back by the project's own reader, structured like SoftBank's own files."""

from __future__ import annotations

import json
import xml.etree.ElementTree as ET
from pathlib import Path

import numpy as np
import pytest
from _data import JOINTS

from gesturedata.dataset.folder import read_dataset
from gesturedata.ingest.animations import read_qianim
from gesturedata.robot_export import auto_tangents, export_qianim
from gesturedata.types import JointTrajectory

SOFTBANK = Path(__file__).parents[2] / ".." / "shared" / "data" / "robot_animations"
SOFTBANK = SOFTBANK / "qianim_softbank_solitaries"
EDITOR = "{http://www.aldebaran.com/animation/editor}"

needs_shared = pytest.mark.skipif(
    not SOFTBANK.is_dir(), reason="../shared/data (SoftBank .qianim files) is absent"
)


def _interp_type(tangent: ET.Element) -> str | None:
    """``editor:interpType`` whichever editor namespace URI the file declares."""
    return next((v for k, v in tangent.attrib.items() if k.endswith("}interpType")), None)


def _frames(path: Path) -> dict[str, JointTrajectory]:
    ds = read_dataset(path)
    return {n: ds.trajectory(n) for n in ds.recording_names()}


def test_one_animation_per_unit_sequence_reads_back_to_the_same_angles(dataset, tmp_path):
    out = export_qianim(dataset, tmp_path / "anim")
    names = sorted(p.name for p in (tmp_path / "anim").iterdir())
    # r0 has two segments, r1 one: three unit sequences, and the metadata file
    assert names == ["export.json", "r0_000.qianim", "r0_001.qianim", "r1_000.qianim"]
    assert out.items == 3 and out.per == "sequence"
    trajs = _frames(dataset)
    worst = 0.0
    for name, rec, seg in [("r0_000", "r0", 0), ("r0_001", "r0", 1), ("r1_000", "r1", 0)]:
        t = trajs[rec]
        rows = t.segments == seg
        back = read_qianim(tmp_path / "anim" / f"{name}.qianim")
        assert back.joints == JOINTS
        # one key per frame at the data's 15 Hz: the reader samples once per frame
        assert back.n_frames == rows.sum()
        np.testing.assert_allclose(back.times, t.times[rows] - t.times[rows][0], atol=1e-12)
        worst = max(worst, float(np.abs(back.q - t.q[rows]).max()))
    assert worst < 1e-6, worst


def test_one_animation_per_recording_holds_its_gap(dataset, tmp_path):
    export_qianim(dataset, tmp_path / "anim", per="recording")
    t = _frames(dataset)["r0"]
    back = read_qianim(tmp_path / "anim" / "r0.qianim")
    # key frames are the data's frames on the 15 fps grid (the 1 s gap is 15 frames long)
    key_frames = np.rint((t.times - t.times[0]) * 15).astype(int)
    assert key_frames[-1] == back.n_frames - 1
    assert np.abs(back.q[key_frames] - t.q).max() < 1e-6
    meta = json.loads((tmp_path / "anim" / "export.json").read_text())
    assert [i["file"] for i in meta["items"]] == ["r0.qianim", "r1.qianim"]
    assert meta["per"] == "recording"


def test_another_fps_resamples_linearly(dataset, tmp_path):
    export_qianim(dataset, tmp_path / "anim", fps=25)
    t = _frames(dataset)["r1"]
    root = ET.parse(tmp_path / "anim" / "r1_000.qianim").getroot()
    assert {c.get("fps") for c in root.iter("ActuatorCurve")} == {"25"}
    back = read_qianim(tmp_path / "anim" / "r1_000.qianim")
    # 17 frames at 15 Hz last 16/15 s: frames 0 … 26 at 25 fps, each a key
    assert back.n_frames == 27
    expect = np.stack([np.interp(np.arange(27) / 25, t.times, t.q[:, j]) for j in range(14)], 1)
    assert np.abs(back.q - expect).max() < 1e-6


def _structure(root: ET.Element) -> dict[str, set[str]]:
    """Element name -> the attribute names it carries anywhere in the document."""
    out: dict[str, set[str]] = {}
    for e in root.iter():
        out.setdefault(e.tag, set()).update(e.attrib)
    return out


@needs_shared
def test_structure_is_that_of_softbank_files(dataset, tmp_path):
    export_qianim(dataset, tmp_path / "anim")
    ours = ET.parse(tmp_path / "anim" / "r0_000.qianim").getroot()
    real = ET.parse(SOFTBANK / "Funny_01.qianim").getroot()
    assert _structure(ours) == _structure(real)
    assert ours.attrib == real.attrib  # typeVersion="2.0"
    real_curves = {c.get("actuator"): c for c in real.iter("ActuatorCurve")}
    for curve in ours.iter("ActuatorCurve"):
        name = curve.get("actuator")
        twin = real_curves[name]  # every actuator name is one of SoftBank's
        for a in ("unit", "mute", "alwaysVisible"):
            assert curve.get(a) == twin.get(a), (name, a)
        assert curve.get("fps") == "15"
        keys = list(curve.iter("Key"))
        sides = [[t.get("side") for t in k.iter("Tangent")] for k in keys]
        # as in SoftBank's files: the first key has only a right tangent, the last only a left
        assert sides[0] == ["right"] and sides[-1] == ["left"]
        assert all(s == ["left", "right"] for s in sides[1:-1])
        kinds = {t.get(f"{EDITOR}interpType") for t in curve.iter("Tangent")}
        assert kinds == {"bezier_auto"}
        frames = [int(k.get("frame")) for k in keys]
        assert frames == list(range(len(keys)))
        for k in keys[1:-1]:
            left, right = k.iter("Tangent")
            assert float(left.get("abscissaParam")) == pytest.approx(-1 / 3)
            assert float(right.get("abscissaParam")) == pytest.approx(1 / 3)


@needs_shared
def test_tangents_follow_choregraphe_rule_of_all_softbank_files():
    """Oracle: the 6,372 bezier_auto tangents Choregraphe wrote into SoftBank's 20 files."""
    checked = 0
    worst = 0.0
    for path in sorted(SOFTBANK.glob("*.qianim")):
        for curve in ET.parse(path).getroot().iter("ActuatorCurve"):
            keys = list(curve.iter("Key"))
            frames = np.array([float(k.get("frame")) for k in keys])
            values = np.array([float(k.get("value")) for k in keys])
            left, right = auto_tangents(frames, values)
            for i, key in enumerate(keys):
                for tan in key.iter("Tangent"):
                    if _interp_type(tan) != "bezier_auto":
                        continue  # hand-edited tangents
                    ours = (left if tan.get("side") == "left" else right)[i]
                    real = [float(tan.get("abscissaParam")), float(tan.get("ordinateParam"))]
                    worst = max(worst, float(np.abs(ours - real).max()))
                    checked += 1
    assert checked == 6372
    assert worst < 1e-4, worst  # the files print 6 to 9 significant digits
