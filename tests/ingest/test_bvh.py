"""BVH reader: every shared BVH file, forward kinematics against two independent oracles (a
per-joint 4x4 matrix chain written here, and bvhio), odd layouts, and bad input."""

from __future__ import annotations

import re
from pathlib import Path

import numpy as np
import pytest

from gesturedata.errors import IngestError
from gesturedata.ingest import ReadOptions, inspect, read
from gesturedata.ingest._bvh_fk import additive_position_joints, forward_kinematics
from gesturedata.ingest._bvh_parse import parse_bvh

# frames, joints (ROOT + JOINT), frame time, rig, unit, up — from the files and MANIFEST.md
EXPECTED = {
    "cmu_13_26_direct_traffic_wave__mb_rig.bvh": (3029, 31, 0.0083333, "motionbuilder", "cmu", "y"),
    "cmu_13_14_laugh__daz_rig_cm.bvh": (2425, 43, 0.00833333, "daz", "cm", "y"),
    "cmu_131_01_mj_start_walk_stop__3dsmax_rig_metres.bvh": (
        995, 31, 0.008333, "biovision_3dsmax", "m", "y",
    ),
    "test_mocapbank.bvh": (455, 19, 0.033333, "biovision_3dsmax", "cm", "y"),
    "test_freebvh.bvh": (69, 55, 0.0333333, "motionbuilder", "cm", "y"),
    "zup_xzy_spine3_rig__pybvh_example.bvh": (75, 24, 0.033333, "motionbuilder", "inch", "z"),
    "odd_blank_lines_tabs_2frames__bvhio_example.bvh": (
        2, 18, 0.033333, "biovision_uparm", None, "y",
    ),
    "odd_single_frame_dotted_names__makehuman_tpose.bvh": (
        1, 173, 0.041667, "makehuman", "dm", "z",
    ),
    "odd_rotation_before_position_mixed_orders__pybvh.bvh": (4, 4, 0.04, None, None, None),
}  # fmt: skip


def _file_facts(path: Path) -> tuple[int, int, float, int]:
    """Frames, joints, frame time and data rows counted from the text with regexes."""
    text = path.read_text()
    frames = int(re.search(r"Frames:\s*(\d+)", text).group(1))  # type: ignore[union-attr]
    ft = float(re.search(r"Frame Time:\s*(\S+)", text).group(1))  # type: ignore[union-attr]
    joints = len(re.findall(r"^\s*(?:ROOT|JOINT)\s", text, re.MULTILINE))
    body = text.split("Frame Time:")[1].splitlines()[1:]
    rows = sum(1 for ln in body if ln.strip())
    return frames, joints, ft, rows


def test_every_shared_file_is_listed(bvh_dir: Path) -> None:
    assert sorted(p.name for p in bvh_dir.glob("*.bvh")) == sorted(EXPECTED)


@pytest.mark.parametrize("name", sorted(EXPECTED))
def test_every_file_reads_with_the_files_own_counts(bvh_dir: Path, name: str) -> None:
    path = bvh_dir / name
    frames, joints, ft, rows = _file_facts(path)
    exp = EXPECTED[name]
    assert (frames, joints) == exp[:2] and ft == pytest.approx(exp[2]) and rows == frames
    bvh = parse_bvh(path)
    assert bvh.n_frames == frames
    assert len(bvh.hierarchy.names) == joints
    assert bvh.frame_time == ft
    assert bvh.motion.shape == (frames, bvh.hierarchy.n_channels)
    if exp[3] is None:  # no arms: parses, but is no keypoint recording
        with pytest.raises(IngestError, match="neither the kinematic tree") as err:
            read(path)
        assert "LeftLeg" in str(err.value) and "[joints]" in str(err.value)
        return
    info = inspect(path)
    assert info.format == "bvh" and info.bvh is not None
    assert info.bvh["mapping"] == exp[3] and info.bvh["up"] == exp[5]
    if exp[4] is not None:
        assert info.bvh["units"] == exp[4]
    assert info.topics[0].count == frames
    assert info.topics[0].rate_hz == pytest.approx(1 / ft)
    rec = read(path)
    seq = rec.people
    assert seq is not None and seq.layout == "BODY_25+HANDS" and seq.space == "metric"
    dropped = rec.counts.get("tpose_frames_dropped", 0)
    assert seq.n_frames == frames - dropped
    np.testing.assert_allclose(np.diff(seq.times), ft, rtol=1e-9)
    step = seq.provenance.steps[0]
    assert step["step"] == "read_bvh" and step["units"] == info.bvh["units"]
    assert step["up"] == exp[5]


def test_makehuman_single_frame_is_one_frame(bvh_dir: Path) -> None:
    rec = read(bvh_dir / "odd_single_frame_dotted_names__makehuman_tpose.bvh")
    assert rec.people is not None and rec.people.n_frames == 1
    # its position channels are offsets from OFFSET (near zero): the skeleton does not collapse
    from gesturedata import layouts

    p = rec.people.points[0, 0]
    lw, rw = (p[layouts.index("BODY_25+HANDS", n)] for n in ("LWrist", "RWrist"))
    assert 1.2 < float(np.linalg.norm(lw - rw)) < 2.0  # T-pose arm span, m


def test_cmu_tpose_first_frame_detected_and_droppable(bvh_dir: Path) -> None:
    path = bvh_dir / "cmu_13_26_direct_traffic_wave__mb_rig.bvh"
    assert inspect(path).bvh["tpose_first_frame"] is True  # type: ignore[index]
    kept = read(path, ReadOptions(keep_tpose=True)).people
    dropped = read(path).people
    assert kept is not None and dropped is not None
    assert kept.n_frames == 3029 and dropped.n_frames == 3028
    assert not inspect(bvh_dir / "test_freebvh.bvh").bvh["tpose_first_frame"]  # type: ignore[index]


# ---------------------------------------------------------------- forward kinematics oracles


def _elementary(axis: str, deg: np.ndarray) -> np.ndarray:
    a = np.radians(deg)
    c, s = np.cos(a), np.sin(a)
    m = np.zeros((a.size, 4, 4))
    m[:, 3, 3] = 1
    i, j = {"X": (1, 2), "Y": (2, 0), "Z": (0, 1)}[axis]
    k = 3 - i - j
    m[:, k, k] = 1
    m[:, i, i], m[:, i, j], m[:, j, i], m[:, j, j] = c, -s, s, c
    return m


def _matrix_chain(path: Path, frames: np.ndarray) -> np.ndarray:
    """World positions (F, J + E, 3) by 4x4 homogeneous matrices, re-reading the file's text."""
    text = path.read_text().replace("\t", " ")
    head, motion = text.split("MOTION")
    rows = [ln for ln in motion.split("Frame Time:")[1].splitlines()[1:] if ln.strip()]
    data = np.array([[float(v) for v in rows[f].split()] for f in frames])
    tokens = head.split()
    parents: list[int] = []
    offsets: list[list[float]] = []
    chans: list[list[str]] = []
    ends: list[tuple[int, list[float]]] = []
    stack: list[int] = []
    i, last, in_end = 0, -1, False
    while i < len(tokens):
        t = tokens[i]
        if t in ("ROOT", "JOINT"):
            parents.append(stack[-1] if stack else -1)
            offsets.append([])
            chans.append([])
            last = len(parents) - 1
        elif t == "End":
            in_end = True
        elif t == "{":
            stack.append(last) if not in_end else None
        elif t == "}":
            if in_end:
                in_end = False
            else:
                stack.pop()
        elif t == "OFFSET":
            vals = [float(v) for v in tokens[i + 1 : i + 4]]
            if in_end:
                ends.append((stack[-1], vals))
            else:
                offsets[last] = vals
            i += 3
        elif t == "CHANNELS":
            n = int(tokens[i + 1])
            chans[last] = tokens[i + 2 : i + 2 + n]
            i += 1 + n
        i += 1
    n_f = len(frames)
    world: list[np.ndarray] = []
    col = 0
    bvh = parse_bvh(path)
    additive = additive_position_joints(bvh.hierarchy, bvh.motion)
    for j, (par, off, ch) in enumerate(zip(parents, offsets, chans, strict=True)):
        trans = np.tile(off, (n_f, 1))
        rot = np.tile(np.eye(4), (n_f, 1, 1))
        for c in ch:
            v = data[:, col]
            col += 1
            if c.endswith("position"):
                ax = "XYZ".index(c[0])
                trans[:, ax] = trans[:, ax] + v if j in additive else v
            else:
                rot = rot @ _elementary(c[0], v)
        local = rot.copy()
        local[:, :3, 3] = trans
        world.append(local if par < 0 else world[par] @ local)
    pts = [w[:, :3, 3] for w in world]
    for par, off in ends:
        pts.append((world[par] @ np.array([*off, 1.0]))[:, :3])
    return np.stack(pts, axis=1)


@pytest.mark.parametrize("name", sorted(EXPECTED))
def test_fk_matches_a_matrix_chain(bvh_dir: Path, name: str) -> None:
    path = bvh_dir / name
    bvh = parse_bvh(path)
    frames = np.unique(np.linspace(0, bvh.n_frames - 1, 25).astype(int))
    want = _matrix_chain(path, frames)
    got, _ = forward_kinematics(bvh.hierarchy, bvh.motion[frames])
    scale = float(np.ptp(want.reshape(-1, 3), axis=0).max())
    np.testing.assert_allclose(got, want, atol=1e-6 * max(scale, 1.0), rtol=0)


@pytest.mark.parametrize(
    "name",
    [
        "cmu_13_14_laugh__daz_rig_cm.bvh",
        "zup_xzy_spine3_rig__pybvh_example.bvh",
        "odd_rotation_before_position_mixed_orders__pybvh.bvh",
        "odd_blank_lines_tabs_2frames__bvhio_example.bvh",
    ],
)
def test_fk_matches_bvhio(bvh_dir: Path, name: str, tmp_path: Path) -> None:
    bvhio = pytest.importorskip("bvhio")
    path = bvh_dir / name
    text = path.read_text()
    head, _, tail = text.partition("Frame Time:")
    rows = [ln for ln in tail.splitlines()[1:] if ln.strip()]
    if len(rows) > 120:  # bvhio reads ~100 frames/s here: a prefix of the clip
        path = tmp_path / name
        head = re.sub(r"Frames:\s*\d+", "Frames: 120", head)
        path.write_text(head + "Frame Time:" + tail.splitlines()[0] + "\n" + "\n".join(rows[:120]))
    bvh = parse_bvh(path)
    assert not additive_position_joints(bvh.hierarchy, bvh.motion)
    root = bvhio.readAsHierarchy(str(path))
    joints = [j for j, _, _ in root.layout()]
    by_name = {j.Name: j for j in joints}
    frames = np.unique(np.linspace(0, bvh.n_frames - 1, 6).astype(int))
    got, _ = forward_kinematics(bvh.hierarchy, bvh.motion)
    for f in frames:
        root.loadPose(int(f))
        want = np.array([list(by_name[n].PositionWorld) for n in bvh.hierarchy.names])
        np.testing.assert_allclose(got[f, : len(want)], want, atol=1e-4, rtol=0)  # glm float32


def test_rotations_before_positions_equal_positions_first(tmp_path: Path) -> None:
    """The same motion written with channels in two orders (and per-joint Euler orders)."""
    rng = np.random.default_rng(7)
    n = 30
    pos = rng.normal(0, 20, (n, 3))
    r_root, r_a, r_b = (rng.uniform(-90, 90, (n, 3)) for _ in range(3))

    def write(path: Path, rot_first: bool) -> None:
        rc = "Zrotation Xrotation Yrotation"
        pc = "Xposition Yposition Zposition"
        ch = f"{rc} {pc}" if rot_first else f"{pc} {rc}"
        hier = (
            "HIERARCHY\nROOT Hips\n{\n OFFSET 0 0 0\n CHANNELS 6 " + ch + "\n"
            " JOINT A\n {\n  OFFSET 0 10 0\n  CHANNELS 3 Yrotation Xrotation Zrotation\n"
            "  JOINT B\n  {\n   OFFSET 3 4 0\n   CHANNELS 3 Xrotation Zrotation Yrotation\n"
            "   End Site\n   {\n    OFFSET 0 5 1\n   }\n  }\n }\n}\n"
        )
        lines = []
        for t in range(n):
            root = [*r_root[t], *pos[t]] if rot_first else [*pos[t], *r_root[t]]
            lines.append(" ".join(f"{v:.9f}" for v in [*root, *r_a[t], *r_b[t]]))
        path.write_text(hier + f"MOTION\nFrames: {n}\nFrame Time: 0.01\n" + "\n".join(lines))

    a, b = tmp_path / "rot_first.bvh", tmp_path / "pos_first.bvh"
    write(a, True)
    write(b, False)
    fa, fb = parse_bvh(a), parse_bvh(b)
    pa, _ = forward_kinematics(fa.hierarchy, fa.motion)
    pb, _ = forward_kinematics(fb.hierarchy, fb.motion)
    np.testing.assert_allclose(pa, pb, atol=1e-9)
    np.testing.assert_allclose(pa[:, 0], pos, atol=1e-9)  # root position channels taken
    np.testing.assert_allclose(pa, _matrix_chain(a, np.arange(n)), atol=1e-6)


# ---------------------------------------------------------------- bad input

_GOOD = (
    "HIERARCHY\nROOT Hips\n{\n OFFSET 0 0 0\n CHANNELS 6 Xposition Yposition Zposition "
    "Zrotation Xrotation Yrotation\n JOINT Spine\n {\n  OFFSET 0 10 0\n  CHANNELS 3 Zrotation "
    "Xrotation Yrotation\n  End Site\n  {\n   OFFSET 0 5 0\n  }\n }\n}\nMOTION\nFrames: 3\n"
    "Frame Time: 0.01\n"
)  # MOTION on line 16, Frames 17, Frame Time 18, data from 19
_ROW = "0 1 2 3 4 5 6 7 8\n"


@pytest.mark.parametrize(
    ("text", "pattern"),
    [
        (_GOOD + _ROW * 2, r"line 17: 'Frames: 3' but the motion block has only 2 rows"),
        (_GOOD + _ROW * 4, r"line 22: row 4 of the motion block is beyond 'Frames: 3'"),
        (_GOOD + _ROW + "0 1 2 3 4 5 6 7\n" + _ROW, r"line 20: a motion row has 8 values.*9"),
        (_GOOD + _ROW + _ROW + "0 1 2 3 x 5 6 7 8\n", r"line 21: motion value 'x' is not a number"),
        (_GOOD + _ROW + _ROW + "0 1 2 3 4 5 6", r"line 21: a motion row has 7 values"),
        (_GOOD + _ROW + "0 1 nan 3 4 5 6 7 8\n" + _ROW, r"line 20: motion value 'nan' is not fin"),
        (_GOOD.replace("Zrotation Xrotation Yrotation\n  End", "Zrotation Xrot Yrotation\n  End"),
         r"line 9: unknown channel 'Xrot' on joint 'Spine'"),
        (_GOOD.replace("JOINT Spine", "JOINT Hips"),
         r"line 6: joint name 'Hips' is used twice \(also on line 2\)"),
        (_GOOD.replace("Frames: 3", "Frames: three"), r"line 17: 'Frames: three' is not a whole"),
        (_GOOD.replace("Frame Time: 0.01", "Frame Time: 0"), r"line 18: 'Frame Time: 0' must be"),
        (_GOOD.replace("OFFSET 0 10 0", "OFFSET 0 ten 0"), r"line 8: OFFSET y 'ten' is not a num"),
        (_GOOD.split("MOTION")[0][:-30], r"no MOTION line"),
        (_GOOD.split("Frame Time")[0], r"line 18: the file ends before the 'Frame Time:' line"),
    ],
)  # fmt: skip
def test_bad_input_names_file_and_line(tmp_path: Path, text: str, pattern: str) -> None:
    path = tmp_path / "bad.bvh"
    path.write_text(text)
    with pytest.raises(IngestError, match=pattern) as err:
        read(path)
    assert str(path) in str(err.value)


def test_good_base_of_the_bad_inputs_parses(tmp_path: Path) -> None:
    path = tmp_path / "good.bvh"
    path.write_text(_GOOD + _ROW * 3)
    assert parse_bvh(path).motion.shape == (3, 9)


def test_user_mapping_file_and_its_errors(tmp_path: Path, bvh_dir: Path) -> None:
    src = (bvh_dir / "test_mocapbank.bvh").read_text()
    renamed = src
    for old, new in (("LeftShoulder", "Lupper"), ("LeftElbow", "Llower"),
                     ("LeftWrist", "Lpalm"), ("RightShoulder", "Rupper"),
                     ("RightElbow", "Rlower"), ("RightWrist", "Rpalm")):  # fmt: skip
        renamed = re.sub(rf"\b{old}\b", new, renamed)
    path = tmp_path / "custom.bvh"
    path.write_text(renamed)
    # no convention knows these names: the tree's structure reads the rig all the same
    by_tree = read(path).people
    assert by_tree is not None and by_tree.provenance.steps[0]["mapping"] == "structure"
    ref0 = read(bvh_dir / "test_mocapbank.bvh").people
    assert ref0 is not None
    np.testing.assert_allclose(by_tree.points, ref0.points, atol=1e-6, equal_nan=True)
    # a tree without arms: the error lists the joints and shows a mapping file
    with pytest.raises(IngestError, match="Its 4 joints: Hips, Spine, Head, LeftLeg") as err:
        read(bvh_dir / "odd_rotation_before_position_mixed_orders__pybvh.bvh")
    assert "[joints]" in str(err.value) and "--mapping" in str(err.value)
    mapping = tmp_path / "rig.toml"
    mapping.write_text(
        'units = "cm"\n[joints]\nHead = "Head"\nNeck = "Neck"\nLShoulder = "Lupper"\n'
        'LElbow = "Llower"\nLWrist = "Lpalm"\nRShoulder = "Rupper"\nRElbow = "Rlower"\n'
        'RWrist = "Rpalm"\nLHip = "LeftHip"\nRHip = "RightHip"\nLKnee = "LeftKnee"\n'
        'RKnee = "RightKnee"\nLAnkle = "LeftAnkle"\nRAnkle = "RightAnkle"\n'
    )
    mine = read(path, ReadOptions(mapping=mapping)).people
    ref = read(bvh_dir / "test_mocapbank.bvh").people
    assert mine is not None and ref is not None
    np.testing.assert_allclose(mine.points, ref.points, atol=1e-6, equal_nan=True)
    assert mine.provenance.steps[0]["mapping"] == "user mapping"
    mapping.write_text('[joints]\nHead = "Nope"\n')
    with pytest.raises(IngestError, match="names joint 'Nope' for Head"):
        read(path, ReadOptions(mapping=mapping))
    # a mapping file beside the files is found without a flag
    (tmp_path / "bvh-mapping.toml").write_text(
        mapping.read_text().replace("Nope", "Head")
        + 'Neck = "Neck"\nLShoulder = "Lupper"\nLElbow = "Llower"\nLWrist = "Lpalm"\n'
        'RShoulder = "Rupper"\nRElbow = "Rlower"\nRWrist = "Rpalm"\nMidHip = "Hips"\n'
    )
    assert read(path).people.provenance.steps[0]["mapping"] == "user mapping"  # type: ignore[union-attr]


def test_crlf_bom_and_trailing_spaces_read_the_same(tmp_path: Path, bvh_dir: Path) -> None:
    src = (bvh_dir / "test_freebvh.bvh").read_bytes()
    odd = b"\xef\xbb\xbf" + src.replace(b"\n", b"  \r\n")
    path = tmp_path / "windows.bvh"
    path.write_bytes(odd)
    a, b = parse_bvh(bvh_dir / "test_freebvh.bvh"), parse_bvh(path)
    assert a.hierarchy.names == b.hierarchy.names
    np.testing.assert_array_equal(a.motion, b.motion)
