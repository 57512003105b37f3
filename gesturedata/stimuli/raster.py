"""A small vectorised ray-casting rasteriser of capsules and ellipsoids, with Lambert shading.

The camera is a pinhole at a fixed eye point, so every ray starts at the same origin and each
primitive's intersection needs only two or three dot products per pixel (numpy, float32, inside
the primitive's projected bounding box). A z-buffer keeps the nearest surface per pixel (exact
visibility, no sorting needed); the static body (torso, legs, base) is cast once per clip and
each frame only re-casts the moving parts (head, arms, hands) inside their bounding boxes.

Shading: a key light and a fill light (Lambert, ``max(0, n·l)``), an ambient term and a small
Blinn-Phong highlight, the same for every system and every robot.

Frames: the scene is in the robot's ``torso`` frame (X forward, Y left, Z up, metres).
"""

from __future__ import annotations

import functools
from collections.abc import Callable, Iterator
from dataclasses import dataclass

import numpy as np
import numpy.typing as npt

from gesturedata.types import F32, F64, U8

__all__ = ["Camera", "Capsule", "Ellipsoid", "Rasterizer"]


_KEY = np.array([0.55, 0.45, 0.70])  # towards the key light (front, robot's left, above)
_FILL = np.array([0.60, -0.70, 0.20])  # towards the fill light (front, robot's right)
_AMBIENT, _KEY_I, _FILL_I, _SPEC_I, _SHININESS = 0.28, 0.62, 0.22, 0.18, 24.0


@dataclass(frozen=True)
class Camera:
    """A pinhole camera looking from ``eye_m`` at ``target_m`` with Z up.

    Attributes
    ----------
    eye_m, target_m
        (3,) positions, metres, in the scene frame (``torso``: X forward, Y left, Z up).
    vfov_deg
        Vertical field of view, degrees.
    width_px, height_px
        Image size, pixels.
    """

    eye_m: tuple[float, float, float]
    target_m: tuple[float, float, float]
    vfov_deg: float
    width_px: int
    height_px: int

    def basis(self) -> tuple[F64, F64, F64]:
        """Unit (forward, right, up) vectors of the camera, each (3,)."""
        return _basis(self.eye_m, self.target_m)

    @property
    def focal_px(self) -> float:
        """Focal length in pixels (from the vertical field of view)."""
        return 0.5 * self.height_px / float(np.tan(np.radians(self.vfov_deg) / 2.0))

    def rays(self) -> F32:
        """(H, W, 3) unit ray directions through the pixel centres (scene frame)."""
        fwd, right, up = self.basis()
        f = self.focal_px
        u = (np.arange(self.width_px) + 0.5 - self.width_px / 2.0) / f
        v = (np.arange(self.height_px) + 0.5 - self.height_px / 2.0) / f
        d = fwd[None, None, :] + u[None, :, None] * right - v[:, None, None] * up
        d /= np.linalg.norm(d, axis=2, keepdims=True)
        return d.astype(np.float32)

    def project(self, points_m: F64) -> tuple[F64, F64]:
        """Pixel coordinates (N, 2) (x right, y down) and depths (N,) m of points (N, 3) m."""
        fwd, right, up = self.basis()
        d = np.asarray(points_m, float) - np.asarray(self.eye_m, float)
        z = d @ fwd
        f = self.focal_px
        px = np.stack(
            [self.width_px / 2.0 + f * (d @ right) / z, self.height_px / 2.0 - f * (d @ up) / z],
            axis=-1,
        )
        return px, z


@functools.lru_cache(maxsize=16)
def _basis(
    eye_m: tuple[float, float, float], target_m: tuple[float, float, float]
) -> tuple[F64, F64, F64]:
    """Unit (forward, right, up) vectors of a camera at ``eye_m`` aiming at ``target_m``, Z up."""
    eye, target = np.asarray(eye_m, float), np.asarray(target_m, float)
    fwd = (target - eye) / np.linalg.norm(target - eye)
    right = np.cross(fwd, [0.0, 0.0, 1.0])
    right /= np.linalg.norm(right)
    up = np.cross(right, fwd)
    return fwd, right, up


@dataclass(frozen=True)
class Capsule:
    """Capsules (segments with a radius) of one frame.

    Attributes
    ----------
    a_m, b_m
        (P, 3) segment end points, metres.
    radius_m
        (P,) radii, metres.
    color
        (P, 3) albedo, RGB in 0 … 1.
    """

    a_m: F64
    b_m: F64
    radius_m: F64
    color: F64


@dataclass(frozen=True)
class Ellipsoid:
    """Ellipsoids of one frame.

    Attributes
    ----------
    center_m
        (E, 3) centres, metres.
    rotation
        (E, 3, 3) columns are the ellipsoid's axes in the scene frame.
    radii_m
        (E, 3) semi-axes along those columns, metres.
    color
        (E, 3) albedo, RGB in 0 … 1.
    """

    center_m: F64
    rotation: F64
    radii_m: F64
    color: F64


class _Buffers:
    """Depth (m), normal and material (an index into ``palette``, -1 where nothing was hit) of
    a pixel rectangle whose top-left pixel is (``y0``, ``x0``), filled primitive by primitive."""

    def __init__(self, depth: F32, y0: int, x0: int) -> None:
        self.depth, self.y0, self.x0 = depth, y0, x0
        self.normal: F32 = np.empty((*depth.shape, 3), dtype=np.float32)  # read where hit
        self.material = np.full(depth.shape, -1, dtype=np.int16)
        self.palette: list[F64] = []

    def shade_into(self, image: U8, shade: Callable[[F32, F32], U8]) -> None:
        """Write the shaded hits into ``image`` (the same rectangle, uint8 BGR)."""
        hit = self.material >= 0
        if self.palette:
            albedo = np.asarray(self.palette, dtype=np.float32)[self.material[hit]]
            image[hit] = shade(self.normal[hit], albedo)


class Rasterizer:
    """Casts a scene of capsules and ellipsoids from a fixed :class:`Camera`.

    Parameters
    ----------
    camera
        The camera of every frame.
    background
        (H, W, 3) uint8 BGR image behind the scene.
    """

    def __init__(self, camera: Camera, background: U8) -> None:
        self.camera = camera
        self._rays = camera.rays()
        self._eye = np.asarray(camera.eye_m, dtype=np.float64)
        h, w = camera.height_px, camera.width_px
        self._static_depth = np.full((h, w), np.inf, dtype=np.float32)
        self._static_image = np.ascontiguousarray(background, dtype=np.uint8).copy()
        v, l_key, l_fill = self._lights()
        self._view, self._key, self._fill = v, l_key, l_fill

    def _lights(self) -> tuple[F32, F32, F32]:
        fwd, _, _ = self.camera.basis()
        return (
            (-fwd).astype(np.float32),
            (_KEY / np.linalg.norm(_KEY)).astype(np.float32),
            (_FILL / np.linalg.norm(_FILL)).astype(np.float32),
        )

    # ------------------------------------------------------------------------------ public
    def set_static(self, capsules: Capsule | None, ellipsoids: Ellipsoid | None) -> None:
        """Cast the parts that never move once; :meth:`render` draws over them."""
        h, w = self.camera.height_px, self.camera.width_px
        buf = _Buffers(np.full((h, w), np.inf, dtype=np.float32), 0, 0)
        self._cast_all(buf, capsules, ellipsoids)
        self._static_depth = buf.depth
        buf.shade_into(self._static_image, self._shade)

    def render(self, capsules: Capsule | None, ellipsoids: Ellipsoid | None) -> U8:
        """(H, W, 3) uint8 BGR image of the static scene with these moving parts."""
        out = self._static_image.copy()
        box = self._union_box(capsules, ellipsoids)
        if box is None:
            return out
        y0, y1, x0, x1 = box
        buf = _Buffers(self._static_depth[y0:y1, x0:x1].copy(), y0, x0)
        self._cast_all(buf, capsules, ellipsoids)
        buf.shade_into(out[y0:y1, x0:x1], self._shade)
        return out

    # ------------------------------------------------------------------------------ casting
    def _boxes(self, centers: F64, radii: F64) -> npt.NDArray[np.int64]:
        """(N, 4) pixel boxes y0, y1, x0, x1 (clipped to the image) of spheres (N, 3), (N,)."""
        px, z = self.camera.project(centers)
        z = np.maximum(z, radii + 1e-3)
        r_px = self.camera.focal_px * radii / np.sqrt(np.maximum(z**2 - radii**2, 1e-9))
        r_px = r_px * 1.08 + 2.0
        h, w = self.camera.height_px, self.camera.width_px
        box = np.stack(
            [px[:, 1] - r_px, px[:, 1] + r_px + 1, px[:, 0] - r_px, px[:, 0] + r_px + 1], axis=1
        )
        out: npt.NDArray[np.int64] = np.floor(box).astype(np.int64)
        out[:, :2] = np.clip(out[:, :2], 0, h)
        out[:, 2:] = np.clip(out[:, 2:], 0, w)
        return out

    def _capsule_boxes(self, c: Capsule) -> npt.NDArray[np.int64]:
        ba = self._boxes(c.a_m, c.radius_m)
        bb = self._boxes(c.b_m, c.radius_m)
        return np.stack(
            [
                np.minimum(ba[:, 0], bb[:, 0]),
                np.maximum(ba[:, 1], bb[:, 1]),
                np.minimum(ba[:, 2], bb[:, 2]),
                np.maximum(ba[:, 3], bb[:, 3]),
            ],
            axis=1,
        )

    def _ellipsoid_boxes(self, e: Ellipsoid) -> npt.NDArray[np.int64]:
        return self._boxes(e.center_m, e.radii_m.max(axis=1))

    def _union_box(
        self, capsules: Capsule | None, ellipsoids: Ellipsoid | None
    ) -> tuple[int, int, int, int] | None:
        boxes = []
        if capsules is not None and len(capsules.radius_m):
            boxes.append(self._capsule_boxes(capsules))
        if ellipsoids is not None and len(ellipsoids.radii_m):
            boxes.append(self._ellipsoid_boxes(ellipsoids))
        if not boxes:
            return None
        b = np.concatenate(boxes)
        y0, y1, x0, x1 = (
            int(b[:, 0].min()),
            int(b[:, 1].max()),
            int(b[:, 2].min()),
            int(b[:, 3].max()),
        )
        if y1 <= y0 or x1 <= x0:
            return None
        return y0, y1, x0, x1

    def _cast_all(self, buf: _Buffers, caps: Capsule | None, ells: Ellipsoid | None) -> None:
        # misses are NaN (sqrt of a negative discriminant) and lose every depth comparison
        with np.errstate(invalid="ignore", divide="ignore"):
            if caps is not None and len(caps.radius_m):
                self._cast_capsules(buf, caps)
            if ells is not None and len(ells.radii_m):
                self._cast_ellipsoids(buf, ells)

    def _box_rays(
        self, boxes: npt.NDArray[np.int64]
    ) -> Iterator[tuple[int, tuple[int, int, int, int], F32]]:
        """``(k, (y0, y1, x0, x1), rays)`` of every non-empty screen box ``k`` of ``boxes``
        (rows ``y0, y1, x0, x1``, half-open), with the box's (h, w, 3) ray directions."""
        for k, row in enumerate(boxes):
            y0, y1, x0, x1 = (int(v) for v in row)
            if y1 > y0 and x1 > x0:
                yield k, (y0, y1, x0, x1), self._rays[y0:y1, x0:x1]

    def _commit(
        self, buf: _Buffers, t: F32, normal: F32, color: F64, box: tuple[int, int, int, int]
    ) -> None:
        """Keep the hits ``t`` (h, w) nearer than the buffer, with their normals (h, w, 3)."""
        y0, y1, x0, x1 = box
        sl = (slice(y0 - buf.y0, y1 - buf.y0), slice(x0 - buf.x0, x1 - buf.x0))
        depth = buf.depth[sl]
        win = t < depth
        np.copyto(depth, t, where=win)
        np.copyto(buf.normal[sl], normal, where=win[..., None])
        np.copyto(buf.material[sl], len(buf.palette), where=win)
        buf.palette.append(color)

    def _cast_capsules(self, buf: _Buffers, c: Capsule) -> None:
        """Ray–capsule intersection: the nearer of the cylinder (between the end planes) and
        the two end spheres (I. Quilez's formulation), per capsule inside its box."""
        ro = self._eye
        ba_all = c.b_m - c.a_m
        oa_all = ro - c.a_m
        baba_all = np.einsum("pk,pk->p", ba_all, ba_all)
        baoa_all = np.einsum("pk,pk->p", ba_all, oa_all)
        oaoa_all = np.einsum("pk,pk->p", oa_all, oa_all)
        obob_all = np.einsum("pk,pk->p", oa_all - ba_all, oa_all - ba_all)
        for k, box, rd in self._box_rays(self._capsule_boxes(c)):
            r2 = float(c.radius_m[k]) ** 2
            ba = ba_all[k].astype(np.float32)
            baba, baoa = float(baba_all[k]), float(baoa_all[k])
            bard = rd @ ba
            rdoa = rd @ oa_all[k].astype(np.float32)
            # end spheres: origin minus centre is oa (at a) and oa - ba (at b)
            t = -rdoa - np.sqrt(rdoa * rdoa - np.float32(oaoa_all[k] - r2))
            rdob = rdoa - bard
            np.fmin(t, -rdob - np.sqrt(rdob * rdob - np.float32(obob_all[k] - r2)), out=t)
            if baba > 1e-12:
                qa = baba - bard * bard
                qb = baba * rdoa - baoa * bard
                qc = baba * float(oaoa_all[k]) - baoa * baoa - r2 * baba
                tb = (-qb - np.sqrt(qb * qb - qa * qc)) / qa
                y = baoa + tb * bard
                tb[~((y > 0) & (y < baba))] = np.nan
                np.fmin(t, tb, out=t)
            # normal: from the nearest point of the segment, (p - a - h ba) / r
            p = t[..., None] * rd + oa_all[k].astype(np.float32)  # p - a
            if baba > 1e-12:
                h = np.clip((p @ ba) / np.float32(baba), 0.0, 1.0)
                p -= h[..., None] * ba
            p *= np.float32(1.0 / np.sqrt(r2))
            self._commit(buf, t, p, c.color[k], box)

    def _cast_ellipsoids(self, buf: _Buffers, e: Ellipsoid) -> None:
        """Ray–ellipsoid intersection in the ellipsoid's frame scaled to a unit sphere."""
        for k, box, rd in self._box_rays(self._ellipsoid_boxes(e)):
            rot, radii = e.rotation[k], e.radii_m[k]
            if radii[0] == radii[1] == radii[2]:  # a sphere: no change of frame needed
                oc = (self._eye - e.center_m[k]).astype(np.float32)
                r = float(radii[0])
                b = rd @ oc
                t = -b - np.sqrt(b * b - np.float32(oc @ oc - r * r))
                n = t[..., None] * rd + oc
                n *= np.float32(1.0 / r)
                self._commit(buf, t, n, e.color[k], box)
                continue
            o = ((rot.T @ (self._eye - e.center_m[k])) / radii).astype(np.float32)
            d = rd @ (rot / radii[None, :]).astype(np.float32)  # ray directions, unit-sphere frame
            d0, d1, d2 = d[..., 0], d[..., 1], d[..., 2]
            qa = d0 * d0 + d1 * d1 + d2 * d2
            qb = d @ o
            t = (-qb - np.sqrt(qb * qb - qa * np.float32(o @ o - 1.0))) / qa
            s = t[..., None] * d + o  # on the unit sphere
            n = (s / radii.astype(np.float32)) @ rot.T.astype(np.float32)
            n /= np.linalg.norm(n, axis=-1, keepdims=True)
            self._commit(buf, t, n, e.color[k], box)

    # ------------------------------------------------------------------------------ shading
    def _shade(self, normal: F32, albedo: F32) -> U8:
        """(n, 3) uint8 BGR colours of surface points with unit normals (n, 3), albedo RGB."""
        diff = _KEY_I * np.maximum(normal @ self._key, 0.0) + _FILL_I * np.maximum(
            normal @ self._fill, 0.0
        )
        half = self._key + self._view
        half /= np.linalg.norm(half)
        spec = _SPEC_I * np.maximum(normal @ half, 0.0) ** _SHININESS
        rgb = albedo * (_AMBIENT + diff)[:, None] + spec[:, None]
        bgr: U8 = np.clip(rgb[:, ::-1] * 255.0, 0.0, 255.0).astype(np.uint8)
        return bgr
