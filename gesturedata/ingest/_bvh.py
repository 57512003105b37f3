"""BVH motion capture → a :class:`~gesturedata.types.Recording` of ``BODY_25+HANDS`` keypoints.

Steps: parse (:mod:`._bvh_parse`), forward kinematics (:mod:`._bvh_fk`), rig mapping by the
tree's structure with names breaking ties (:mod:`._bvh_rig`, :mod:`._bvh_structure`), then the
file's own conventions are resolved from the **motion**, not the rest pose (which in many rigs is
not a standing pose): the up axis is the one along which the head stays above the feet over the
clip, the length unit the one that makes the standing stature estimated from bone lengths
closest to 1.70 m (a warning outside 1.2–2.1 m), and the facing direction comes from the
shoulders and hips over the motion. Points are given in metres in a virtual camera's optical frame
(x right, y down, z forward) 3 m in front of the person, looking at them (their median facing
direction), so the body frame of docs/normalize.md (`to_body_frame`) and its sanity checks follow
without flags. A converter's T-pose first frame is detected and dropped unless kept.

The face (nose, eyes, ears) is placed from the head joint's motion in a head frame calibrated on
the clip — forward is the body's facing direction averaged in the head joint's own frame, up the
world's up likewise — so that joint frames of any convention (bone-aligned ones included) give a
head that faces forward on average and turns and nods with the head joint. A rig without a neck
joint gets its Neck point midway between the shoulders (as OpenPose places it).
"""

from __future__ import annotations

import math
import warnings
from dataclasses import dataclass, replace
from pathlib import Path
from typing import TypedDict

import numpy as np
import numpy.typing as npt

from gesturedata import layouts
from gesturedata.errors import GestureDataWarning, IngestError
from gesturedata.ingest._bvh_fk import forward_kinematics
from gesturedata.ingest._bvh_parse import BvhFile, BvhHierarchy, parse_bvh
from gesturedata.ingest._bvh_rig import RigMapping, find_mapping, read_mapping_file
from gesturedata.ingest._bvh_structure import standing_stature, up_from_motion
from gesturedata.types import F64, PeopleSequence, Provenance, Recording
from gesturedata.util.files import sha256_path

__all__ = [
    "LAYOUT",
    "UNITS",
    "BvhInfo",
    "BvhInfoRecord",
    "bvh_info",
    "expand_bvh_folders",
    "read_bvh",
    "resolve",
]


LAYOUT = "BODY_25+HANDS"
UNITS: dict[str, float] = {
    "m": 1.0,
    "dm": 0.1,
    "cm": 0.01,
    "mm": 0.001,
    "inch": 0.0254,
    "cmu": 0.0254 / 0.45,
}
"""Length units (metres per file unit). ``cmu``: the CMU ASF/AMC unit, 1/0.45 inch ≈ 0.0564 m."""
_STATURE_M = 1.70  # standing height, feet to head top, of an adult
_HUMAN_M = (1.2, 2.1)  # statures outside this range are warned about
_CAMERA_M = 3.0  # distance of the virtual camera
_MAPPING_SIDECAR = "bvh-mapping.toml"
_AXES = "xyz"


class BvhInfoRecord(TypedDict):
    """:meth:`BvhInfo.to_dict` (``InspectResult.bvh``): the fields of :class:`BvhInfo`, the
    joints as a list (the stature in file units and in metres, the frame time in seconds)."""

    joints: list[str]
    n_frames: int
    frame_time_s: float
    rate_hz: float
    channels: int
    units: str
    units_source: str
    stature: float
    stature_m: float
    up: str
    up_source: str
    mapping: str
    mapped: dict[str, str]
    tpose_first_frame: bool


@dataclass(frozen=True)
class BvhInfo:
    """What a BVH file holds and how it will be read (``inspect`` shows it).

    Attributes
    ----------
    joints
        Joint names in file order.
    n_frames, frame_time_s, rate_hz
        Frames in the file, ``Frame Time`` (s) and 1 / ``Frame Time`` (Hz).
    channels
        Motion values per frame (all joints' channels).
    units, units_source
        Length unit (a key of :data:`UNITS`) and ``"guessed"`` or ``"given"``.
    stature, stature_m
        The standing stature estimated from bone lengths, file units and metres (in the unit
        used).
    up, up_source
        Up axis (``"x"``, ``"y"`` or ``"z"``, a leading ``-`` when negative) and its source.
    mapping, mapped
        The rig convention that matched (or ``"user mapping"``) and point → joint name.
    tpose_first_frame
        Whether frame 0 is a converter's T-pose (arms horizontal and a jump to frame 1).
    """

    joints: tuple[str, ...]
    n_frames: int
    frame_time_s: float
    rate_hz: float
    channels: int
    units: str
    units_source: str
    stature: float
    stature_m: float
    up: str
    up_source: str
    mapping: str
    mapped: dict[str, str]
    tpose_first_frame: bool

    def to_dict(self) -> BvhInfoRecord:
        """JSON-ready dict of every field (``InspectResult.bvh``)."""
        return {
            "joints": list(self.joints),
            "n_frames": self.n_frames,
            "frame_time_s": self.frame_time_s,
            "rate_hz": self.rate_hz,
            "channels": self.channels,
            "units": self.units,
            "units_source": self.units_source,
            "stature": self.stature,
            "stature_m": self.stature_m,
            "up": self.up,
            "up_source": self.up_source,
            "mapping": self.mapping,
            "mapped": dict(self.mapped),
            "tpose_first_frame": self.tpose_first_frame,
        }


def _axis_vec(up: str) -> F64:
    v = np.zeros(3)
    v[_AXES.index(up[-1])] = -1.0 if up.startswith("-") else 1.0
    return v


def _check_option(path: Path, name: str, value: str, allowed: tuple[str, ...]) -> str:
    v = value.strip().lower()
    if v not in allowed:
        raise IngestError(
            f"{path}: {name} {value!r} is not one of {', '.join(allowed)}",
            path=path,
            field=name,
            value=value,
        )
    return v


def _user_mapping(
    path: Path, mapping: str | Path | None
) -> tuple[dict[str, str] | None, dict[str, str]]:
    if mapping is None:
        side = path.parent / _MAPPING_SIDECAR
        if not side.is_file():
            return None, {}
        mapping = side
    return read_mapping_file(Path(mapping))


@dataclass(frozen=True)
class _Resolved:
    bvh: BvhFile
    rig: RigMapping
    pos: F64  # (T, J + E, 3) forward-kinematics positions, file units
    units: str
    units_source: str
    stature: float  # standing stature estimated from bone lengths, file units
    stature_how: str
    up: str
    up_source: str


def resolve(
    path: str | Path,
    *,
    units: str | None = None,
    up: str | None = None,
    mapping: str | Path | None = None,
) -> _Resolved:
    """Parse a file, run forward kinematics, and settle its rig mapping, unit and up axis (see
    :func:`read_bvh`); a guessed stature outside 1.2–2.1 m is warned about."""
    p = Path(path)
    bvh = parse_bvh(p)
    user, extra = _user_mapping(p, mapping)
    up_given = up if up is not None else extra.get("up")
    if up_given is not None:
        up_given = _check_option(p, "up", up_given, ("x", "y", "z", "-x", "-y", "-z"))
    pos, _ = forward_kinematics(bvh.hierarchy, bvh.motion)
    rig = find_mapping(p, bvh.hierarchy, user, pos, up_given)
    j = rig.joints
    if up_given is not None:
        up_v, up_src = up_given, "given"
    else:
        feet = [j[k] for k in ("LAnkle", "RAnkle") if k in j]
        low = feet if len(feet) == 2 else [_hips_index(j)]
        up_v, _ = up_from_motion(pos[:: max(1, len(pos) // 2000)], j["Head"], low)
        up_src = "guessed"
    stature, how = standing_stature(bvh.hierarchy, pos, j)
    units_given = units if units is not None else extra.get("units")
    if units_given is not None:
        unit = _check_option(p, "units", units_given, tuple(UNITS))
        unit_src = "given"
    else:
        if not stature > 0:
            raise IngestError(
                f"{p}: the arms and legs have no length; pass units explicitly (--units)",
                path=p,
                field="units",
            )
        unit = min(UNITS, key=lambda u: abs(math.log(stature * UNITS[u] / _STATURE_M)))
        unit_src = "guessed"
        metres = stature * UNITS[unit]
        if not _HUMAN_M[0] <= metres <= _HUMAN_M[1]:
            warnings.warn(
                f"{p}: read as {unit} (guessed), the person is {metres:.2f} m tall, outside "
                f"{_HUMAN_M[0]}–{_HUMAN_M[1]} m; if the unit is wrong pass --units "
                f'({", ".join(UNITS)}) or units = "..." in the mapping file',
                GestureDataWarning,
                stacklevel=2,
            )
    return _Resolved(bvh, rig, pos, unit, unit_src, stature, how, up_v, up_src)


def _hips_index(j: dict[str, int]) -> int:
    return j["MidHip"] if "MidHip" in j else j["LHip"]


def _unit(v: F64) -> F64:
    with np.errstate(invalid="ignore", divide="ignore"):
        out: F64 = v / np.linalg.norm(v, axis=-1, keepdims=True)
    return out


def _is_tpose(pos: F64, rig: RigMapping, up: F64) -> bool:
    """Frame 0 of ``pos`` (T, N, 3) a T-pose added by a converter: arms straight out sideways,
    horizontal within 20°, and the first step much larger than any later one."""
    if pos.shape[0] < 3:
        return False
    j = rig.joints
    lat = pos[0, j["LShoulder"]] - pos[0, j["RShoulder"]]
    lat = lat - (lat @ up) * up
    if np.linalg.norm(lat) == 0:
        return False
    lat = lat / np.linalg.norm(lat)
    for s, sign in (("L", 1.0), ("R", -1.0)):
        for a, b in (("Shoulder", "Elbow"), ("Elbow", "Wrist")):
            d = _unit(pos[0, j[f"{s}{b}"]] - pos[0, j[f"{s}{a}"]])
            if float(d @ (sign * lat)) < math.cos(math.radians(20.0)):
                return False
    arms = [j[f"{s}{n}"] for s in "LR" for n in ("Elbow", "Wrist")]
    step = np.linalg.norm(np.diff(pos[:, arms], axis=0), axis=-1).max(axis=1)
    return bool(step[0] > 5.0 * max(float(np.percentile(step[1:], 99)), 1e-9))


def _virtual_camera(pts: F64, up: F64) -> tuple[F64, F64, float]:
    """Rotation (3, 3) world → virtual optical camera, the centre (3,), facing azimuth (deg), from
    (T, 67, 3) ``BODY_25+HANDS`` points in metres (the centre: the mean Neck point)."""
    left = _facing_left(pts, up)
    mean = np.nansum(left, axis=0)
    if not np.linalg.norm(mean) > 0:
        raise IngestError("the shoulders never span a line across the up axis", field="facing")
    left = mean / np.linalg.norm(mean)
    fwd = np.cross(left, up)
    rot = np.stack([left, -up, -fwd])  # rows: camera x (right), y (down), z (forward)
    centre = np.nanmean(pts[:, layouts.index(LAYOUT, "Neck")], axis=0)
    k = [i for i in range(3) if up[i] == 0]
    azimuth = math.degrees(math.atan2(fwd[k[1]], fwd[k[0]]))
    return rot, centre, azimuth


def _facing_left(pts: F64, up: F64) -> F64:
    """(T, 3) unit vectors to the person's left, across the up axis, from the shoulders and (where
    known) the hips."""
    idx = layouts.index
    lat = pts[:, idx(LAYOUT, "LShoulder")] - pts[:, idx(LAYOUT, "RShoulder")]
    hips = pts[:, idx(LAYOUT, "LHip")] - pts[:, idx(LAYOUT, "RHip")]
    lat = lat + np.where(np.isfinite(hips), hips, 0.0)
    lat = lat - (lat @ up)[:, None] * up
    return _unit(lat)


def _head_frame(head_rot: F64, pts: F64, up: F64) -> tuple[F64, F64, F64]:
    """(T, 3) forward, left and up of the head, world axes: the head joint's rotation applied to a
    forward and an up fixed in the head joint's frame, calibrated on the clip (the body's facing
    and the world's up, each averaged in that frame), so that any joint-frame convention gives
    the same face."""
    left = _facing_left(pts, up)
    fwd = np.cross(left, up)
    ok = np.isfinite(fwd).all(axis=1) & (np.linalg.norm(fwd, axis=1) > 0)
    if not ok.any():
        raise IngestError("the shoulders never span a line across the up axis", field="facing")
    h_f = np.einsum("tji,tj->i", head_rot[ok], fwd[ok])  # sum of R^T fwd
    h_u = np.einsum("tji,j->i", head_rot[ok], up)
    h_u = h_u / np.linalg.norm(h_u)
    h_f = h_f - (h_f @ h_u) * h_u
    if not np.linalg.norm(h_f) > 0:
        h_f = np.cross(h_u, np.eye(3)[int(np.argmin(np.abs(h_u)))])
    h_f = h_f / np.linalg.norm(h_f)
    h_l = np.cross(h_u, h_f)
    return tuple(np.einsum("tij,j->ti", head_rot, v) for v in (h_f, h_l, h_u))  # type: ignore[return-value]


def _points(
    res: _Resolved, pos: F64, head_rot: F64, scale: float, up: F64
) -> tuple[npt.NDArray[np.float32], npt.NDArray[np.float32]]:
    """(T, 67, 3) file-frame metric points and (T, 67) confidence of ``BODY_25+HANDS``."""
    rig = res.rig
    j = rig.joints
    n_t = pos.shape[0]
    n_j = len(res.bvh.hierarchy.names)
    idx = layouts.index
    pts = np.full((n_t, layouts.n_points(LAYOUT), 3), np.nan)
    for name in ("Neck", "LShoulder", "LElbow", "LWrist", "RShoulder", "RElbow", "RWrist",
                 "LHip", "RHip", "LKnee", "RKnee", "LAnkle", "RAnkle", "MidHip"):  # fmt: skip
        if name in j:
            pts[:, idx(LAYOUT, name)] = pos[:, j[name]]
    if "LHip" in j and "RHip" in j:
        pts[:, idx(LAYOUT, "MidHip")] = 0.5 * (pos[:, j["LHip"]] + pos[:, j["RHip"]])
    if "Neck" not in j:  # no neck joint: between the shoulders, as OpenPose places it
        pts[:, idx(LAYOUT, "Neck")] = 0.5 * (pos[:, j["LShoulder"]] + pos[:, j["RShoulder"]])
    pts *= scale
    f, lft, u = _head_frame(head_rot, pts, up)
    centre = pos[:, j["Head"]] * scale + 0.09 * u
    face = {
        "Nose": centre + 0.10 * f - 0.03 * u,
        "LEar": centre + 0.075 * lft,
        "REar": centre - 0.075 * lft,
        "LEye": centre + 0.08 * f + 0.032 * lft,
        "REye": centre + 0.08 * f - 0.032 * lft,
    }
    for name, v in face.items():
        pts[:, idx(LAYOUT, name)] = v
    for (side, finger), (chain, tip) in rig.fingers.items():
        hand = f"{side}Hand."
        pts[:, idx(LAYOUT, hand + "Wrist")] = pos[:, j[f"{side}Wrist"]] * scale
        for k, jj in enumerate(chain):
            pts[:, idx(LAYOUT, f"{hand}{finger}{k + 1}")] = pos[:, jj] * scale
        t = n_j + (-1 - tip) if tip < 0 else tip
        pts[:, idx(LAYOUT, f"{hand}{finger}Tip")] = pos[:, t] * scale
    conf = np.where(np.isnan(pts[..., 0]), 0.0, 1.0).astype(np.float32)
    return pts.astype(np.float32), conf


def _chain_rotation(hier: BvhHierarchy, motion: F64, joint: int) -> F64:
    """(T, 3, 3) global rotation of one joint, from forward kinematics of its chain of ancestors
    alone (a rotation depends on nothing else), so the whole skeleton's rotations are never held."""
    chain = [joint]
    while hier.parents[chain[-1]] >= 0:
        chain.append(int(hier.parents[chain[-1]]))
    chain.reverse()
    cols: list[int] = []
    first: list[int] = []
    for k in chain:
        first.append(len(cols))
        cols.extend(
            range(int(hier.first_channel[k]), int(hier.first_channel[k]) + len(hier.channels[k]))
        )
    sub = BvhHierarchy(
        names=tuple(hier.names[k] for k in chain),
        parents=np.arange(-1, len(chain) - 1, dtype=np.int64),
        offsets=hier.offsets[chain],
        channels=tuple(hier.channels[k] for k in chain),
        first_channel=np.asarray(first, dtype=np.int64),
        end_parents=np.zeros(0, dtype=np.int64),
        end_offsets=np.zeros((0, 3)),
        lines=tuple(hier.lines[k] for k in chain),
    )
    _, rots = forward_kinematics(
        sub, motion[:, cols], rotations_of=(len(chain) - 1,), additive=frozenset()
    )
    return rots[len(chain) - 1]


def bvh_info(
    path: str | Path,
    *,
    units: str | None = None,
    up: str | None = None,
    mapping: str | Path | None = None,
) -> BvhInfo:
    """Joints, channels, frames, rate, unit, up axis, matched mapping and T-pose of a BVH file.

    Raises
    ------
    IngestError
        As :func:`read_bvh`.
    """
    res = resolve(path, units=units, up=up, mapping=mapping)
    names = res.bvh.hierarchy.names
    rig = res.rig
    return BvhInfo(
        names,
        res.bvh.n_frames,
        res.bvh.frame_time,
        res.bvh.rate_hz,
        res.bvh.hierarchy.n_channels,
        res.units,
        res.units_source,
        res.stature,
        res.stature * UNITS[res.units],
        res.up,
        res.up_source,
        rig.name,
        {k: names[v] for k, v in rig.joints.items()},
        _is_tpose(res.pos, rig, _axis_vec(res.up)),
    )


def read_bvh(
    path: str | Path,
    *,
    units: str | None = None,
    up: str | None = None,
    mapping: str | Path | None = None,
    keep_tpose: bool = False,
) -> Recording:
    """Read a BVH file as ``BODY_25+HANDS`` keypoints (see :func:`gesturedata.ingest.read`)."""
    p = Path(path)
    res = resolve(p, units=units, up=up, mapping=mapping)
    head_rot = _chain_rotation(res.bvh.hierarchy, res.bvh.motion, res.rig.joints["Head"])
    axis = _axis_vec(res.up)
    pos = res.pos
    tpose = _is_tpose(pos, res.rig, axis)
    counts: dict[str, int] = {"frames": res.bvh.n_frames}
    first = 0
    if tpose and not keep_tpose:
        first = 1
        counts["tpose_frames_dropped"] = 1
    pos, head_rot = pos[first:], head_rot[first:]
    scale = UNITS[res.units]
    pts, conf = _points(replace(res, pos=pos), pos, head_rot, scale, axis)
    rot, centre, azimuth = _virtual_camera(pts.astype(np.float64), axis)
    cam = (pts.astype(np.float64) - centre) @ rot.T
    cam[..., 2] += _CAMERA_M
    times = (np.arange(pos.shape[0]) + first) * res.bvh.frame_time
    times = times - times[0]
    names = res.bvh.hierarchy.names
    prov = Provenance(str(path), sha256_path(p), None, "file").with_step(
        "read_bvh",
        frame_time_s=res.bvh.frame_time,
        rate_hz=res.bvh.rate_hz,
        joints=len(names),
        units=res.units,
        units_source=res.units_source,
        metres_per_unit=scale,
        stature=res.stature,
        stature_m=res.stature * scale,
        stature_estimate=res.stature_how,
        up=res.up,
        up_source=res.up_source,
        facing_azimuth_deg=azimuth,
        mapping=res.rig.name,
        mapped={k: names[v] for k, v in res.rig.joints.items()},
        neck_placed="Neck" not in res.rig.joints,
        tpose_first_frame=tpose,
        tpose_dropped=bool(first),
        frame="virtual camera optical frame, 3 m in front of the person",
    )
    seq = PeopleSequence(
        times.astype(np.float64),
        0,
        cam.astype(np.float32)[:, None],
        conf[:, None],
        LAYOUT,
        "metric",
        "bvh_virtual_camera_optical",
        prov,
    )
    return Recording(str(path), "bvh", people=seq, counts=counts)


def expand_bvh_folders(paths: list[Path]) -> list[Path]:
    """Each folder holding ``.bvh`` entries (and no other recording format) replaced by them in
    name order; other paths unchanged. Every ``.bvh`` entry is taken, a FIFO, a socket or a folder
    so named included, so that it fails as an unreadable file does rather than vanishing."""
    out: list[Path] = []
    for p in paths:
        if p.is_dir() and not (p / "metadata.yaml").is_file():
            found = sorted(f for f in p.iterdir() if f.suffix.lower() == ".bvh")
            if found:
                out.extend(found)
                continue
        out.append(p)
    return out
