"""Limits (clipped with a warning count, never silently), the robot check, the --force rule, and
the other sources: a trajectory parquet, a generated dataset, a NAO dataset."""

from __future__ import annotations

import dataclasses
import hashlib
import json
import xml.etree.ElementTree as ET
from pathlib import Path

import numpy as np
import pytest
from _data import JOINTS, in_limits_trajectory

from gesturedata import ingest
from gesturedata.cli import main
from gesturedata.dataset.folder import DatasetRecording, write_dataset
from gesturedata.dataset.trajectory_io import write_trajectory
from gesturedata.errors import DatasetError, GestureDataWarning
from gesturedata.ingest.animations import read_qianim
from gesturedata.robot_export import export_naoqi, export_qianim, export_ros2

# Pepper's documented limits (Aldebaran, "Pepper - Joints"; URDF): LShoulderRoll upper 1.56207
# rad (89.5°), HeadYaw maximum speed 7.33998 rad/s; NAO's LShoulderRoll upper 1.32645 rad (76°)
PEPPER_LSHOULDERROLL_MAX = 1.56207
PEPPER_HEADYAW_VMAX = 7.33998
NAO_LSHOULDERROLL_MAX = 1.32645
EDITOR = "{http://www.aldebaran.com/animation/editor}"
LSR, HY = JOINTS.index("LShoulderRoll"), JOINTS.index("HeadYaw")


def _run(capsys: pytest.CaptureFixture[str], *args: str) -> tuple[int, str, str]:
    with pytest.raises(SystemExit) as exc:
        main(list(args))
        raise SystemExit(0)
    out, err = capsys.readouterr()
    return (0 if exc.value.code is None else int(exc.value.code)), out, err


@pytest.fixture
def beyond(tmp_path: Path) -> tuple[Path, np.ndarray]:
    """A dataset whose r0 has 5 values of LShoulderRoll at 2.0 rad (beyond Pepper's 1.56207)
    and a 1.5 rad step of HeadYaw within one frame (3 times what 7.34 rad/s allows at 15 Hz)."""
    traj = in_limits_trajectory([21], seed=3)
    q = traj.q.copy()
    q[3:8, LSR] = 2.0
    q[12:, HY] += 1.5
    traj = dataclasses.replace(traj, q=q)
    path = write_dataset(
        tmp_path / "ds", [DatasetRecording("r0", "anna", traj)], params={"rate_hz": 15.0}
    )
    return path, q


def test_values_beyond_the_limits_are_clipped_and_counted(beyond, tmp_path):
    path, q = beyond
    with pytest.warns(GestureDataWarning, match=r"clipped to a position limit: LShoulderRoll 5"):
        res = export_qianim(path, tmp_path / "anim")
    assert res.limits["position_clipped"] == {"LShoulderRoll": 5}
    assert res.limits["velocity_limited"]["HeadYaw"] >= 1
    meta = json.loads((tmp_path / "anim" / "export.json").read_text())
    assert meta["limits"] == res.limits and meta["robot"] == "pepper" and meta["rate_hz"] == 15.0
    back = read_qianim(tmp_path / "anim" / "r0_000.qianim").q
    assert back[:, LSR].max() <= PEPPER_LSHOULDERROLL_MAX + 1e-6
    # frames 3 and 4 ramp up at LShoulderRoll's 9.22756 rad/s (0.615 rad a frame) from ~0.4 rad
    np.testing.assert_allclose(back[5:8, LSR], PEPPER_LSHOULDERROLL_MAX, atol=1e-6)
    assert (np.abs(np.diff(back[:, LSR])) * 15.0).max() <= 9.22756 + 1e-5
    steps = np.abs(np.diff(back[:, HY])) * 15.0
    assert steps.max() <= PEPPER_HEADYAW_VMAX + 1e-5
    # everything else is written as it was
    other = [j for j in range(14) if j not in (LSR, HY)]
    assert np.abs(back[:, other] - q[:, other]).max() < 1e-6


def test_ros2_and_naoqi_exports_are_limited_too(beyond, tmp_path):
    path, _ = beyond
    with pytest.warns(GestureDataWarning, match="beyond pepper's limits"):
        export_ros2(path, tmp_path / "m.mcap")
    states = ingest.read(tmp_path / "m.mcap").joints
    assert states is not None
    assert states.q[:, LSR].max() <= PEPPER_LSHOULDERROLL_MAX
    assert (np.abs(np.diff(states.q[:, HY])) * 15.0).max() <= PEPPER_HEADYAW_VMAX * (1 + 1e-9)
    with pytest.warns(GestureDataWarning):
        export_naoqi(path, tmp_path / "p.py")
    doc = json.loads((tmp_path / "p.json").read_text())
    assert max(doc["motions"][0]["angleLists"][LSR]) <= PEPPER_LSHOULDERROLL_MAX
    assert doc["metadata"]["limits"]["position_clipped"] == {"LShoulderRoll": 5}


def test_in_limits_data_exports_without_a_warning(dataset, tmp_path, recwarn):
    export_ros2(dataset, tmp_path / "m.mcap")
    assert not [w for w in recwarn if issubclass(w.category, GestureDataWarning)]


def test_another_robot_is_refused(dataset, tmp_path, capsys):
    code, out, err = _run(
        capsys,
        "export",
        str(dataset),
        "--to",
        "ros2",
        "--robot",
        "nao",
        "-o",
        str(tmp_path / "m.mcap"),
    )
    assert code == 1 and out == ""
    assert err.startswith("error: ") and err.count("\n") == 1 and "Traceback" not in err
    assert "robot 'pepper', not 'nao'" in err and "--robot" in err
    assert not (tmp_path / "m.mcap").exists()
    code, out, _ = _run(
        capsys,
        "export",
        str(dataset),
        "--to",
        "qianim",
        "--robot",
        "nao",
        "-o",
        str(tmp_path / "q"),
        "--json",
    )
    assert code == 1 and json.loads(out)["kind"] == "DatasetError"
    with pytest.raises(DatasetError, match="not 'nao'"):
        export_naoqi(dataset, tmp_path / "p.py", robot="nao")


@pytest.mark.parametrize(
    ("fmt", "name", "existing"),
    [
        ("qianim", "q", "q"),
        ("ros2", "m.mcap", "m.mcap"),
        ("ros1", "m.bag", "m.bag"),
        ("naoqi", "p.py", "p.json"),
    ],
)
def test_an_existing_output_is_refused_without_force(
    dataset, tmp_path, capsys, fmt, name, existing
):
    target = tmp_path / existing
    if fmt == "qianim":
        target.mkdir()
        (target / "mine.txt").write_text("keep")
    else:
        target.write_text("keep")
    out = tmp_path / name
    code, _, err = _run(capsys, "export", str(dataset), "--to", fmt, "-o", str(out))
    assert code == 1 and "already exists; pass --force" in err
    assert (target / "mine.txt" if fmt == "qianim" else target).read_text() == "keep"
    code, stdout, _ = _run(capsys, "export", str(dataset), "--to", fmt, "-o", str(out), "--force")
    assert code == 0 and stdout.startswith(f"wrote {out}")
    assert not (target / "mine.txt").exists() if fmt == "qianim" else target.read_bytes() != b"keep"


def test_a_trajectory_parquet_exports(tmp_path, capsys):
    traj = write_trajectory(in_limits_trajectory([12, 9], seed=5), tmp_path / "t.parquet")
    code, out, _ = _run(
        capsys, "export", str(traj), "--to", "ros2", "-o", str(tmp_path / "m.mcap"), "--json"
    )
    doc = json.loads(out)
    assert code == 0 and doc["items"] == 2 and doc["frames"] == 21 and doc["rate_hz"] == 15.0
    assert doc["source"] == {
        "path": str(traj),
        "kind": "trajectory",
        "sha256": hashlib.sha256(traj.read_bytes()).hexdigest(),
    }
    states = ingest.read(tmp_path / "m.mcap").joints
    assert states is not None
    np.testing.assert_array_equal(states.q, in_limits_trajectory([12, 9], seed=5).q)
    code, out, _ = _run(
        capsys,
        "export",
        str(traj),
        "--to",
        "qianim",
        "--per",
        "recording",
        "-o",
        str(tmp_path / "q"),
    )
    assert code == 0 and (tmp_path / "q" / "t.qianim").is_file()


def test_a_generated_dataset_exports(dataset, tmp_path, capsys):
    model, gen = tmp_path / "model", tmp_path / "gen"
    assert _run(capsys, "train", str(dataset), "--generator", "rules", "-o", str(model))[0] == 0
    assert _run(capsys, "generate", str(model), "--seconds", "3", "-o", str(gen))[0] == 0
    code, out, _ = _run(
        capsys, "export", str(gen), "--to", "qianim", "-o", str(tmp_path / "q"), "--json"
    )
    doc = json.loads(out)
    assert code == 0 and doc["robot"] == "pepper" and doc["rate_hz"] == 15.0
    files = sorted(p.name for p in (tmp_path / "q").glob("*.qianim"))
    assert len(files) == doc["items"] >= 1
    back = read_qianim(tmp_path / "q" / files[0])
    assert back.n_frames >= 40  # 3 s at 15 Hz, in units of 4 frames


def test_a_nao_dataset_gets_nao_limits(tmp_path):
    traj = dataclasses.replace(in_limits_trajectory([15], seed=2), robot="nao")
    q = traj.q.copy()
    q[:, LSR] = 1.4  # inside Pepper's range, beyond NAO's 1.32645
    path = write_dataset(
        tmp_path / "ds",
        [DatasetRecording("n0", "anna", dataclasses.replace(traj, q=q))],
        params={"rate_hz": 15.0},
    )
    with pytest.warns(GestureDataWarning, match="beyond nao's limits"):
        res = export_qianim(path, tmp_path / "q", robot="nao")
    assert res.robot == "nao" and res.limits["position_clipped"] == {"LShoulderRoll": 15}
    back = read_qianim(tmp_path / "q" / "n0_000.qianim")
    np.testing.assert_allclose(back.q[:, LSR], NAO_LSHOULDERROLL_MAX, atol=1e-6)


def test_played_curves_keep_the_speed_limit_between_keys(beyond, tmp_path):
    """The reader's own Bézier sampler, 100 samples a frame: between the keys too, no joint
    passes its maximum speed (HeadYaw ramps at its limit after the 1.5 rad step)."""
    from gesturedata.ingest.animations._curves import sample_curve
    from gesturedata.ingest.animations.qianim import curves_of, parse_xml

    path, _ = beyond
    with pytest.warns(GestureDataWarning):
        export_qianim(path, tmp_path / "anim")
    file = tmp_path / "anim" / "r0_000.qianim"
    meta = json.loads((tmp_path / "anim" / "export.json").read_text())
    assert meta["straight_segments"] >= 1
    curves, _ = curves_of(parse_xml(file), file)
    by_name = {c.actuator: c for c in curves}
    fine = np.linspace(0, 20, 2001)  # frames
    speed = np.abs(np.diff(sample_curve(by_name["HeadYaw"], fine))) / np.diff(fine) * 15.0
    assert speed.max() <= PEPPER_HEADYAW_VMAX * (1 + 1e-6), speed.max()
    root = ET.parse(file).getroot()
    kinds = {t.get(f"{EDITOR}interpType") for t in root.iter("Tangent")}
    assert kinds == {"bezier_auto", "bezier"}  # both kinds occur in SoftBank's files
