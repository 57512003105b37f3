"""BVH motion capture → a :class:`~gesturedata.types.Recording` of ``BODY_25+HANDS`` keypoints.

Steps: parse (:mod:`._bvh_parse`), forward kinematics (:mod:`._bvh_fk`), rig mapping
(:mod:`._bvh_rig`), then the file's own conventions are resolved: the length unit is guessed from
the rest pose's stature, the up axis from the rest pose's hips → head direction, and the facing
direction from the shoulders and hips over the motion. Points are given in metres in a virtual
camera's optical frame (x right, y down, z forward) 3 m in front of the person, looking at them
(their median facing direction), so the body frame of docs/normalize.md (`to_body_frame`) and its
sanity checks follow without flags. A converter's T-pose first frame is detected and dropped unless
kept.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
import numpy.typing as npt

from gesturedata import layouts
from gesturedata._files import sha256_path
from gesturedata.errors import IngestError
from gesturedata.ingest._bvh_fk import forward_kinematics, rest_positions
from gesturedata.ingest._bvh_parse import BvhFile, parse_bvh
from gesturedata.ingest._bvh_rig import RigMapping, find_mapping, read_mapping_file
from gesturedata.types import PeopleSequence, Provenance, Recording

__all__ = ["LAYOUT", "UNITS", "BvhInfo", "bvh_info", "expand_bvh_folders", "read_bvh", "resolve"]

F64 = npt.NDArray[np.float64]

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
_STATURE_M = 1.70  # rest-pose height, feet to head top, of an adult
_UPPER_M = 0.80  # hips to head top, when the rig has no legs
_CAMERA_M = 3.0  # distance of the virtual camera
_MAPPING_SIDECAR = "bvh-mapping.toml"
_AXES = "xyz"


@dataclass(frozen=True)
class BvhInfo:
    """What a BVH file holds and how it will be read (``inspect`` shows it).

    Attributes
    ----------
    joints
        Joint names in file order.
    n_frames, frame_time_s, rate_hz
        Frames in the file, ``Frame Time`` (s) and 1 / ``Frame Time`` (Hz).
    units, units_source
        Length unit (a key of :data:`UNITS`) and ``"guessed"`` or ``"given"``.
    stature
        Rest-pose height along the up axis, file units.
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
    units: str
    units_source: str
    stature: float
    up: str
    up_source: str
    mapping: str
    mapped: dict[str, str]
    tpose_first_frame: bool

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready dict of every field."""
        return {
            "joints": list(self.joints),
            "n_frames": self.n_frames,
            "frame_time_s": self.frame_time_s,
            "rate_hz": self.rate_hz,
            "units": self.units,
            "units_source": self.units_source,
            "stature": self.stature,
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
    rest: F64
    units: str
    units_source: str
    stature: float
    up: str
    up_source: str


def resolve(
    path: str | Path,
    *,
    units: str | None = None,
    up: str | None = None,
    mapping: str | Path | None = None,
) -> _Resolved:
    """Parse a file and settle its rig mapping, unit and up axis (see :func:`read_bvh`)."""
    p = Path(path)
    bvh = parse_bvh(p)
    user, extra = _user_mapping(p, mapping)
    rig = find_mapping(p, bvh.hierarchy, user)
    rest = rest_positions(bvh.hierarchy)
    j = rig.joints
    up_given = up if up is not None else extra.get("up")
    if up_given is not None:
        up_v = _check_option(p, "up", up_given, ("x", "y", "z", "-x", "-y", "-z"))
        up_src = "given"
    else:
        hips = rest[j["MidHip"]] if "MidHip" in j else 0.5 * (rest[j["LHip"]] + rest[j["RHip"]])
        d = rest[j["Head"]] - hips
        k = int(np.argmax(np.abs(d)))
        up_v = ("-" if d[k] < 0 else "") + _AXES[k]
        up_src = "guessed"
    axis = _axis_vec(up_v)
    heights = rest @ axis
    stature = float(heights.max() - heights.min())
    units_given = units if units is not None else extra.get("units")
    if units_given is not None:
        unit = _check_option(p, "units", units_given, tuple(UNITS))
        unit_src = "given"
    else:
        if stature <= 0:
            raise IngestError(
                f"{p}: the rest pose has no height along {up_v}; pass units explicitly",
                path=p,
                field="units",
            )
        expect = _STATURE_M if "LAnkle" in j and "RAnkle" in j else _UPPER_M
        unit = min(UNITS, key=lambda u: abs(math.log(stature * UNITS[u] / expect)))
        unit_src = "guessed"
    return _Resolved(bvh, rig, rest, unit, unit_src, stature, up_v, up_src)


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


def _virtual_camera(pos: F64, rig: RigMapping, up: F64) -> tuple[F64, F64, float]:
    """Rotation (3, 3) world → virtual optical camera, the centre (3,), facing azimuth (deg)."""
    j = rig.joints
    lat = pos[:, j["LShoulder"]] - pos[:, j["RShoulder"]]
    if "LHip" in j and "RHip" in j:
        lat = lat + pos[:, j["LHip"]] - pos[:, j["RHip"]]
    lat = lat - (lat @ up)[:, None] * up
    lat_u = _unit(lat)
    mean = np.nansum(lat_u, axis=0)
    if not np.linalg.norm(mean) > 0:
        raise IngestError("the shoulders never span a line across the up axis", field="facing")
    left = mean / np.linalg.norm(mean)
    fwd = np.cross(left, up)
    rot = np.stack([left, -up, -fwd])  # rows: camera x (right), y (down), z (forward)
    centre = np.nanmean(pos[:, j["Neck"]], axis=0)
    k = [i for i in range(3) if up[i] == 0]
    azimuth = math.degrees(math.atan2(fwd[k[1]], fwd[k[0]]))
    return rot, centre, azimuth


def _points(
    res: _Resolved, pos: F64, head_rot: F64, scale: float, up: F64
) -> tuple[npt.NDArray[np.float32], npt.NDArray[np.float32]]:
    """(T, 67, 3) file-frame metric points and (T, 67) confidence of ``BODY_25+HANDS``."""
    rig, rest = res.rig, res.rest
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
    pts *= scale
    # face points from the head joint's orientation: at rest (every rotation zero) the head looks
    # where the body faces, so rest forward / left / up turned by the head's global rotation
    rest_left = rest[j["LShoulder"]] - rest[j["RShoulder"]]
    rest_left = _unit(rest_left - (rest_left @ up) * up)
    rest_fwd = np.cross(rest_left, up)
    f, lft, u = (np.einsum("tij,j->ti", head_rot, v) for v in (rest_fwd, rest_left, up))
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


def bvh_info(
    path: str | Path,
    *,
    units: str | None = None,
    up: str | None = None,
    mapping: str | Path | None = None,
) -> BvhInfo:
    """Joints, frames, rate, unit, up axis, matched mapping and T-pose of a BVH file.

    Raises
    ------
    IngestError
        As :func:`read_bvh`.
    """
    res = resolve(path, units=units, up=up, mapping=mapping)
    names = res.bvh.hierarchy.names
    rig = res.rig
    pos, _ = forward_kinematics(res.bvh.hierarchy, res.bvh.motion)
    return BvhInfo(
        names,
        res.bvh.n_frames,
        res.bvh.frame_time,
        res.bvh.rate_hz,
        res.units,
        res.units_source,
        res.stature,
        res.up,
        res.up_source,
        rig.name,
        {k: names[v] for k, v in rig.joints.items()},
        _is_tpose(pos, rig, _axis_vec(res.up)),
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
    head = res.rig.joints["Head"]
    pos, rots = forward_kinematics(res.bvh.hierarchy, res.bvh.motion, rotations_of=(head,))
    head_rot = rots[head]
    axis = _axis_vec(res.up)
    tpose = _is_tpose(pos, res.rig, axis)
    counts: dict[str, int] = {"frames": res.bvh.n_frames}
    first = 0
    if tpose and not keep_tpose:
        first = 1
        counts["tpose_frames_dropped"] = 1
    pos, head_rot = pos[first:], head_rot[first:]
    scale = UNITS[res.units]
    pts, conf = _points(res, pos, head_rot, scale, axis)
    rot, centre, azimuth = _virtual_camera(pos * scale, res.rig, axis)
    cam = (pts.astype(np.float64) - centre * scale) @ rot.T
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
        up=res.up,
        up_source=res.up_source,
        facing_azimuth_deg=azimuth,
        mapping=res.rig.name,
        mapped={k: names[v] for k, v in res.rig.joints.items()},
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
    """Each folder holding ``.bvh`` files (and no other recording format) replaced by its
    ``.bvh`` files in name order; other paths unchanged."""
    out: list[Path] = []
    for p in paths:
        if p.is_dir() and not (p / "metadata.yaml").is_file():
            found = sorted(f for f in p.iterdir() if f.is_file() and f.suffix.lower() == ".bvh")
            if found:
                out.extend(found)
                continue
        out.append(p)
    return out
