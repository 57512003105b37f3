"""Depth images of the demo scene, in millimetres, as an aligned RealSense stream would give them.

The scene is a wall ``WALL_DEPTH_M`` behind the camera's optical centre, the floor below, and the
people in front of it, drawn as capsules (cylinders with round ends) around their bones, a sphere
for the head and thin capsules for the fingers. A capsule is rasterised in the image: for each
pixel near the projected bone, the depth is that of the bone's nearest point minus the capsule's
half-thickness there (the front surface). Zero means "no measurement", as in RealSense data: the
infrared shadow at the left edge of each silhouette and a few random holes per frame.
"""

from __future__ import annotations

from collections.abc import Iterator

import numpy as np
import numpy.typing as npt

from gesturedata.demo.camera import (
    CAMERA_HEIGHT_M,
    CY,
    FX,
    FY,
    HEIGHT,
    WALL_DEPTH_M,
    WIDTH,
    project,
)
from gesturedata.layouts import layout_points

F64 = npt.NDArray[np.float64]
F32 = npt.NDArray[np.float32]
U16 = npt.NDArray[np.uint16]

__all__ = ["CAPSULES", "background_mm", "render_depth_mm"]

_NAMES = {name: i for i, name in enumerate(layout_points("BODY_25+HANDS"))}


def _capsules() -> tuple[tuple[int, int, float], ...]:
    body = [
        ("Neck", "MidHip", 0.125), ("RShoulder", "LShoulder", 0.065), ("RHip", "LHip", 0.085),
        ("RShoulder", "RElbow", 0.045), ("LShoulder", "LElbow", 0.045),
        ("RElbow", "RWrist", 0.035), ("LElbow", "LWrist", 0.035),
        ("RHip", "RKnee", 0.07), ("LHip", "LKnee", 0.07),
        ("RKnee", "RAnkle", 0.05), ("LKnee", "LAnkle", 0.05),
    ]  # fmt: skip
    for h in ("LHand", "RHand"):
        body.append((f"{h}.Wrist", f"{h}.Middle1", 0.032))
        body.append((f"{h}.Thumb1", f"{h}.ThumbTip", 0.011))
        # one capsule per finger, knuckle to last joint (the tip's 2 cm are below a pixel's worth of
        # detail at 2 m, and a curled finger's tip lies against the palm)
        for f in ("Index", "Middle", "Ring", "Pinky"):
            body.append((f"{h}.{f}1", f"{h}.{f}3", 0.0095))
    return tuple((_NAMES[a], _NAMES[b], r) for a, b, r in body)


CAPSULES = _capsules()
"""Drawn bones: (point a, point b, radius in metres for a 1.75 m person), BODY_25+HANDS indices."""
_HEAD_RADIUS_M = 0.095
_U = np.arange(WIDTH, dtype=np.float32)[None, :]
_V = np.arange(HEIGHT, dtype=np.float32)[:, None]
_NECK_RADIUS_M = 0.05


def background_mm() -> U16:
    """(H, W) uint16 depth of the empty scene (wall and floor), millimetres."""
    v = np.arange(HEIGHT, dtype=np.float64)[:, None]
    with np.errstate(divide="ignore"):
        floor = np.where(v > CY, CAMERA_HEIGHT_M * FY / (v - CY), np.inf)
    z = np.minimum(np.broadcast_to(floor, (HEIGHT, WIDTH)), WALL_DEPTH_M)
    out: U16 = np.round(z * 1000.0).astype(np.uint16)
    return out


def _draw(zbuf: F32, a_px: F64, b_px: F64, za: float, zb: float, r_m: float) -> None:
    """Z-buffer one capsule (bone from a to b, radius r_m) into ``zbuf`` (metres), in place."""
    if min(za, zb) < 0.2:
        return
    au, av, bu, bv = float(a_px[0]), float(a_px[1]), float(b_px[0]), float(b_px[1])
    r_max = r_m * FX / min(za, zb)
    u0, v0 = max(int(min(au, bu) - r_max), 0), max(int(min(av, bv) - r_max), 0)
    u1 = min(int(max(au, bu) + r_max) + 2, WIDTH)
    v1 = min(int(max(av, bv) + r_max) + 2, HEIGHT)
    if u0 >= u1 or v0 >= v1:
        return
    u = _U[:, u0:u1] - au
    v = _V[v0:v1, :] - av
    du, dv = bu - au, bv - av
    l2 = du * du + dv * dv
    if l2 < 1e-9:
        t = np.zeros((1, 1), dtype=np.float32)
    else:
        t = np.minimum(np.maximum((u * (du / l2) + v * (dv / l2)), 0.0), 1.0)
    dist2 = (u - t * du) ** 2 + (v - t * dv) ** 2
    z_t = za + t * (zb - za)
    r_px2 = (r_m * FX / z_t) ** 2
    inside = dist2 < r_px2
    surface = z_t - r_m * np.sqrt(np.maximum(1.0 - dist2 / r_px2, 0.0))
    region = zbuf[v0:v1, u0:u1]
    np.minimum(region, np.where(inside, surface, np.inf), out=region)


def _draw_person(zbuf: F32, points_m: F64, scale: float) -> None:
    """Z-buffer one person's capsules; ``points_m`` (67, 3) optical frame, metres."""
    px = project(points_m)
    z = points_m[:, 2]
    for a, b, r in CAPSULES:
        _draw(zbuf, px[a], px[b], float(z[a]), float(z[b]), r * scale)
    ears = 0.5 * (points_m[_NAMES["LEar"]] + points_m[_NAMES["REar"]])
    head = ears + 0.3 * (points_m[_NAMES["Nose"]] - ears)
    neck = points_m[_NAMES["Neck"]]
    hp, npx = project(head), project(neck)
    _draw(zbuf, hp, hp, float(head[2]), float(head[2]), _HEAD_RADIUS_M * scale)
    _draw(zbuf, npx, hp, float(neck[2]), float(head[2]), _NECK_RADIUS_M * scale)


def render_depth_mm(
    people_m: list[tuple[F64, F64, float]],
    rng: np.random.Generator,
    *,
    n_holes: int = 4,
) -> Iterator[U16]:
    """Render depth frames one at a time (a generator, so a long stream never sits in memory).

    Parameters
    ----------
    people_m
        One ``(points, present, scale)`` per person: points (N, 67, 3) in the optical frame,
        metres; present (N,) bool (or float 0/1); scale, their height / 1.75 m (bone thickness).
    rng
        Random generator for the holes.
    n_holes
        Random holes (discs of 1-3 px radius with no measurement) per frame.

    Yields
    ------
    (H, W) uint16 depth, millimetres, 0 = no measurement; N frames.
    """
    bg = background_mm().astype(np.float32) / np.float32(1000.0)
    n = people_m[0][0].shape[0]
    for i in range(n):
        zbuf = np.full((HEIGHT, WIDTH), np.inf, dtype=np.float32)
        for points, present, scale in people_m:
            if present[i]:
                _draw_person(zbuf, points[i], scale)
        person = np.isfinite(zbuf)
        depth = np.where(person, np.minimum(zbuf, bg), bg)
        # infrared shadow: the projector sits right of the sensor, so background just left of a
        # silhouette gets no pattern
        shadow = np.zeros_like(person)
        for k in (1, 2, 3):
            shadow[:, :-k] |= person[:, k:]
        shadow &= ~person
        mm = np.round(depth * np.float32(1000.0))
        mm[shadow] = 0
        for cu, cv, r in zip(
            rng.uniform(0, WIDTH, n_holes),
            rng.uniform(0, HEIGHT, n_holes),
            rng.uniform(1.0, 3.0, n_holes),
            strict=True,
        ):
            u0, v0 = max(int(cu - r), 0), max(int(cv - r), 0)
            u = _U[:, u0 : int(cu + r) + 2] - np.float32(cu)
            v = _V[v0 : int(cv + r) + 2, :] - np.float32(cv)
            mm[v0 : v0 + v.shape[0], u0 : u0 + u.shape[1]][u * u + v * v < r * r] = 0
        yield mm.astype(np.uint16)
