"""BVH rigs read right with no mapping file: synthetic rigs that move the same person the same way
but differ in everything a rig can differ in — joint names, joint frames (bone-aligned, a
crouching rest pose), up axis, length unit, six channels per joint, no neck joint, no head joint.

The oracle is the plain rig's own reading: each variant is built from it by exact transforms (the
joint frames by scipy's Rotation, independently of the reader's forward kinematics), so every
keypoint must agree within 1e-5 m; the head must face forward and the stature be plausible.
"""

from __future__ import annotations

import warnings
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from gesturedata import layouts
from gesturedata.errors import GestureDataWarning
from gesturedata.ingest import ReadOptions, inspect, read

LAYOUT = "BODY_25+HANDS"
pytestmark = pytest.mark.filterwarnings("ignore:Gimbal lock detected")  # the test's Euler angles
T = 240  # frames
RATE = 30.0


@dataclass
class Joint:
    name: str
    parent: int
    offset: np.ndarray
    end: np.ndarray | None = None
    rot: Rotation | None = None  # (T,) local rotations; None: identity
    six: bool = False  # position channels too (root always)
    trans: np.ndarray | None = None  # (T, 3) position-channel values; None: the OFFSET


@dataclass
class Rig:
    joints: list[Joint]
    root_pos: np.ndarray  # (T, 3)
    meta: dict[str, str] = field(default_factory=dict)

    def index(self, name: str) -> int:
        return [j.name for j in self.joints].index(name)


def _e(seq: str, *deg: np.ndarray) -> Rotation:
    """(T,) rotations from per-frame angles (degrees), one array per axis of ``seq`` (intrinsic)."""
    return Rotation.from_euler(seq, np.stack(np.broadcast_arrays(*deg), axis=1), degrees=True)


def _plain() -> Rig:
    """A 1.75 m person, Y up, facing +Z (X to their left), metres, a T-pose at rest; the collars
    and the neck never rotate and the neck sits between the upper-arm joints (so that removing
    it changes no keypoint)."""
    t = np.arange(T) / RATE
    w = 2 * np.pi * t
    v = np.array
    rig: list[Joint] = []

    def add(name: str, parent: str | None, off: list[float], **kw: object) -> None:
        p = -1 if parent is None else [j.name for j in rig].index(parent)
        rig.append(Joint(name, p, v(off, float), **kw))  # type: ignore[arg-type]

    yaw = 40.0 + 25.0 * np.sin(0.3 * w)
    add("Hips", None, [0, 0, 0], rot=_e("YX", yaw, 4 * np.sin(w)))
    add("Spine", "Hips", [0, 0.12, 0], rot=_e("x", 6 * np.sin(0.5 * w)))
    add("Chest", "Spine", [0, 0.20, 0], rot=_e("y", 8 * np.sin(0.7 * w)))
    add("Neck", "Chest", [0, 0.18, 0])
    add(
        "Head",
        "Neck",
        [0, 0.10, 0],
        end=v([0, 0.18, 0.02]),
        rot=_e("YX", 20 * np.sin(0.4 * w), 10 * np.sin(1.1 * w)),
    )
    for side, s in (("Left", 1.0), ("Right", -1.0)):
        add(f"{side}Collar", "Chest", [s * 0.03, 0.18, 0])
        lower = -70.0 + 25.0 * np.sin(0.8 * w + (0 if s > 0 else 1.0))
        fwd = 20.0 + 15.0 * np.sin(0.6 * w + s)
        add(
            f"{side}UpperArm",
            f"{side}Collar",
            [s * 0.15, 0, 0],
            rot=_e("ZY", s * lower, -s * fwd),
        )
        flex = 60.0 + 30.0 * np.sin(1.3 * w + 2 * s)
        add(
            f"{side}ForeArm",
            f"{side}UpperArm",
            [s * 0.28, 0, 0],
            rot=_e("YX", -s * flex, 20 * np.sin(0.9 * w)),
        )
        add(
            f"{side}Hand",
            f"{side}ForeArm",
            [s * 0.26, 0, 0],
            end=v([s * 0.09, 0, 0]),
            rot=_e("z", 15 * np.sin(1.7 * w)),
        )
        add(
            f"{side}UpLeg",
            "Hips",
            [s * 0.09, -0.05, 0],
            rot=_e("x", -8 - 6 * np.sin(0.5 * w + s)),
        )
        add(
            f"{side}Leg",
            f"{side}UpLeg",
            [0, -0.44, 0],
            rot=_e("x", 14 + 8 * np.sin(0.5 * w + s)),
        )
        add(f"{side}Foot", f"{side}Leg", [0, -0.42, 0], end=v([0, -0.06, 0.14]))
    root = np.c_[0.3 * np.sin(0.2 * w), 0.95 + 0.01 * np.sin(w), 0.2 * np.cos(0.2 * w)]
    return Rig(rig, root)


def _rot(j: Joint) -> Rotation:
    return j.rot if j.rot is not None else Rotation.identity(T)


def _reframed(rig: Rig, cs: list[Rotation]) -> Rig:
    """Joint j's frame turned by the constant rotation ``cs[j]``, the same world motion: local
    rotations C_parent^-1 R_j C_j, offsets and translations C_parent^-1 x, End Sites C_j^-1 x."""
    out = []
    for k, j in enumerate(rig.joints):
        cp = cs[j.parent] if j.parent >= 0 else Rotation.identity()
        rot = cp.inv() * _rot(j) * cs[k]
        end = None if j.end is None else cs[k].inv().apply(j.end)
        trans = None if j.trans is None else cp.inv().apply(j.trans)
        out.append(Joint(j.name, j.parent, cp.inv().apply(j.offset), end, rot, j.six, trans))
    return Rig(out, rig.root_pos.copy())


def bone_aligned(rig: Rig, seed: int = 0) -> Rig:
    """Every joint frame turned by a constant rotation C_j (seeded), the same world motion: local
    rotations C_parent^-1 R_j C_j, offsets C_parent^-1 offset (a rest pose that is no longer
    standing)."""
    rng = np.random.default_rng(seed)
    cs = [Rotation.from_rotvec(rng.normal(size=3) * 1.2) for _ in rig.joints]
    return _reframed(rig, cs)


def crouching_rest(rig: Rig) -> Rig:
    """Joint frames whose rest pose crouches: thighs forward, shins back, trunk bent, arms down."""
    c = {
        "UpLeg": Rotation.from_euler("x", -100, degrees=True),
        "Leg": Rotation.from_euler("x", 110, degrees=True),
        "Spine": Rotation.from_euler("x", 40, degrees=True),
        "UpperArm": Rotation.from_euler("z", -80, degrees=True),
    }
    cs = []
    for j in rig.joints:
        base = j.name.replace("Left", "").replace("Right", "")
        r = c.get(base, Rotation.identity())
        if base == "UpperArm" and j.name.startswith("Right"):
            r = r.inv()
        cs.append(r)
    return _reframed(rig, cs)


def z_up(rig: Rig) -> Rig:
    """The world turned so that Z is up (+90 degrees about X): root rotation and position."""
    w = Rotation.from_euler("x", 90, degrees=True)
    out = [Joint(j.name, j.parent, j.offset, j.end, j.rot, j.six) for j in rig.joints]
    out[0] = Joint(out[0].name, -1, out[0].offset, out[0].end, w * _rot(rig.joints[0]), True)
    return Rig(out, w.apply(rig.root_pos))


def scaled(rig: Rig, units_per_m: float) -> Rig:
    out = [
        Joint(
            j.name,
            j.parent,
            j.offset * units_per_m,
            None if j.end is None else j.end * units_per_m,
            j.rot,
            j.six,
        )
        for j in rig.joints
    ]
    return Rig(out, rig.root_pos * units_per_m)


def renamed(rig: Rig) -> Rig:
    """Names that say nothing (no side, no body part)."""
    out = [
        Joint(f"J{k:02d}", j.parent, j.offset, j.end, j.rot, j.six)
        for k, j in enumerate(rig.joints)
    ]
    return Rig(out, rig.root_pos.copy())


def suffix_named(rig: Rig) -> Rig:
    """A corpus rig's naming: joint_Root above Hips, UpperArm_L, LowerArm_L, Hand_L..., six
    channels on every joint."""
    names = {
        "Spine": "Spine1", "Chest": "Spine2", "Neck": "Neck", "Head": "Head",
        "LeftCollar": "Shoulder_L", "LeftUpperArm": "UpperArm_L", "LeftForeArm": "LowerArm_L",
        "LeftHand": "Hand_L", "RightCollar": "Shoulder_R", "RightUpperArm": "UpperArm_R",
        "RightForeArm": "LowerArm_R", "RightHand": "Hand_R", "LeftUpLeg": "UpperLeg_L",
        "LeftLeg": "LowerLeg_L", "LeftFoot": "Foot_L", "RightUpLeg": "UpperLeg_R",
        "RightLeg": "LowerLeg_R", "RightFoot": "Foot_R", "Hips": "Hips",
    }  # fmt: skip
    top = Joint("joint_Root", -1, np.zeros(3), None, None, True, np.zeros((T, 3)))
    out = [top]
    for j in rig.joints:
        # Hips under joint_Root carries the root's motion in its position channels
        trans = rig.root_pos if j.parent < 0 else None
        out.append(Joint(names[j.name], j.parent + 1, j.offset, j.end, j.rot, True, trans))
    return Rig(out, rig.root_pos.copy())


def without_neck(rig: Rig) -> Rig:
    """Hips - Spine - Chest - Head: the head hangs off the chest (the neck never rotated)."""
    neck = rig.index("Neck")
    out = []
    for j in rig.joints:
        if j.name == "Neck":
            continue
        parent = j.parent
        off = j.offset
        if parent == neck:
            parent = rig.joints[neck].parent
            off = rig.joints[neck].offset + j.offset
        # the joints after the neck move up one place, and so do their parents
        out.append(Joint(j.name, parent if parent < neck else parent - 1, off, j.end, j.rot, j.six))
    return Rig(out, rig.root_pos.copy())


def without_head(rig: Rig) -> Rig:
    """A video pose estimator's rig: no joint called Head; Neck1 is the head."""
    out = [
        Joint("Neck1" if j.name == "Head" else j.name, j.parent, j.offset, j.end, j.rot, j.six)
        for j in rig.joints
    ]
    return Rig(out, rig.root_pos.copy())


def write_bvh(rig: Rig, path: Path) -> Path:
    """The rig and its motion as a BVH file (rotation channels Z X Y, degrees)."""
    kids: dict[int, list[int]] = {}
    for k, j in enumerate(rig.joints):
        kids.setdefault(j.parent, []).append(k)
    lines = ["HIERARCHY"]
    order: list[int] = []

    def emit(k: int, depth: int) -> None:
        j = rig.joints[k]
        pad = "  " * depth
        kw = "ROOT" if j.parent < 0 else "JOINT"
        lines.append(f"{pad}{kw} {j.name}")
        lines.append(f"{pad}{{")
        lines.append(f"{pad}  OFFSET {j.offset[0]:.10f} {j.offset[1]:.10f} {j.offset[2]:.10f}")
        six = j.parent < 0 or j.six
        ch = "Xposition Yposition Zposition " if six else ""
        lines.append(f"{pad}  CHANNELS {6 if six else 3} {ch}Zrotation Xrotation Yrotation")
        order.append(k)
        for c in kids.get(k, []):
            emit(c, depth + 1)
        if j.end is not None:
            e = j.end
            lines.extend(
                [
                    f"{pad}  End Site",
                    f"{pad}  {{",
                    f"{pad}    OFFSET {e[0]:.10f} {e[1]:.10f} {e[2]:.10f}",
                    f"{pad}  }}",
                ]
            )
        lines.append(f"{pad}}}")

    for r in kids[-1]:
        emit(r, 0)
    cols = []
    for k in order:
        j = rig.joints[k]
        if j.trans is not None:
            cols.append(j.trans)
        elif j.parent < 0:
            cols.append(rig.root_pos)
        elif j.six:
            cols.append(np.broadcast_to(j.offset, (T, 3)))
        cols.append(_rot(j).as_euler("ZXY", degrees=True))
    motion = np.concatenate(cols, axis=1)
    lines += ["MOTION", f"Frames: {T}", f"Frame Time: {1 / RATE:.10f}"]
    lines += [" ".join(f"{x:.10f}" for x in row) for row in motion]
    path.write_text("\n".join(lines) + "\n")
    return path


def _read(path: Path) -> tuple[np.ndarray, dict[str, object]]:
    with warnings.catch_warnings():
        warnings.simplefilter("error", GestureDataWarning)
        rec = read(path)
    assert rec.people is not None
    return rec.people.points[:, 0].astype(np.float64), rec.people.provenance.steps[0]


@pytest.fixture(scope="module")
def plain(tmp_path_factory: pytest.TempPathFactory) -> tuple[np.ndarray, dict[str, object]]:
    path = write_bvh(_plain(), tmp_path_factory.mktemp("rig") / "plain.bvh")
    return _read(path)


VARIANTS = {
    "renamed": renamed,
    "bone_aligned": bone_aligned,
    "crouching_rest": crouching_rest,
    "z_up": z_up,
    "cm": lambda r: scaled(r, 100.0),
    "inch": lambda r: scaled(r, 1 / 0.0254),
    "mm": lambda r: scaled(r, 1000.0),
    "suffix_names_six_channels": suffix_named,
    "no_neck": without_neck,
    "no_head": without_head,
    "renamed_bone_aligned_z_up_cm": lambda r: scaled(z_up(bone_aligned(renamed(r), 3)), 100.0),
    # the corpus rig of the issue: joint_Root, UpperArm_L..., six channels, bone-aligned frames
    "suffix_names_six_channels_bone_aligned": lambda r: bone_aligned(suffix_named(r), 5),
    # a video pose estimator's rig: no Head joint, Z up, millimetres
    "no_head_z_up_mm": lambda r: scaled(z_up(without_head(r)), 1000.0),
}


def _face_angle_deg(pts: np.ndarray) -> float:
    """|median signed angle| between where the nose points (from between the ears, horizontally)
    and where the body faces (virtual camera frame: y is down), degrees: 0 for a head that faces
    forward on average (however it turns)."""
    i = lambda n: layouts.index(LAYOUT, n)  # noqa: E731
    ears = 0.5 * (pts[:, i("LEar")] + pts[:, i("REar")])
    d = pts[:, i("Nose")] - ears
    d[:, 1] = 0.0
    left = pts[:, i("LShoulder")] - pts[:, i("RShoulder")]
    left[:, 1] = 0.0
    up = np.array([0.0, -1.0, 0.0])
    fwd = np.cross(left, up)
    signed = np.arctan2(np.cross(fwd, d) @ up, np.einsum("ti,ti->t", fwd, d))
    return float(abs(np.degrees(np.median(signed))))


def test_plain_rig_reads_as_built(plain: tuple[np.ndarray, dict[str, object]]) -> None:
    pts, step = plain
    assert step["units"] == "m" and step["up"] == "y" and step["mapping"] == "structure"
    assert 1.6 < float(step["stature_m"]) < 1.9  # type: ignore[arg-type]
    assert _face_angle_deg(pts) < 5.0
    i = lambda n: layouts.index(LAYOUT, n)  # noqa: E731
    # the arm lengths of the rig, metres, in the keypoints
    np.testing.assert_allclose(
        np.linalg.norm(pts[:, i("LElbow")] - pts[:, i("LShoulder")], axis=1), 0.28, atol=1e-6
    )
    np.testing.assert_allclose(
        np.linalg.norm(pts[:, i("RWrist")] - pts[:, i("RElbow")], axis=1), 0.26, atol=1e-6
    )


@pytest.mark.parametrize("variant", sorted(VARIANTS))
def test_every_rig_variant_gives_the_plain_rigs_keypoints(
    variant: str, plain: tuple[np.ndarray, dict[str, object]], tmp_path: Path
) -> None:
    ref, _ = plain
    path = write_bvh(VARIANTS[variant](_plain()), tmp_path / f"{variant}.bvh")
    pts, step = _read(path)
    body = [layouts.index(LAYOUT, n) for n in layouts.layout_points(LAYOUT)[:25]]
    ok = np.isfinite(ref[:, body]).all(axis=(0, 2))
    np.testing.assert_allclose(pts[:, body][:, ok], ref[:, body][:, ok], atol=1e-5)
    assert _face_angle_deg(pts) < 5.0, "the head faces forward"
    assert 1.6 < float(step["stature_m"]) < 1.9  # type: ignore[arg-type]
    info = inspect(path).bvh
    assert info is not None and info["n_frames"] == T and info["channels"] > 0
    assert info["units"] == {"cm": "cm", "inch": "inch", "mm": "mm"}.get(
        variant.split("_")[-1], "m"
    )


def test_inspect_of_a_bvh_says_what_it_is(tmp_path: Path) -> None:
    from gesturedata.cli._inspect import format_inspect

    path = write_bvh(renamed(without_neck(_plain())), tmp_path / "r.bvh")
    res = inspect(path)
    lines = format_inspect(res)
    text = "\n".join(lines)
    assert res.storage == "bvh text" and res.compression == "none"
    assert "mcap" not in text and "unchunked" not in text
    assert f"{len(_plain().joints) - 1} joints, " in text and f"{T} frames" in text
    assert "units m (guessed" in text and "up y (guessed)" in text
    assert "rig found by the kinematic tree" in text and "Neck placed between the shoulders" in text


def test_an_implausible_stature_is_warned_about_with_the_way_out(tmp_path: Path) -> None:
    # 230 file units per metre: the nearest unit is cm, which makes a 3.8 m person
    path = write_bvh(scaled(_plain(), 230.0), tmp_path / "big.bvh")
    with pytest.warns(GestureDataWarning, match=r"read as cm \(guessed\).*3\.\d\d m tall.*--units"):
        read(path)
    with warnings.catch_warnings():
        warnings.simplefilter("error", GestureDataWarning)
        rec = read(path, ReadOptions(units="cm"))  # given: no guess to warn about
    assert rec.people is not None


def test_structure_and_names_agree_on_every_shared_rig(shared_data: Path) -> None:
    """On the shared files the tree's structure finds the same joints as the rig conventions'
    name lists (an independent reading), and with every name replaced it still does."""
    from dataclasses import replace

    from gesturedata.ingest._bvh_fk import forward_kinematics
    from gesturedata.ingest._bvh_parse import parse_bvh
    from gesturedata.ingest._bvh_rig import CONVENTIONS, _try
    from gesturedata.ingest._bvh_structure import find_structure

    files = sorted((shared_data / "bvh").glob("*.bvh"))
    if not files:
        pytest.skip(f"no BVH files under {shared_data / 'bvh'}")
    checked = 0
    for f in files:
        bvh = parse_bvh(f)
        named = next((h for h in (_try(bvh.hierarchy, t) for t in CONVENTIONS.values()) if h), None)
        if named is None:
            continue
        pos, _ = forward_kinematics(bvh.hierarchy, bvh.motion)
        for hier in (
            bvh.hierarchy,
            replace(bvh.hierarchy, names=tuple(f"J{i}" for i in range(len(bvh.hierarchy.names)))),
        ):
            st = find_structure(hier, pos)
            assert st is not None, f.name
            assert st.head == named["Head"] and st.neck == named["Neck"], f.name
            for s in "LR":
                assert st.arms[s] == tuple(
                    named[f"{s}{p}"] for p in ("Shoulder", "Elbow", "Wrist")
                ), (f.name, s)
                if f"{s}Ankle" in named:
                    assert st.legs[s] == tuple(
                        named[f"{s}{p}"] for p in ("Hip", "Knee", "Ankle")
                    ), (f.name, s)
        checked += 1
    assert checked == 8


@pytest.mark.filterwarnings("ignore:retarget.+hand points")  # the rig has no fingers
def test_bone_aligned_rig_gives_a_head_yaw_near_zero(tmp_path: Path) -> None:
    """The robot's HeadYaw from a bone-aligned rig is the plain rig's (before: +1.9 rad, near the
    limit, on every clip of such a corpus)."""
    from gesturedata.pipeline import recording_to_trajectory

    yaws = []
    for name, rig in (("plain", _plain()), ("aligned", bone_aligned(suffix_named(_plain()), 5))):
        traj = recording_to_trajectory(write_bvh(rig, tmp_path / f"{name}.bvh")).trajectory
        yaws.append(traj.q[:, list(traj.joints).index("HeadYaw")])
    np.testing.assert_allclose(yaws[1], yaws[0], atol=1e-4)
    assert abs(float(np.median(yaws[1]))) < 0.1
