"""NAOqi script export: checked by parsing it with ``ast`` (never run), and its JSON twin."""

from __future__ import annotations

import ast
import itertools
import json

import numpy as np
import pytest
from _data import JOINTS

from gesturedata.dataset.folder import read_dataset
from gesturedata.robot_export import export_naoqi


def _assigned(tree: ast.Module, name: str) -> object:
    for node in tree.body:
        if isinstance(node, ast.Assign) and any(
            isinstance(t, ast.Name) and t.id == name for t in node.targets
        ):
            return ast.literal_eval(node.value)
    raise AssertionError(f"no top-level {name} = ...")


def test_script_calls_angle_interpolation_with_the_data(dataset, tmp_path):
    out = export_naoqi(dataset, tmp_path / "play.py")
    assert [p.name for p in out.files] == ["play.py", "play.json"]
    text = (tmp_path / "play.py").read_text(encoding="utf-8")
    tree = ast.parse(text)
    # the robot call: ALProxy("ALMotion", ...).angleInterpolation(names, angles, times, True)
    calls = [n for n in ast.walk(tree) if isinstance(n, ast.Call)]
    interp = [
        c
        for c in calls
        if isinstance(c.func, ast.Attribute) and c.func.attr == "angleInterpolation"
    ]
    assert len(interp) == 1 and len(interp[0].args) == 4
    last = interp[0].args[3]
    assert isinstance(last, ast.Constant) and last.value is True
    proxies = [c for c in calls if isinstance(c.func, ast.Name) and c.func.id == "ALProxy"]
    assert isinstance(proxies[0].args[0], ast.Constant) and proxies[0].args[0].value == "ALMotion"
    imports = [n for n in ast.walk(tree) if isinstance(n, ast.ImportFrom)]
    assert any(n.module == "naoqi" and n.names[0].name == "ALProxy" for n in imports)

    motions = _assigned(tree, "MOTIONS")
    meta = _assigned(tree, "METADATA")
    assert isinstance(motions, list) and isinstance(meta, dict)
    assert meta["robot"] == "pepper" and meta["rate_hz"] == 15.0
    assert meta["source"]["path"] == str(dataset) and len(meta["source"]["sha256"]) == 64
    ds = read_dataset(dataset)
    expected = []
    for name in ds.recording_names():
        t = ds.trajectory(name)
        expected += [
            (t.times[t.segments == s], t.q[t.segments == s]) for s in np.unique(t.segments)
        ]
    assert len(motions) == len(expected) == 3
    for m, (times, q) in zip(motions, expected, strict=True):
        assert m["names"] == list(JOINTS)
        np.testing.assert_array_equal(np.array(m["angleLists"]).T, q)  # repr: exact floats
        for tl in m["timeLists"]:
            # the first key 1 s in (time to reach the first pose), then the data's spacing
            np.testing.assert_allclose(tl, 1.0 + times - times[0], atol=1e-12)
            assert all(b > a > 0 for a, b in itertools.pairwise(tl))
    twin = json.loads((tmp_path / "play.json").read_text())
    assert twin["motions"] == motions
    assert twin["metadata"] == meta


def test_one_motion_per_recording(dataset, tmp_path):
    export_naoqi(dataset, tmp_path / "play.py", per="recording")
    motions = _assigned(ast.parse((tmp_path / "play.py").read_text()), "MOTIONS")
    assert isinstance(motions, list)
    assert [m["name"] for m in motions] == ["r0", "r1"]
    times = motions[0]["timeLists"][0]
    # r0: 21 frames, then 1 s to the first of the next segment's 10 frames
    assert len(times) == 31 and times[21] - times[20] == pytest.approx(1.0)
