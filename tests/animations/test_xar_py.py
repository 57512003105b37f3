"""The .xar timeline reader and the Choregraphe Python-export reader (parsed, never executed)."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest

from gesturedata.errors import IngestError
from gesturedata.ingest.animations import (
    read_animation,
    read_choregraphe_py,
    read_qianim,
    read_reference_set,
    read_xar,
)

# written by hand from the documented Choregraphe behaviour format (xar_version 3)
XAR = """<?xml version="1.0" encoding="UTF-8" ?>
<ChoregrapheProject xmlns="http://www.aldebaran-robotics.com/schema/choregraphe/project.xsd"
                    xar_version="3">
  <Box name="root" id="-1" localization="8" tooltip="Root box" x="0" y="0">
    <Input name="onStart" type="1" type_size="1" nature="2" inner="0" id="2" />
    <Timeline enable="0">
      <BehaviorLayer name="behavior_layer1">
        <BehaviorKeyframe name="keyframe1" index="1">
          <Diagram>
            <Box name="Nod" id="1" localization="8" x="100" y="100">
              <Timeline enable="1" fps="20" start_frame="1" end_frame="-1" size="30">
                <ActuatorList model="">
                  <ActuatorCurve name="value" actuator="HeadPitch" mute="0" unit="0">
                    <Key frame="0" value="0">
                      <Tangent side="right" interpType="bezier" abscissaParam="3"
                               ordinateParam="10" />
                    </Key>
                    <Key frame="9" value="30">
                      <Tangent side="left" interpType="bezier" abscissaParam="-3"
                               ordinateParam="0" />
                    </Key>
                  </ActuatorCurve>
                  <ActuatorCurve name="value" actuator="RHand" mute="0" unit="1">
                    <Key frame="0" value="0.1" />
                    <Key frame="6" value="0.9" />
                  </ActuatorCurve>
                  <ActuatorCurve name="value" actuator="HeadYaw" mute="1" unit="0">
                    <Key frame="0" value="50" />
                  </ActuatorCurve>
                </ActuatorList>
              </Timeline>
            </Box>
          </Diagram>
        </BehaviorKeyframe>
      </BehaviorLayer>
    </Timeline>
  </Box>
</ChoregrapheProject>
"""

QIANIM_SAME = """<?xml version="1.0" encoding="UTF-8"?>
<Animation typeVersion="2.0">
  <ActuatorCurve fps="20" actuator="HeadPitch" mute="false" unit="degree">
    <Key value="0" frame="0"><Tangent side="right" abscissaParam="3" ordinateParam="10"/></Key>
    <Key value="30" frame="9"><Tangent side="left" abscissaParam="-3" ordinateParam="0"/></Key>
  </ActuatorCurve>
  <ActuatorCurve fps="20" actuator="RHand" mute="false" unit="dimensionless">
    <Key value="0.1" frame="0"/>
    <Key value="0.9" frame="6"/>
  </ActuatorCurve>
</Animation>
"""


def test_xar_timeline_reads_like_the_same_qianim(tmp_path: Path) -> None:
    (tmp_path / "behavior.xar").write_text(XAR, encoding="utf-8")
    (tmp_path / "same.qianim").write_text(QIANIM_SAME, encoding="utf-8")
    xar = read_xar(tmp_path / "behavior.xar")
    qi = read_qianim(tmp_path / "same.qianim")
    assert xar.joints == ("HeadPitch", "RHand")  # the muted HeadYaw curve is not played
    assert xar.rate_hz() == pytest.approx(20.0)
    np.testing.assert_allclose(xar.q, qi.q, atol=1e-12)
    np.testing.assert_allclose(xar.times, qi.times)
    assert xar.column("HeadPitch")[3] == pytest.approx(math.radians(110 / 9), rel=1e-12)
    assert xar.provenance.steps[0]["format"] == "xar"


def test_xar_without_timeline_curves(tmp_path: Path) -> None:
    path = tmp_path / "empty.xar"
    path.write_text(
        '<ChoregrapheProject xmlns="http://www.aldebaran-robotics.com/schema/choregraphe/'
        'project.xsd" xar_version="3"><Box name="root" id="-1"/></ChoregrapheProject>',
        encoding="utf-8",
    )
    with pytest.raises(IngestError, match="no Timeline with ActuatorCurve"):
        read_xar(path)


PY_BEZIER = """# Choregraphe bezier export in Python.
from naoqi import ALProxy
names = list()
times = list()
keys = list()

names.append("HeadPitch")
times.append([0.0, 0.45])
keys.append([[0.0, [3, -0.1, 0.0], [3, 0.15, 0.17453292519943295]],
             [0.5235987755982988, [3, -0.15, 0.0], [3, 0.1, 0.0]]])

names.append("LHand")
times.append([0.2, 0.5])
keys.append([0.3, 0.9])

try:
    motion = ALProxy("ALMotion", "nao.local", 9559)
    motion.angleInterpolationBezier(names, times, keys)
except BaseException as err:
    print(err)
"""


def test_python_bezier_export(tmp_path: Path) -> None:
    path = tmp_path / "nod.py"
    path.write_text(PY_BEZIER, encoding="utf-8")
    traj = read_choregraphe_py(path, rate_hz=20.0)
    assert traj.joints == ("HeadPitch", "LHand")
    head = traj.column("HeadPitch")
    # seconds: keys at 0 and 0.45 s = samples 0 and 9 at 20 Hz; handles (0.15 s, 10 deg) and
    # (-0.15 s, 0): the same curve as the .xar one, so 0.15 s (sample 3) is 110/9 degrees
    assert head[0] == 0.0 and head[9] == pytest.approx(math.radians(30))
    assert head[3] == pytest.approx(math.radians(110 / 9), rel=1e-9)
    hand = traj.column("LHand")
    assert hand[0] == pytest.approx(0.3) and hand[-1] == pytest.approx(0.9)
    assert traj.times[-1] == pytest.approx(0.5)


def test_python_export_is_never_executed(tmp_path: Path) -> None:
    marker = tmp_path / "EXECUTED"
    path = tmp_path / "evil.py"
    path.write_text(
        "import os; os.system('touch " + str(marker) + "')\n"
        f"open({str(marker)!r}, 'w').write('x')\n"
        "names = ['HeadYaw']\n"
        "times = [[0.0, 1.0]]\n"
        "keys = [[0.0, 0.5]]\n",
        encoding="utf-8",
    )
    traj = read_animation(path, rate_hz=10.0)
    assert not marker.exists()
    assert traj.joints == ("HeadYaw",) and traj.n_frames == 11
    # an expression where a literal is expected is refused, not evaluated
    path.write_text(
        "names = ['HeadYaw']\ntimes = [[0.0, 1.0]]\n"
        f"keys = [[0.0, __import__('os').system('touch {marker}')]]\n",
        encoding="utf-8",
    )
    with pytest.raises(IngestError, match=r"line 3: the .* entries must be literal"):
        read_animation(path, rate_hz=10.0)
    assert not marker.exists()


@pytest.mark.parametrize(
    ("text", "message"),
    [
        ("names = ['A']\ntimes = [[0.0]]\n", "equally long"),
        ("names = ['A']\ntimes = [[0.0, 1.0]]\nkeys = [[1.0]]\n", "2 times and 1 keys"),
        ("names = ['A']\ntimes = [[1.0, 0.5]]\nkeys = [[1.0, 2.0]]\n", "not strictly increasing"),
        ("names = ['A']\ntimes = [[0.0]]\nkeys = [[[1.0, [3, 0.1]]]]\n", "value or"),
        ("names = (\n", "not valid Python"),
    ],
)
def test_python_export_bad_files(tmp_path: Path, text: str, message: str) -> None:
    path = tmp_path / "bad.py"
    path.write_text(text, encoding="utf-8")
    with pytest.raises(IngestError, match=message) as err:
        read_choregraphe_py(path, rate_hz=10.0)
    assert str(path) in str(err.value)


def test_python_export_needs_a_rate(tmp_path: Path) -> None:
    path = tmp_path / "a.py"
    path.write_text(PY_BEZIER, encoding="utf-8")
    with pytest.raises(IngestError, match="no frame rate"):
        read_animation(path)


def test_reference_set_mixed_formats_resampled(tmp_path: Path, shared_data: Path) -> None:
    (tmp_path / "behavior.xar").write_text(XAR, encoding="utf-8")
    (tmp_path / "nod.py").write_text(PY_BEZIER, encoding="utf-8")
    real = shared_data / "robot_animations" / "qianim_softbank_solitaries" / "Funny_02.qianim"
    sets = read_reference_set([tmp_path, real], rate_hz=15.0)
    assert [Path(t.provenance.file).name for t in sets] == [
        "behavior.xar",
        "nod.py",
        "Funny_02.qianim",
    ]
    for t in sets:
        assert t.rate_hz() == pytest.approx(15.0)
        assert t.provenance.steps[-1] == {"step": "resample", "rate_hz": 15.0}
    native = read_qianim(real)
    assert sets[2].times[-1] <= native.times[-1] + 1e-9
    expected = [np.interp(sets[2].times, native.times, c) for c in native.q.T]
    np.testing.assert_allclose(sets[2].q.T, expected, atol=1e-12)


def test_reference_set_bad_paths(tmp_path: Path) -> None:
    with pytest.raises(IngestError, match="no animation files"):
        read_reference_set(tmp_path, rate_hz=15.0)
    (tmp_path / "notes.txt").write_text("x", encoding="utf-8")
    with pytest.raises(IngestError, match=r"unknown animation type '\.txt'"):
        read_reference_set([tmp_path / "notes.txt"], rate_hz=15.0)
    with pytest.raises(IngestError, match="no such file"):
        read_reference_set([tmp_path / "missing.qianim"], rate_hz=15.0)
