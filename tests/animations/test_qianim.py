"""The .qianim reader: exact Bézier key curves, units, real SoftBank files, bad files."""

from __future__ import annotations

import math
import re
from pathlib import Path

import numpy as np
import pytest
from scipy.optimize import brentq

from gesturedata.errors import IngestError
from gesturedata.ingest.animations import read_animation, read_qianim

HEADER = (
    '<?xml version="1.0" encoding="UTF-8"?>\n'
    '<Animation xmlns:editor="http://www.ald.softbankrobotics.com/animation/editor" '
    'typeVersion="2.0" editor:fps="{fps}">\n'
)


def _tangent(side: str, dx: float, dy: float) -> str:
    return (
        f'<Tangent side="{side}" abscissaParam="{dx}" ordinateParam="{dy}" '
        'editor:interpType="bezier"/>'
    )


def _qianim(path: Path, curves: str, fps: int = 25) -> Path:
    path.write_text(HEADER.format(fps=fps) + curves + "</Animation>\n", encoding="utf-8")
    return path


def _bezier(p: tuple[float, float, float, float], u: float) -> float:
    w = 1 - u
    return w**3 * p[0] + 3 * w * w * u * p[1] + 3 * w * u * u * p[2] + u**3 * p[3]


ONE_CURVE = (
    '<ActuatorCurve fps="25" actuator="HeadPitch" mute="false" unit="degree">\n'
    f'<Key value="0" frame="0">{_tangent("right", 3, 10)}</Key>\n'
    f'<Key value="30" frame="9">{_tangent("left", -3, 0)}{_tangent("right", 2, 0)}</Key>\n'
    f'<Key value="12" frame="15">{_tangent("left", -4, 5)}</Key>\n'
    "</ActuatorCurve>\n"
    '<ActuatorCurve fps="25" actuator="LHand" mute="false" unit="dimensionless">\n'
    f'<Key value="0.2" frame="3">{_tangent("right", 2, 0)}</Key>\n'
    f'<Key value="0.8" frame="9">{_tangent("left", -2, 0)}</Key>\n'
    "</ActuatorCurve>\n"
)


def test_curve_passes_through_keys_and_tangents_shape_it(tmp_path: Path) -> None:
    traj = read_qianim(_qianim(tmp_path / "a.qianim", ONE_CURVE))
    assert traj.joints == ("HeadPitch", "LHand")
    assert traj.rate_hz() == pytest.approx(25.0)
    assert traj.n_frames == 16 and traj.times[-1] == pytest.approx(15 / 25)
    head = traj.column("HeadPitch")
    # exactly through the keys at the key frames (degrees -> radians)
    assert head[0] == 0.0
    assert head[9] == pytest.approx(math.radians(30), abs=1e-15)
    assert head[15] == pytest.approx(math.radians(12), abs=1e-15)
    # between keys 0 and 9 the abscissa control points are 0, 3, 6, 9: x(u) = 9u, so frame 3 is
    # u = 1/3 and y = B(1/3) of the ordinates (0, 0 + 10, 30 + 0, 30) = 110/9 degrees
    assert head[3] == pytest.approx(math.radians(110 / 9), rel=1e-12)
    # between keys 9 and 15 the abscissas 9, 11, 11, 15 are not evenly spaced: solve x(u) = 13
    xs, ys = (9, 11, 11, 15), (30, 30, 17, 12)
    u = brentq(lambda s: _bezier(xs, s) - 13, 0, 1, xtol=1e-15)
    assert head[13] == pytest.approx(math.radians(_bezier(ys, u)), rel=1e-10)
    # hands are dimensionless and hold their first value before their first key
    hand = traj.column("LHand")
    assert hand[0] == hand[3] == pytest.approx(0.2)
    assert hand[12] == pytest.approx(0.8)


def test_tangents_change_the_curve_between_keys(tmp_path: Path) -> None:
    steep = ONE_CURVE.replace(_tangent("right", 3, 10), _tangent("right", 3, 25))
    a = read_qianim(_qianim(tmp_path / "a.qianim", ONE_CURVE)).column("HeadPitch")
    b = read_qianim(_qianim(tmp_path / "b.qianim", steep)).column("HeadPitch")
    assert a[0] == b[0] and a[9] == b[9]
    assert b[3] > a[3]
    # B(1/3) with ordinates (0, 25, 30, 30): 3 * 4/9 * 1/3 * 25 + 3 * 2/3 * 1/9 * 30 + 30/27
    assert b[3] == pytest.approx(math.radians(100 / 9 + 20 / 3 + 10 / 9), rel=1e-12)


def test_missing_tangent_uses_the_automatic_rule(tmp_path: Path) -> None:
    # the middle key is a maximum and has no tangents: the automatic tangent is flat there,
    # with abscissa a third of each interval, so the curve peaks at the key
    curve = (
        '<ActuatorCurve fps="10" actuator="HeadYaw" mute="false" unit="degree">'
        f'<Key value="0" frame="0">{_tangent("right", 2, 0)}</Key>'
        '<Key value="20" frame="6"/>'
        f'<Key value="0" frame="12">{_tangent("left", -2, 0)}</Key>'
        "</ActuatorCurve>"
    )
    yaw = np.degrees(read_qianim(_qianim(tmp_path / "m.qianim", curve, fps=10)).column("HeadYaw"))
    assert yaw.argmax() == 6 and yaw[6] == pytest.approx(20)
    np.testing.assert_allclose(yaw[:7], yaw[12:5:-1], atol=1e-12)  # symmetric curve
    # first segment: abscissas 0, 2, 4, 6 (x = 6u), ordinates 0, 0, 20, 20 at frame 3 (u = 1/2)
    assert yaw[3] == pytest.approx(_bezier((0, 0, 20, 20), 0.5))


def test_muted_curve_is_not_read(tmp_path: Path) -> None:
    muted = ONE_CURVE.replace('actuator="LHand" mute="false"', 'actuator="LHand" mute="true"')
    traj = read_qianim(_qianim(tmp_path / "m.qianim", muted))
    assert traj.joints == ("HeadPitch",)
    assert traj.provenance.steps[0]["muted"] == ["LHand"]


def _expected_from_text(path: Path) -> tuple[list[str], float]:
    """Joint names and duration read with regular expressions, independently of the reader."""
    text = path.read_text(encoding="utf-8")
    names = re.findall(r'actuator="([^"]+)"', text)
    frames = [float(f) for f in re.findall(r'frame="([-0-9.]+)"', text)]
    fps = float(re.search(r' fps="([0-9.]+)"', text).group(1))  # type: ignore[union-attr]
    return names, (max(frames) - min(frames)) / fps


def test_all_softbank_files_read(shared_data: Path) -> None:
    folder = shared_data / "robot_animations" / "qianim_softbank_solitaries"
    files = sorted(folder.glob("*.qianim"))
    assert len(files) == 20
    for f in files:
        traj = read_animation(f)
        names, duration = _expected_from_text(f)
        assert traj.joints == tuple(names), f.name
        assert len(names) == 17 and {"HipPitch", "HipRoll", "KneePitch"} <= set(names)
        assert traj.times[-1] == pytest.approx(duration), f.name
        assert traj.rate_hz() == pytest.approx(25.0)
        assert np.all(np.isfinite(traj.q))
        # angles within a turn; hands are openings in [0, 1]
        assert np.all(np.abs(traj.q) < 2 * np.pi)
        for hand in ("LHand", "RHand"):
            assert np.all((traj.column(hand) >= -1e-9) & (traj.column(hand) <= 1 + 1e-9))
        assert traj.provenance.sha256 and traj.provenance.file == str(f)


def test_real_file_passes_through_its_keys(shared_data: Path) -> None:
    f = shared_data / "robot_animations" / "qianim_softbank_solitaries" / "CheckLeft_01.qianim"
    traj = read_qianim(f)
    text = f.read_text(encoding="utf-8")
    block = re.search(r'actuator="HeadPitch".*?</ActuatorCurve>', text, re.S).group(0)  # type: ignore[union-attr]
    keys = re.findall(r'<Key value="([-0-9.e]+)" frame="([0-9]+)"', block)
    head = traj.column("HeadPitch")
    for value, frame in keys:
        assert head[int(frame)] == pytest.approx(math.radians(float(value)), abs=1e-12)


@pytest.mark.parametrize(
    ("body", "message"),
    [
        ("<Animation><ActuatorCurve", "not well-formed XML"),
        (
            '<Animation typeVersion="2.0"><ActuatorCurve fps="25" actuator="HeadYaw" '
            'unit="furlong"><Key value="1" frame="0"/></ActuatorCurve></Animation>',
            "unit 'furlong'",
        ),
        (
            '<Animation typeVersion="2.0"><ActuatorCurve fps="25" actuator="HeadYaw" '
            'unit="degree"><Key value="1" frame="0"/><Key value="abc" frame="3"/>'
            "</ActuatorCurve></Animation>",
            r"ActuatorCurve #1 \(HeadYaw\) Key #2 has value='abc'",
        ),
        (
            '<Animation typeVersion="2.0"><ActuatorCurve actuator="HeadYaw" unit="degree">'
            '<Key value="1" frame="0"/></ActuatorCurve></Animation>',
            "no fps",
        ),
        ("<Behavior/>", "not <Animation>"),
    ],
)
def test_bad_files_name_file_and_element(tmp_path: Path, body: str, message: str) -> None:
    path = tmp_path / "bad.qianim"
    path.write_text(body, encoding="utf-8")
    with pytest.raises(IngestError, match=message) as err:
        read_qianim(path)
    assert str(path) in str(err.value)
