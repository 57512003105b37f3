"""Reader of Choregraphe / QiSDK ``.qianim`` animations (XML, ``Animation typeVersion="2.0"``).

Layout::

    <Animation typeVersion="2.0" editor:fps="25">
      <ActuatorCurve fps="25" actuator="HeadPitch" mute="false" unit="degree">
        <Key value="-11.4" frame="0">
          <Tangent side="right" abscissaParam="16" ordinateParam="0" editor:interpType="bezier"/>
        </Key>
        ...

Each curve is sampled once per frame at its ``fps`` (all curves of a file must share it) with the
Bézier rules of :mod:`gesturedata.ingest.animations._curves`. Units: ``degree`` → radians,
``dimensionless`` (hands, 0 … 1) and ``radian`` as they are. Muted curves (``mute="true"``) are
not played and so not read. Joints without a curve are absent from the trajectory.
"""

from __future__ import annotations

import math
import xml.etree.ElementTree as ET
from pathlib import Path

import numpy as np

from gesturedata.errors import IngestError
from gesturedata.ingest._reader_boundary import reader_boundary
from gesturedata.ingest.animations._curves import Curve, trajectory_from_curves
from gesturedata.types import JointTrajectory

__all__ = ["parse_curve", "read_qianim"]

_UNIT_SCALE = {
    "degree": math.pi / 180.0,
    "radian": 1.0,
    "dimensionless": 1.0,
    "percent": 1.0,
    # .xar files number the units: 0 degree, 1 percent (hands 0 … 1)
    "0": math.pi / 180.0,
    "1": 1.0,
}
HANDS = ("LHand", "RHand")


def local(tag: str) -> str:
    """Element name without its XML namespace."""
    return tag.rsplit("}", 1)[-1]


def attr(elem: ET.Element, name: str) -> str | None:
    """Attribute by local name, with or without a namespace prefix."""
    if name in elem.attrib:
        return elem.attrib[name]
    for key, value in elem.attrib.items():
        if local(key) == name:
            return value
    return None


def _number(elem: ET.Element, name: str, path: Path, where: str) -> float:
    text = attr(elem, name)
    try:
        value = float(text) if text is not None else math.nan
    except ValueError:
        value = math.nan
    if not math.isfinite(value):
        raise IngestError(
            f"{path}: {where} has {name}={text!r}; expected a finite number",
            path=path,
            field=name,
            value=text,
        )
    return value


def parse_curve(elem: ET.Element, path: Path, index: int) -> Curve | None:
    """One ``ActuatorCurve`` element → :class:`Curve` (None when muted or without keys)."""
    actuator = attr(elem, "actuator")
    where = f"ActuatorCurve #{index + 1}"
    if not actuator:
        raise IngestError(f"{path}: {where} has no actuator attribute", path=path, field="actuator")
    where = f"ActuatorCurve #{index + 1} ({actuator})"
    if (attr(elem, "mute") or "false").lower() in ("true", "1"):
        return None
    unit = attr(elem, "unit")
    if unit is None or unit == "-1":
        # NAOqi's rule for a curve without unit: degrees, except the hands
        unit = "1" if actuator in HANDS else "0"
    if unit not in _UNIT_SCALE:
        raise IngestError(
            f"{path}: {where} has unit {unit!r}; known units are degree, radian, dimensionless",
            path=path,
            field="unit",
            value=unit,
        )
    keys = [k for k in elem if local(k.tag) == "Key"]
    if not keys:
        return None
    frames = np.empty(len(keys))
    values = np.empty(len(keys))
    left = np.full((len(keys), 2), np.nan)
    right = np.full((len(keys), 2), np.nan)
    for i, key in enumerate(keys):
        kw = f"{where} Key #{i + 1}"
        frames[i] = _number(key, "frame", path, kw)
        values[i] = _number(key, "value", path, kw)
        for tan in key:
            if local(tan.tag) != "Tangent":
                continue
            side = (attr(tan, "side") or "").lower()
            dx = _number(tan, "abscissaParam", path, f"{kw} Tangent")
            dy = _number(tan, "ordinateParam", path, f"{kw} Tangent")
            if side in ("left", "0"):
                left[i] = dx, dy
            elif side in ("right", "1"):
                right[i] = dx, dy
            else:
                raise IngestError(
                    f"{path}: {kw} has a Tangent with side {side!r}; expected left or right",
                    path=path,
                    field="side",
                    value=side,
                )
    order = np.argsort(frames, kind="stable")
    frames, values, left, right = frames[order], values[order], left[order], right[order]
    if np.any(np.diff(frames) == 0):
        dup = frames[1:][np.diff(frames) == 0]
        raise IngestError(
            f"{path}: {where} has two keys at frame {dup[0]:g}; keep one",
            path=path,
            field="frame",
            value=float(dup[0]),
        )
    return Curve(actuator, frames, values, left, right, _UNIT_SCALE[unit])


class _DeclarationRefusedError(Exception):
    """Internal: the document declares a DOCTYPE or an entity."""


def _refuse(*_: object) -> None:
    raise _DeclarationRefusedError


def _refuse_external(*_: object) -> int:
    raise _DeclarationRefusedError


def parse_xml(path: Path) -> ET.Element:
    """Parse an XML file; errors name the file and the line.

    A document with a DOCTYPE or an entity declaration is refused before it is built (animation
    files have neither): no external entity is resolved and no entity is expanded.
    """
    from xml.parsers import expat

    from gesturedata.ingest._reader_limits import check_regular

    check_regular(path, "robot animation")
    try:
        data = path.read_bytes()
    except OSError as err:
        raise IngestError(f"{path}: cannot read ({err})", path=path) from err
    check = expat.ParserCreate()
    check.StartDoctypeDeclHandler = _refuse
    check.EntityDeclHandler = _refuse
    check.ExternalEntityRefHandler = _refuse_external
    try:
        check.Parse(data, True)
        return ET.fromstring(data)
    except _DeclarationRefusedError:
        raise IngestError(
            f"{path}: the XML declares a DOCTYPE or entities; animation files have none, and "
            "gesturedata neither resolves external entities nor expands entities",
            path=path,
        ) from None
    except (ET.ParseError, expat.ExpatError) as err:
        raise IngestError(f"{path}: not well-formed XML ({err})", path=path) from err


def curves_of(container: ET.Element, path: Path) -> tuple[list[Curve], list[str]]:
    """Unmuted curves under ``container`` and the names of the muted ones."""
    curves: list[Curve] = []
    muted: list[str] = []
    seen: set[str] = set()
    for i, elem in enumerate(e for e in container.iter() if local(e.tag) == "ActuatorCurve"):
        curve = parse_curve(elem, path, i)
        name = attr(elem, "actuator") or ""
        if curve is None:
            muted.append(name)
            continue
        if curve.actuator in seen:
            raise IngestError(
                f"{path}: two curves animate {curve.actuator}; keep one",
                path=path,
                field="actuator",
                value=curve.actuator,
            )
        seen.add(curve.actuator)
        curves.append(curve)
    return curves, muted


@reader_boundary
def read_qianim(path: str | Path, *, robot: str = "pepper") -> JointTrajectory:
    """Read a ``.qianim`` file, sampled once per frame at the file's rate.

    Parameters
    ----------
    path
        The ``.qianim`` file.
    robot
        Robot name given to the trajectory.

    Returns
    -------
    JointTrajectory
        (T, J) radians (hands 0 … 1) for the J animated joints, times from the first key.
    """
    path = Path(path)
    root = parse_xml(path)
    if local(root.tag) != "Animation":
        raise IngestError(
            f"{path}: root element is <{local(root.tag)}>, not <Animation>; is it a .qianim file?",
            path=path,
        )
    curves, muted = curves_of(root, path)
    if not curves:
        raise IngestError(f"{path}: no unmuted ActuatorCurve with keys", path=path)
    rates = set()
    for elem in (e for e in root.iter() if local(e.tag) == "ActuatorCurve"):
        text = attr(elem, "fps") or attr(root, "fps")
        if text is not None:
            rates.add(_number(elem if attr(elem, "fps") else root, "fps", path, "fps"))
    if not rates:
        raise IngestError(
            f"{path}: no fps attribute on the Animation or its curves", path=path, field="fps"
        )
    if len(rates) > 1:
        raise IngestError(
            f"{path}: curves have different fps {sorted(rates)}; one rate per file is supported",
            path=path,
            field="fps",
            value=sorted(rates),
        )
    fps = rates.pop()
    if fps <= 0:
        raise IngestError(f"{path}: fps must be positive, got {fps:g}", path=path, field="fps")
    return trajectory_from_curves(
        curves, step=1.0, rate_hz=fps, path=str(path), fmt="qianim", robot=robot, muted=muted
    )
