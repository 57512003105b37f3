"""Text-driven gestures (Ng-Thow-Hing et al.): text, TextGrid, TCB splines, selection,
synchronisation."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from scipy import stats

from gesturedata.speech import (
    LEXICON,
    REST,
    SpeakOptions,
    SpeechError,
    candidates,
    match_textgrid,
    parse_text,
    select_gestures,
    speak,
    tcb_evaluate,
    type_probabilities,
)
from gesturedata.speech.grammar import Candidate
from gesturedata.speech.pos import BuiltinTagger

DONE_TEXT = "Hello, it is a big pleasure to be here. Goodbye!"


def _cli(*args: str) -> subprocess.CompletedProcess[str]:
    return subprocess.run(
        [sys.executable, "-m", "gesturedata", *args], capture_output=True, text=True, timeout=60
    )


# ----------------------------------------------------------------------------- text and tags
def test_tags_set_style_and_topic() -> None:
    words = parse_text("Hi there. <excited>Big news!</excited> <change> <calm>so calm</calm>")
    assert [w.style for w in words] == ["neutral"] * 2 + ["excited"] * 2 + ["calm"] * 2
    assert [w.topic for w in words] == [0, 0, 0, 0, 1, 1]
    assert words[1].pause == "." and words[3].pause == "."


@pytest.mark.parametrize(
    ("text", "match"),
    [
        ("", "empty"),
        ("  ?! ... ,", "no words"),
        ("<excited>never closed", "never closed"),
        ("<calm>a</excited>", "does not match"),
        ("<shout>a</shout>", "unknown tag"),
        ("a < b", "starts no tag"),
    ],
)
def test_bad_text(text: str, match: str) -> None:
    with pytest.raises(SpeechError, match=match):
        parse_text(text)


def test_bad_expressivity() -> None:
    with pytest.raises(SpeechError, match=r"expressivity must be a number in \[0, 1\]"):
        speak("hello", expressivity=1.5)


# ------------------------------------------------------------------------------- TextGrids
def _write_textgrid(path: Path, items: list[tuple[float, float, str]], *, short: bool) -> Path:
    xmax = items[-1][1]
    if short:
        lines = [
            'File type = "ooTextFile"',
            'Object class = "TextGrid"',
            "",
            "0",
            str(xmax),
            "<exists>",
            "1",
            '"IntervalTier"',
            '"words"',
            "0",
            str(xmax),
            str(len(items)),
        ]
        for a, b, lab in items:
            lines += [str(a), str(b), f'"{lab}"']
    else:
        lines = [
            'File type = "ooTextFile"',
            'Object class = "TextGrid"',
            "",
            "xmin = 0",
            f"xmax = {xmax}",
            "tiers? <exists>",
            "size = 1",
            "item []:",
            "    item [1]:",
            '        class = "IntervalTier"',
            '        name = "words"',
            "        xmin = 0",
            f"        xmax = {xmax}",
            f"        intervals: size = {len(items)}",
        ]
        for i, (a, b, lab) in enumerate(items, 1):
            lines += [
                f"        intervals [{i}]:",
                f"            xmin = {a}",
                f"            xmax = {b}",
                f'            text = "{lab}"',
            ]
    path.write_text("\n".join(lines) + "\n", encoding="utf-8")
    return path


def _alignment(text: str) -> list[tuple[float, float, str]]:
    """Words of ``text`` at irregular times with silences between some of them."""
    rng = np.random.default_rng(7)
    t, items = 0.3, [(0.0, 0.3, "")]
    for w in parse_text(text):
        d = float(rng.uniform(0.18, 0.5))
        items.append((round(t, 3), round(t + d, 3), w.text.lower()))
        t += d
        if w.pause:
            items.append((round(t, 3), round(t + 0.3, 3), "sil"))
            t += 0.3
    return items


@pytest.mark.parametrize("short", [False, True])
def test_strokes_start_on_textgrid_word_boundaries(tmp_path: Path, short: bool) -> None:
    text = "Between the river and the hill, we are building a big bridge. Goodbye!"
    items = _alignment(text)
    tg = _write_textgrid(tmp_path / "a.TextGrid", items, short=short)
    timing = match_textgrid(parse_text(text), tg)
    spoken = [(a, b) for a, b, lab in items if lab not in ("", "sil")]
    np.testing.assert_allclose(timing.starts, [a for a, _ in spoken])
    res = speak(text, textgrid=tg, expressivity=0.8, seed=4)
    assert res.spans
    boundaries = {a for a, _, lab in items if lab not in ("", "sil")}
    for s in res.spans:
        assert any(abs(s.stroke_start_s - b) < 1e-9 for b in boundaries)
        assert s.stroke_start_s == pytest.approx(timing.starts[s.first_word])
        assert s.prep_start_s < s.stroke_start_s


def test_textgrid_mismatch_says_where(tmp_path: Path) -> None:
    items = _alignment("hello big world")
    items[2] = (items[2][0], items[2][1], "large")
    tg = _write_textgrid(tmp_path / "b.TextGrid", items, short=False)
    with pytest.raises(SpeechError, match=r"word 2 of the text is 'big' but interval 3"):
        match_textgrid(parse_text("hello big world"), tg)
    tg2 = _write_textgrid(tmp_path / "c.TextGrid", _alignment("hello big"), short=True)
    with pytest.raises(SpeechError, match="goes on with 'world'"):
        match_textgrid(parse_text("hello big world"), tg2)


# ------------------------------------------------------------------------------ TCB splines
def _catmull_rom(kt: np.ndarray, p: np.ndarray, t: np.ndarray) -> np.ndarray:
    """Uniform Catmull–Rom with zero end tangents, written independently of the TCB code."""
    m = np.zeros_like(p)
    m[1:-1] = (p[2:] - p[:-2]) / 2
    out = np.empty((t.size, p.shape[1]))
    for n, tt in enumerate(t):
        i = min(int(tt // 1), len(p) - 2)
        s = tt - i
        out[n] = ((2 * s**3 - 3 * s**2 + 1) * p[i] + (s**3 - 2 * s**2 + s) * m[i]
                  + (-2 * s**3 + 3 * s**2) * p[i + 1] + (s**3 - s**2) * m[i + 1])  # fmt: skip
    return out


def test_tcb_passes_through_keys_and_equals_catmull_rom() -> None:
    rng = np.random.default_rng(0)
    kt = np.arange(6.0)
    p = rng.normal(size=(6, 2))
    for tcb in [(0.3, -0.2, 0.5), (0.0, 0.0, 0.0)]:
        np.testing.assert_allclose(tcb_evaluate(kt, p, kt, *tcb), p, atol=1e-12)
    t = np.linspace(0, 5, 101)
    np.testing.assert_allclose(tcb_evaluate(kt, p, t), _catmull_rom(kt, p, t), atol=1e-12)


def test_tension_tightens_the_curve_toward_the_key_polygon() -> None:
    # seed Fig. 5: the same hand path with more tension follows the straight lines more tightly
    kt = np.arange(5.0)
    p = np.array([[0, 0], [1, 1], [2, 0], [3, 1], [4, 0]], dtype=float)
    t = np.linspace(0, 4, 401)
    dev = []
    for ten in (-0.5, 0.0, 0.5, 1.0):
        xy = tcb_evaluate(kt, p, t, ten)
        # distance (along y) of the drawn path from the straight lines between the keys
        dev.append(np.max(np.abs(xy[:, 1] - np.interp(xy[:, 0], p[:, 0], p[:, 1]))))
    assert dev[0] > dev[1] > dev[2] > dev[3]
    assert dev[3] < dev[2] / 2


# -------------------------------------------------------------------------------- selection
def test_type_frequencies_match_eq2() -> None:
    types = ("emblem", "iconic", "beat", "none")
    x, n = 0.6, 4000
    per = [[Candidate(g, g, k, k) for g in types] for k in range(n)]
    cands = per[0]
    picks = [c.gtype for c in select_gestures(per, x, np.random.default_rng(11))]
    assert len(picks) == n
    probs = type_probabilities([c.gtype for c in cands], x)
    observed = np.array([picks.count(g) for g in probs])
    expected = np.array(list(probs.values())) * n
    assert stats.chisquare(observed, expected).pvalue > 0.01


def test_goodbye_high_expressivity_waves_low_expressivity_beats_or_nothing() -> None:
    words = parse_text("Goodbye")
    tags = BuiltinTagger().tag([w.norm for w in words])
    per = candidates(words, tags)
    assert {c.lexeme for c in per[0]} == {"wave", "none"}
    rng = np.random.default_rng(0)
    high = [select_gestures(per, 0.95, rng)[0].lexeme for _ in range(200)]
    assert high.count("wave") > 180
    text = "We are building large bridges between the mountains and the sea, believe me."
    sample = SpeakOptions(selection="sample")
    res = [speak(text, sample, expressivity=0.05, seed=s).chosen for s in range(10)]
    kinds = [g for r in res for g, *_ in r]
    assert (kinds.count("beat") + kinds.count("none")) / len(kinds) > 0.85


def test_grammars_seed_examples() -> None:
    text = "Hello, the big house between the lake and the forest is growing; we erupt."
    words = parse_text(text)
    per = candidates(words, BuiltinTagger().tag([w.norm for w in words]))
    found = {(c.lexeme, words[c.first].norm) for lst in per for c in lst}
    assert ("wave", "hello") in found and ("apart", "big") in found
    assert ("orient_between", "between") in found
    assert ("cyclic", "growing") in found and ("erupt", "erupt") in found
    assert ("self", "we") in found


def test_speak_cli_waves_on_goodbye_and_holds_hands_apart_on_big(tmp_path: Path) -> None:
    """The issue's done-when command, with the defaults (expressivity 0.5, most likely types)."""
    from gesturedata.dataset.trajectory_io import read_trajectory

    out = tmp_path / "s.parquet"
    res = _cli("speak", DONE_TEXT, "-o", str(out), "--json")
    assert res.returncode == 0, res.stderr
    doc = json.loads(res.stdout)
    spans = {tuple(s["words"]): s for s in doc["spans"]}
    assert spans[("big",)]["lexeme"] == "apart" and spans[("Goodbye",)]["lexeme"] == "wave"
    traj = read_trajectory(out)
    col = {j: traj.q[:, i] for i, j in enumerate(traj.joints)}

    def window(span: dict[str, float]) -> np.ndarray:
        return (traj.times >= span["stroke_start_s"]) & (traj.times <= span["stroke_end_s"])

    big = window(spans[("big",)])
    amp = spans[("big",)]["style"]["amplitude"]
    apart = dict(LEXICON["apart"].keys[0][1])
    for j in ("LShoulderRoll", "RShoulderRoll", "LShoulderPitch", "RShoulderPitch"):
        target = REST[j] + amp * (apart[j] - REST[j])
        assert np.max(np.abs(col[j][big] - target)) < 0.2, j
    bye = window(spans[("Goodbye",)])
    up = LEXICON["wave"].keys[0][1]
    amp = spans[("Goodbye",)]["style"]["amplitude"]
    assert np.all(
        col["RShoulderPitch"][bye]
        < REST["RShoulderPitch"] + amp * (up["RShoulderPitch"] - REST["RShoulderPitch"]) + 0.35
    )
    swings = np.diff(np.sign(np.diff(col["RElbowRoll"][bye])))
    assert np.count_nonzero(swings) >= 3  # the forearm waves back and forth
    assert np.all(np.abs(col["LShoulderRoll"][bye] - REST["LShoulderRoll"]) < 0.1)


def test_head_looks_at_the_active_hand() -> None:
    res = speak("Goodbye", expressivity=1.0, seed=0)
    s = res.spans[0]
    t = res.trajectory
    mid = np.argmin(np.abs(t.times - (s.stroke_start_s + s.stroke_end_s) / 2))
    yaw = t.q[mid, t.joints.index("HeadYaw")]
    assert s.hands == "right" and yaw < -0.2  # right hand raised to the side: head turns right


def test_speak_cli_errors(tmp_path: Path) -> None:
    res = _cli("speak", "<excited>hello", "-o", str(tmp_path / "x.parquet"))
    assert res.returncode == 1 and "never closed" in res.stderr and "Traceback" not in res.stderr
    res = _cli("speak", "!!!", "-o", str(tmp_path / "x.parquet"))
    assert res.returncode == 1 and "no words" in res.stderr


def test_rules_generator_through_train_and_generate(tmp_path: Path) -> None:
    from gesturedata.dataset.folder import DatasetRecording, read_dataset, write_dataset
    from gesturedata.generators.train import generate, train
    from gesturedata.robots import get_robot
    from gesturedata.types import JointTrajectory

    robot = get_robot("pepper")
    joints = robot.unit_joints
    q = np.tile([robot.neutral[j] for j in joints], (40, 1)) + 0.01 * np.sin(np.arange(40))[:, None]
    traj = JointTrajectory(times=np.arange(40) / 15.0, q=q, joints=joints, robot="pepper")
    ds = write_dataset(tmp_path / "ds", [DatasetRecording("r", "s", traj)], unit_length=4, stride=4)
    model = train(ds, "rules", tmp_path / "m", seed=0)
    out = generate(model, seconds=30.0, out=tmp_path / "g", seed=2)
    units = read_dataset(out).units.units
    assert units.shape == (113, 4, 14)
    assert np.ptp(units[..., joints.index("RShoulderPitch")]) > 0.3  # it gestures
