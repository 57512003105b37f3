"""Which BVH joints are the shoulders, elbows, wrists, hips, neck and head: the kinematic tree's
structure (:mod:`._bvh_structure`), rig conventions by name, a user mapping file (TOML), and the
finger chains under each wrist.

The structure decides (whatever the joints are called); the name conventions break ties — the
mapping is reported under a convention's name when that convention finds the same joints — and
read the rig when the tree is not recognised. A convention matches when every required point is
found by one of its names (compared without case and without a ``namespace:`` prefix such as
``mixamorig:``) and each arm is one chain (shoulder → elbow → wrist); conventions are tried in
order, the first that matches is used.
"""

from __future__ import annotations

import tomllib
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import numpy.typing as npt

from gesturedata.errors import IngestError
from gesturedata.ingest._bvh_parse import BvhHierarchy
from gesturedata.ingest._bvh_structure import Structure, find_structure

__all__ = [
    "CONVENTIONS",
    "OPTIONAL",
    "REQUIRED",
    "RigMapping",
    "find_mapping",
    "mapping_example",
    "read_mapping_file",
]

REQUIRED = ("Head", "LShoulder", "LElbow", "LWrist", "RShoulder", "RElbow", "RWrist")
"""Points every rig must give (BODY_25 names); hips: ``LHip`` + ``RHip`` or ``MidHip``; a rig
without ``Neck`` gets it placed between the shoulders."""
OPTIONAL = ("Neck", "LHip", "RHip", "MidHip", "LKnee", "RKnee", "LAnkle", "RAnkle")
_NAMED = ("Head", "Neck", *REQUIRED[1:])
"""Points a name convention must find (every convention names a neck)."""

FINGERS = ("Thumb", "Index", "Middle", "Ring", "Pinky")
_FINGER_WORDS: dict[str, tuple[str, ...]] = {
    "Thumb": ("thumb", "finger1-", "finger1_"),
    "Index": ("index", "finger2-", "finger2_"),
    "Middle": ("middle", "mid", "finger3-", "finger3_"),
    "Ring": ("ring", "finger4-", "finger4_"),
    "Pinky": ("pinky", "pinkie", "little", "finger5-", "finger5_"),
}


def _sided(left: str, right: str, names: dict[str, tuple[str, ...]]) -> dict[str, tuple[str, ...]]:
    """Expand ``{"Shoulder": ("{s}arm",)}`` into L/R entries with ``{s}`` = left / right."""
    out: dict[str, tuple[str, ...]] = {}
    for part, cands in names.items():
        out[f"L{part}"] = tuple(c.format(s=left) for c in cands)
        out[f"R{part}"] = tuple(c.format(s=right) for c in cands)
    return out


_MB_LIMBS = {
    "Shoulder": ("{s}arm",),
    "Elbow": ("{s}forearm",),
    "Wrist": ("{s}hand",),
    "Hip": ("{s}upleg", "{s}thigh"),
    "Knee": ("{s}leg",),
    "Ankle": ("{s}foot",),
}

CONVENTIONS: dict[str, dict[str, tuple[str, ...]]] = {
    # MotionBuilder / HumanIK naming: CMU MotionBuilder conversions, Mixamo (mixamorig:),
    # GENEA/Trinity Speech-Gesture, BEAT, ZeroEGGS (LeftShoulder there is the collar)
    "motionbuilder": {
        "Head": ("head",),
        "Neck": ("neck", "neck1"),
        "MidHip": ("hips", "pelvis"),
        **_sided("left", "right", _MB_LIMBS),
    },
    # Daz / Poser: CMU Daz conversions
    "daz": {
        "Head": ("head",),
        "Neck": ("neck", "necklower", "neck1"),
        "MidHip": ("hip", "pelvis"),
        **_sided(
            "l",
            "r",
            {
                "Shoulder": ("{s}shldr", "{s}shldrbend"),
                "Elbow": ("{s}forearm", "{s}forearmbend"),
                "Wrist": ("{s}hand",),
                "Hip": ("{s}thigh", "{s}thighbend"),
                "Knee": ("{s}shin",),
                "Ankle": ("{s}foot",),
            },
        ),
    },
    # MakeHuman default skeleton (dotted side suffixes)
    "makehuman": {
        "Head": ("head",),
        "Neck": ("neck01",),
        "MidHip": ("root", "pelvis"),
        **{
            f"{side}{part}": (f"{name}.{side.lower()}",)
            for side in "LR"
            for part, name in (
                ("Shoulder", "upperarm01"),
                ("Elbow", "lowerarm01"),
                ("Wrist", "wrist"),
                ("Hip", "upperleg01"),
                ("Knee", "lowerleg01"),
                ("Ankle", "foot"),
            )
        },
    },
    # GENEA 2022/2023 (Talking With Hands 16.2M) "b_" rig
    "genea_b": {
        "Head": ("b_head",),
        "Neck": ("b_neck0", "b_neck"),
        "MidHip": ("b_root", "b_hips", "b_pelvis"),
        **_sided(
            "l",
            "r",
            {
                "Shoulder": ("b_{s}_arm",),
                "Elbow": ("b_{s}_forearm",),
                "Wrist": ("b_{s}_wrist",),
                "Hip": ("b_{s}_upleg",),
                "Knee": ("b_{s}_leg",),
                "Ankle": ("b_{s}_foot_twist", "b_{s}_foot"),
            },
        ),
    },
    # 3ds Max Biped
    "biped": {
        "Head": ("bip01 head",),
        "Neck": ("bip01 neck",),
        "MidHip": ("bip01 pelvis",),
        **_sided(
            "l",
            "r",
            {
                "Shoulder": ("bip01 {s} upperarm",),
                "Elbow": ("bip01 {s} forearm",),
                "Wrist": ("bip01 {s} hand",),
                "Hip": ("bip01 {s} thigh",),
                "Knee": ("bip01 {s} calf",),
                "Ankle": ("bip01 {s} foot",),
            },
        ),
    },
    # Biovision sample naming LeftUpArm / LeftLowArm
    "biovision_uparm": {
        "Head": ("head",),
        "Neck": ("neck",),
        "MidHip": ("hips",),
        **_sided(
            "left",
            "right",
            {
                "Shoulder": ("{s}uparm",),
                "Elbow": ("{s}lowarm",),
                "Wrist": ("{s}hand",),
                "Hip": ("{s}upleg",),
                "Knee": ("{s}lowleg",),
                "Ankle": ("{s}foot",),
            },
        ),
    },
    # Biovision / 3ds Max naming: LeftCollar, LeftShoulder (= upper arm), LeftElbow, LeftWrist
    "biovision_3dsmax": {
        "Head": ("head",),
        "Neck": ("lowerneck", "neck"),
        "MidHip": ("hips", "pelvis"),
        **_sided(
            "left",
            "right",
            {
                "Shoulder": ("{s}shoulder",),
                "Elbow": ("{s}elbow",),
                "Wrist": ("{s}wrist",),
                "Hip": ("{s}hip",),
                "Knee": ("{s}knee",),
                "Ankle": ("{s}ankle",),
            },
        ),
    },
}
"""Rig conventions, in the order they are tried: point name → candidate joint names (lower case,
namespace prefix removed)."""


@dataclass(frozen=True)
class RigMapping:
    """Which joints of a file give which points.

    Attributes
    ----------
    name
        How the joints were found: ``"structure"`` (the tree, names not recognised), a key of
        :data:`CONVENTIONS` (the tree's structure and that convention's names agree, or the names
        alone where the tree was not recognised) or ``"user mapping"``.
    joints
        Point name (BODY_25 names: ``Head``, ``Neck``, ``LShoulder`` ...) → joint index.
    fingers
        ``(side, finger)`` → joint indices knuckle to last joint, then the tip as an index into
        the End Sites (``-1 - e``) or a joint index (>= 0).
    """

    name: str
    joints: dict[str, int]
    fingers: dict[tuple[str, str], tuple[tuple[int, ...], int]]


def canonical(name: str) -> str:
    """Lower case, without a ``namespace:`` prefix."""
    return name.rsplit(":", 1)[-1].strip().lower()


def _descends(hier: BvhHierarchy, child: int, ancestor: int) -> bool:
    j = int(hier.parents[child])
    while j >= 0:
        if j == ancestor:
            return True
        j = int(hier.parents[j])
    return False


def _try(hier: BvhHierarchy, table: dict[str, tuple[str, ...]]) -> dict[str, int] | None:
    index = {canonical(n): i for i, n in enumerate(hier.names)}
    found: dict[str, int] = {}
    for point, cands in table.items():
        for c in cands:
            if c in index:
                found[point] = index[c]
                break
    if not all(p in found for p in _NAMED):
        return None
    if not (("LHip" in found and "RHip" in found) or "MidHip" in found):
        return None
    for s in "LR":
        if not (
            _descends(hier, found[f"{s}Elbow"], found[f"{s}Shoulder"])
            and _descends(hier, found[f"{s}Wrist"], found[f"{s}Elbow"])
        ):
            return None
    return found


def _fingers(
    hier: BvhHierarchy, wrist: int, side: str
) -> dict[tuple[str, str], tuple[tuple[int, ...], int]]:
    out: dict[tuple[str, str], tuple[tuple[int, ...], int]] = {}
    below = [j for j in range(len(hier.names)) if _descends(hier, j, wrist)]
    taken: set[int] = set()
    for finger in FINGERS:
        words = _FINGER_WORDS[finger]
        hits = [
            j
            for j in below
            if j not in taken
            and "metacarpal" not in canonical(hier.names[j])
            and any(w in canonical(hier.names[j]) for w in words)
        ]
        if not hits:
            continue
        chain = [hits[0]]
        for j in hits[1:]:
            if int(hier.parents[j]) == chain[-1]:
                chain.append(j)
        taken.update(chain)
        if len(chain) >= 4:
            tip = chain[3]
            chain = chain[:3]
        else:
            ends = [e for e, p in enumerate(hier.end_parents) if int(p) == chain[-1]]
            tip = -1 - ends[0] if ends else chain[-1]
        out[(side, finger)] = (tuple(chain), tip)
    return out


def read_mapping_file(path: Path) -> tuple[dict[str, str], dict[str, str]]:
    """A user mapping: ``({point: joint name}, {"units": ..., "up": ...})``.

    Raises
    ------
    IngestError
        Unreadable TOML, no ``[joints]`` table, unknown point names, non-string values.
    """
    try:
        doc = tomllib.loads(path.read_text())
    except (OSError, UnicodeDecodeError, tomllib.TOMLDecodeError) as err:
        raise IngestError(f"cannot read the BVH mapping file {path}: {err}", path=path) from err
    joints = doc.get("joints")
    if not isinstance(joints, dict) or not joints:
        raise IngestError(
            f"{path}: a BVH mapping file needs a [joints] table.\n{mapping_example()}", path=path
        )
    known = (*REQUIRED, *OPTIONAL)
    for k, v in joints.items():
        if k not in known or not isinstance(v, str):
            raise IngestError(
                f"{path}: [joints] {k} = {v!r}: keys are {', '.join(known)} and values joint "
                "names (strings)",
                path=path,
                field=k,
                value=v,
            )
    extra: dict[str, str] = {k: str(doc[k]) for k in ("units", "up") if k in doc}
    return {str(k): str(v) for k, v in joints.items()}, extra


def mapping_example(names: tuple[str, ...] = ()) -> str:
    """A mapping-file template (using the file's first joint names where given)."""
    return (
        "Write a mapping file (TOML) naming the joint of this file for each point and pass it "
        "with --mapping FILE (or mapping=FILE); for example:\n"
        "  [joints]\n"
        '  Head = "Head"            # the head joint (base of the skull)\n'
        '  Neck = "Neck"            # base of the neck\n'
        '  LShoulder = "LeftArm"    # the upper arm joint (not the collar/clavicle)\n'
        '  LElbow = "LeftForeArm"\n'
        '  LWrist = "LeftHand"\n'
        '  RShoulder = "RightArm"\n'
        '  RElbow = "RightForeArm"\n'
        '  RWrist = "RightHand"\n'
        '  LHip = "LeftUpLeg"       # LHip + RHip, or MidHip = "Hips"\n'
        '  RHip = "RightUpLeg"\n'
        '  # optional: LKnee, RKnee, LAnkle, RAnkle; top level: units = "cm", up = "y"'
    )


def _missing_error(path: Path, hier: BvhHierarchy) -> IngestError:
    names = ", ".join(hier.names)
    return IngestError(
        f"{path}: neither the kinematic tree (two arms hanging off a spine, each ending in a "
        f"hand) nor a known rig convention ({', '.join(CONVENTIONS)}) finds the head, "
        f"both shoulders, elbows and wrists and the hips in this hierarchy. Its "
        f"{len(hier.names)} joints: {names}.\n{mapping_example()}",
        path=path,
        field="joints",
    )


def _roles(st: Structure) -> dict[str, int]:
    """Point name -> joint index of a structure (MidHip the pelvis; Neck only when a joint)."""
    out = {"Head": st.head, "MidHip": st.pelvis}
    if st.neck is not None:
        out["Neck"] = st.neck
    for side in "LR":
        for part, j in zip(("Shoulder", "Elbow", "Wrist"), st.arms[side], strict=True):
            out[f"{side}{part}"] = j
        for part, j in zip(("Hip", "Knee", "Ankle"), st.legs.get(side, ()), strict=False):
            out[f"{side}{part}"] = j
    return out


def _user(path: Path, hier: BvhHierarchy, user: dict[str, str]) -> dict[str, int]:
    index = {n: i for i, n in enumerate(hier.names)}
    lower = {canonical(n): i for i, n in enumerate(hier.names)}
    found: dict[str, int] = {}
    for point, joint in user.items():
        j = index.get(joint, lower.get(canonical(joint)))
        if j is None:
            raise IngestError(
                f"{path}: the mapping names joint {joint!r} for {point}, which the file does "
                f"not have. Its joints: {', '.join(hier.names)}",
                path=path,
                field=point,
                value=joint,
            )
        found[point] = j
    lacking = [p for p in REQUIRED if p not in found]
    if not (("LHip" in found and "RHip" in found) or "MidHip" in found):
        lacking.append("LHip + RHip (or MidHip)")
    if lacking:
        raise IngestError(
            f"{path}: the mapping lacks {', '.join(lacking)}.\n{mapping_example()}",
            path=path,
            field="joints",
        )
    return found


def find_mapping(
    path: Path,
    hier: BvhHierarchy,
    user: dict[str, str] | None,
    positions: npt.NDArray[np.float64] | None = None,
    up: str | None = None,
) -> RigMapping:
    """The mapping of a file: the user's (names must exist), else the tree's structure (names
    breaking ties), else the first name convention matching.

    Parameters
    ----------
    path, hier
        The file and its skeleton.
    user
        A user mapping (point -> joint name), or None.
    positions
        (T, J + E, 3) forward-kinematics positions over the clip (file units) for the structural
        search; None: names only.
    up
        The up axis when given (helps tell left from right where the names do not).

    Raises
    ------
    IngestError
        A user mapping naming joints the file lacks or missing required points; neither the
        structure nor a convention matching (the message lists the file's joints and shows a
        mapping file).
    """
    if user is not None:
        name, found = "user mapping", _user(path, hier, user)
    else:
        st = find_structure(hier, positions, up) if positions is not None else None
        hits = ((n, _try(hier, t)) for n, t in CONVENTIONS.items())
        conv, named = next(((n, h) for n, h in hits if h is not None), ("", None))
        if st is not None:
            found = _roles(st)
            agree = named is not None and all(
                named.get(k) == v for k, v in found.items() if k != "MidHip"
            )
            name = conv if agree else "structure"
        elif named is not None:
            name, found = conv, named
        else:
            raise _missing_error(path, hier)
    fingers = {
        **_fingers(hier, found["LWrist"], "L"),
        **_fingers(hier, found["RWrist"], "R"),
    }
    return RigMapping(name, found, fingers)
