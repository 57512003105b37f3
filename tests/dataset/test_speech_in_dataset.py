"""Speech sidecars kept in datasets, aligned with the frames, and the synchrony they allow
(issue 25).

Oracles: the sidecar's own values interpolated here with numpy at the frames' times; word starts
placed on frames by brute force; hashlib for the sidecar's digest; a robot trajectory built here
whose hand strokes turn at known times, scored against speech onsets at those times and half a
stroke period away.
"""

from __future__ import annotations

import hashlib
import re
import shutil
import warnings
from pathlib import Path

import numpy as np
import pytest

from gesturedata.dataset import read_dataset
from gesturedata.dataset._parquet import DatasetRecording
from gesturedata.dataset.conversion import ConvertOptions, convert
from gesturedata.dataset.folder import write_dataset
from gesturedata.errors import DatasetError, GestureDataWarning
from gesturedata.evaluation.synchrony_scores import add_synchrony, dataset_synchrony
from gesturedata.ingest import SpeechTrack
from gesturedata.types import JointTrajectory, Provenance

TRIAL = "0_1_trial_24_p0_lopen_combinatie_video_raw_cam2.avi"


def _trial(shared_data: Path, to: Path, trial: str = TRIAL) -> Path:
    src = shared_data / "keypoints" / "mediapipe_flesh"
    for suffix in ("_body.csv", "_body_world.csv"):
        shutil.copy(src / f"{trial}{suffix}", to / f"{trial}{suffix}")
    return to / f"{trial}_body.csv"


def _textgrid(path: Path, words: list[tuple[float, float, str]], end: float) -> None:
    rows, at = [], 0.0
    for a, b, w in words:  # contiguous intervals, silences between the words
        if a > at:
            rows.append((at, a, ""))
        rows.append((a, b, w))
        at = b
    rows.append((at, end, ""))
    head = (
        'File type = "ooTextFile"\nObject class = "TextGrid"\n\n'
        f"xmin = 0\nxmax = {end}\ntiers? <exists>\nsize = 1\nitem []:\n    item [1]:\n"
        '        class = "IntervalTier"\n        name = "words"\n        xmin = 0\n'
        f"        xmax = {end}\n        intervals: size = {len(rows)}\n"
    )
    body = "".join(
        f"        intervals [{i}]:\n            xmin = {a}\n            xmax = {b}\n"
        f'            text = "{t}"\n'
        for i, (a, b, t) in enumerate(rows, start=1)
    )
    path.write_text(head + body)


def _convert(inputs: list[Path], out: Path, **kw: object) -> None:
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", GestureDataWarning)
        convert(inputs, out, ConvertOptions(**kw))  # type: ignore[arg-type]


def test_an_envelope_sidecar_becomes_a_frame_column_and_a_manifest_entry(
    demo_recordings: Path, tmp_path: Path
) -> None:
    rec = demo_recordings / "speaker_c_openpose"
    side = demo_recordings / "speaker_c_openpose.envelope.csv"
    _convert([rec], tmp_path / "ds", fps=30.0)
    ds = read_dataset(tmp_path / "ds")
    src = ds.manifest["sources"][0]["speech"]
    assert src["kind"] == "envelope" and Path(src["path"]) == side.resolve()
    assert src["sha256"] == hashlib.sha256(side.read_bytes()).hexdigest()
    got = ds.speech(ds.recording_names()[0])
    assert got is not None
    env, onset = got
    t = ds.trajectory(ds.recording_names()[0]).times
    table = np.loadtxt(side, delimiter=",", skiprows=1)
    want = np.interp(t, table[:, 0], table[:, 1], left=np.nan, right=np.nan)
    np.testing.assert_allclose(env, want, atol=1e-6)
    assert not onset.any()  # an envelope has no words


def test_word_onsets_land_on_their_frames_and_lengths_that_differ_are_warned(
    shared_data: Path, tmp_path: Path
) -> None:
    body = _trial(shared_data, tmp_path)
    words = [(0.40, 0.9, "kijk"), (1.05, 1.5, "hier"), (2.2, 2.9, "lopen")]
    _textgrid(tmp_path / f"{TRIAL}.TextGrid", words, end=9.0)  # the motion lasts 5.7 s
    said = [w["message"] for w in convert([body], tmp_path / "ds").warnings]
    assert any(
        TRIAL in m and re.search(r"lasts 9\.00 s and the motion \d+\.\d+ s", m) for m in said
    )
    ds = read_dataset(tmp_path / "ds")
    name = ds.recording_names()[0]
    env, onset = ds.speech(name)  # type: ignore[misc]
    t = ds.trajectory(name).times
    want = np.zeros(t.size, dtype=bool)
    for start, _, _ in words:  # brute force: the frame whose time is nearest each start
        d = np.abs(t - start)
        if d.min() <= 0.5 / ds.rate_hz:
            want[int(np.argmin(d))] = True
    np.testing.assert_array_equal(onset, want)
    assert want.sum() >= 2 and np.isnan(env).all()
    assert ds.manifest["sources"][0]["speech"]["words"] == [[a, b, w] for a, b, w in words]


def test_an_unreadable_wav_is_named_and_the_motion_still_converts(
    shared_data: Path, tmp_path: Path
) -> None:
    body = _trial(shared_data, tmp_path)
    (tmp_path / f"{TRIAL}.wav").write_bytes(b"RIFF\x00\x00\x00\x00WAVEnot audio")
    said = [w["message"] for w in convert([body], tmp_path / "ds").warnings]
    assert any(f"{TRIAL}.wav" in m and "converts without speech" in m for m in said), said
    ds = read_dataset(tmp_path / "ds")
    assert ds.units.n_units > 0 and "speech" not in ds.manifest["sources"][0]
    assert ds.speech(ds.recording_names()[0]) is None
    assert dataset_synchrony(ds) == {"status": "no speech"}


def _strokes(apex_s: np.ndarray, rate: float, duration: float) -> JointTrajectory:
    """A Pepper trajectory whose right arm makes down-up strokes turning at ``apex_s``."""
    from tests.dataset._factories import JOINTS

    t = np.arange(int(duration * rate)) / rate
    q = np.zeros((t.size, len(JOINTS)))
    q[:, JOINTS.index("RShoulderPitch")] = 1.0
    q[:, JOINTS.index("LShoulderPitch")] = 1.4
    for a in apex_s:  # a raised-cosine bump 0.8 s wide: the hand stops at its top (the apex)
        w = np.clip((t - a) / 0.8 + 0.5, 0.0, 1.0)
        q[:, JOINTS.index("RShoulderPitch")] -= 0.6 * np.sin(np.pi * w) ** 2
    return JointTrajectory(
        t, q, JOINTS, "pepper", segments=np.zeros(t.size, np.int32), provenance=Provenance()
    )


def test_synchrony_is_high_for_speech_on_the_strokes_and_low_a_quarter_period_away(
    tmp_path: Path,
) -> None:
    rate, duration, period = 30.0, 60.0, 2.0
    apex = np.arange(1.5, duration - 1.5, period)
    traj = _strokes(apex, rate, duration)

    def envelope(onsets: np.ndarray) -> SpeechTrack:
        t = np.arange(0, duration, 0.01)
        env = np.zeros_like(t)
        for o in onsets:
            d = t - o
            env = np.maximum(env, np.where(d >= 0, np.exp(-np.maximum(d, 0) / 0.12), 0.0))
        return SpeechTrack("x.envelope.csv", "envelope", t, env, (), duration)

    scores = {}
    for label, onsets in (("on", apex), ("off", apex + period / 4)):
        speech = envelope(onsets)
        rec = DatasetRecording(
            "talk", "s", traj, None, {"speech": {"kind": "envelope"}}, speech=speech
        )
        write_dataset(tmp_path / label, [rec])
        scores[label] = dataset_synchrony(read_dataset(tmp_path / label))
    on, off = scores["on"], scores["off"]
    assert on["status"] == "ok" and on["recordings"] == 1
    # kinematic beats: every apex and the rest between two strokes (a speed minimum too, half a
    # period later): an onset on each apex aligns half of them exactly (exp(0) = 1), onsets a
    # quarter period (0.5 s = 5 sigma) away align none
    assert on["motion_beats"] == 2 * apex.size - 1
    assert on["beat_alignment"] == pytest.approx(apex.size / on["motion_beats"], abs=0.02)
    assert off["beat_alignment"] < 0.01
    assert off["beat_alignment"] < on["control_beat_alignment"] < on["beat_alignment"]


def test_systems_without_speech_timing_say_no_speech(demo_recordings: Path, tmp_path: Path) -> None:
    _convert([demo_recordings / "speaker_d_openpose"], tmp_path / "ds", fps=30.0)
    human = read_dataset(tmp_path / "ds")
    systems: dict[str, dict[str, object]] = {"human": {}, "gmm": {}, "robot": {}}
    add_synchrony(systems, human, seed=3)
    assert systems["gmm"]["synchrony"] == {"status": "no speech"}
    assert systems["robot"]["synchrony"] == {"status": "no speech"}
    sync = systems["human"]["synchrony"]
    assert isinstance(sync, dict) and sync["status"] == "ok" and sync["seed"] == 3
    # the demo's speech falls on its beats: the real alignment beats the shifted control
    assert sync["beat_alignment"] > sync["control_beat_alignment"]


def test_speech_given_on_the_command_line_as_a_file_or_a_folder(
    shared_data: Path, tmp_path: Path
) -> None:
    from click.testing import CliRunner

    from gesturedata.cli import _group

    body = _trial(shared_data, tmp_path)
    elsewhere = tmp_path / "audio"
    elsewhere.mkdir()
    side = elsewhere / f"{TRIAL}.envelope.csv"
    side.write_text(
        "time,value\n" + "".join(f"{t / 100:.2f},{t % 7 / 7:.3f}\n" for t in range(500))
    )
    for given in (side, elsewhere):
        out = tmp_path / f"ds_{given.name}"
        res = CliRunner().invoke(
            _group, ["convert", str(body), "-o", str(out), "--speech", str(given), "-q"]
        )
        assert res.exit_code == 0, res.output
        src = read_dataset(out).manifest["sources"][0]["speech"]
        assert Path(src["path"]) == side.resolve() and src["kind"] == "envelope"
    # one file for two recordings, or a path that is not there: a DatasetError, nothing written
    two = [
        str(body),
        str(_trial(shared_data, tmp_path, TRIAL.replace("24_p0_lopen", "21_p0_koud"))),
    ]
    res = CliRunner().invoke(
        _group, ["convert", *two, "-o", str(tmp_path / "x"), "--speech", str(side)]
    )
    # (the console entry point prints a GestureDataError as one line; _group raises it)
    assert isinstance(res.exception, DatasetError) and "is one file for 2 recordings" in str(
        res.exception
    )
    res = CliRunner().invoke(
        _group,
        ["convert", str(body), "-o", str(tmp_path / "y"), "--speech", str(tmp_path / "nope.wav")],
    )
    assert isinstance(res.exception, DatasetError) and "does not exist" in str(res.exception)
    assert not (tmp_path / "x").exists() and not (tmp_path / "y").exists()
