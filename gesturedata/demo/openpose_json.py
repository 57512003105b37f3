"""Write detections as an OpenPose ``--write_json`` folder (format version 1.3, 3-D mode).

One file per frame, ``<name>_<frame:012d>_keypoints.json``; a dropped frame has no file. Each person
has ``pose_keypoints_2d`` (25 x [x, y, score], pixels), ``face_keypoints_2d`` (70 x 3, all zero:
the face is not tracked), ``hand_left_keypoints_2d`` and ``hand_right_keypoints_2d`` (21 x 3), and
the ``*_3d`` arrays of OpenPose's 3-D reconstruction mode (x, y, z, score per point), here in metres
in the camera optical frame. Points not detected are 0 with score 0, as OpenPose writes them.
"""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import numpy.typing as npt

from gesturedata.demo._rosfiles import make_readable
from gesturedata.demo.faults import Observations
from gesturedata.layouts import BODY_25
from gesturedata.util.files import atomic_dir

F64 = npt.NDArray[np.float64]

__all__ = ["NOISE_3D_M", "file_name", "write_openpose_json"]

NOISE_3D_M = 0.004
"""Standard deviation of the reconstruction noise on the 3-D points, metres."""
_NB = len(BODY_25)
_FACE_2D = [0] * (70 * 3)
_FACE_3D = [0] * (70 * 4)


def file_name(name: str, frame: int) -> str:
    """The OpenPose file name of frame ``frame``."""
    return f"{name}_{frame:012d}_keypoints.json"


def _flat(values: F64, decimals: int) -> list[float]:
    out: list[float] = np.round(values, decimals).ravel().tolist()
    return out


def _person(px: F64, prob: F64, xyz: F64) -> dict[str, object]:
    seen = prob > 0
    p2 = np.where(seen[:, None], np.concatenate([np.round(px, 3), prob[:, None]], axis=1), 0.0)
    p3 = np.where(seen[:, None], np.concatenate([xyz, prob[:, None]], axis=1), 0.0)
    body, left, right = slice(0, _NB), slice(_NB, _NB + 21), slice(_NB + 21, _NB + 42)
    return {
        "person_id": [-1],
        "pose_keypoints_2d": _flat(p2[body], 6),
        "face_keypoints_2d": _FACE_2D,
        "hand_left_keypoints_2d": _flat(p2[left], 6),
        "hand_right_keypoints_2d": _flat(p2[right], 6),
        "pose_keypoints_3d": _flat(p3[body], 5),
        "face_keypoints_3d": _FACE_3D,
        "hand_left_keypoints_3d": _flat(p3[left], 5),
        "hand_right_keypoints_3d": _flat(p3[right], 5),
    }


def write_openpose_json(
    folder: Path, name: str, obs: Observations, rng: np.random.Generator
) -> int:
    """Write ``obs`` as an OpenPose JSON folder at ``folder`` (replaced atomically).

    Parameters
    ----------
    folder
        The target folder.
    name
        File-name prefix (the video's name).
    obs
        Detections, one per frame.
    rng
        Random generator for the 3-D reconstruction noise.

    Returns
    -------
    The number of files written.
    """
    n, k, _ = obs.truth_m.shape
    xyz = obs.truth_m + rng.normal(0.0, NOISE_3D_M, size=(n, k, 3))
    pb_xyz = obs.passerby_truth_m + rng.normal(0.0, NOISE_3D_M, size=(n, k, 3))
    written = 0
    with atomic_dir(folder, force=True) as tmp:
        for i in range(n):
            if obs.dropped[i]:
                continue
            people = []
            if obs.detected[i]:
                people.append(_person(obs.pixels[i], obs.prob[i], xyz[i]))
            if obs.passerby_present[i]:
                other = _person(obs.passerby_pixels[i], obs.passerby_prob[i], pb_xyz[i])
                people.insert(0 if obs.passerby_first[i] else len(people), other)
            doc = {"version": 1.3, "people": people}
            (tmp / file_name(name, i)).write_text(json.dumps(doc, separators=(",", ":")))
            written += 1
        make_readable(tmp)
    return written
