"""Speech sidecars: WAV (the WAVE_FORMAT_EXTENSIBLE header Python's wave rejects included),
envelope CSV and TextGrid read as timing; found by name next to a recording; bad input named."""

from __future__ import annotations

import struct
import warnings
import wave
from pathlib import Path

import numpy as np
import pytest
from scipy.io import wavfile

from gesturedata.errors import GestureDataWarning, IngestError
from gesturedata.ingest import find_speech, read_speech
from gesturedata.ingest._speech import ENVELOPE_HZ, check_alignment

SR = 16000


def _burst_signal(seconds: float = 2.0) -> np.ndarray:
    """A 220 Hz tone on for 0.5-0.8 s and 1.4-1.5 s, silent elsewhere (float, |x| <= 0.5)."""
    t = np.arange(int(seconds * SR)) / SR
    on = ((t >= 0.5) & (t < 0.8)) | ((t >= 1.4) & (t < 1.5))
    return 0.5 * np.sin(2 * np.pi * 220 * t) * on


def _extensible(path: Path, x16: np.ndarray) -> Path:
    """A mono 16-bit PCM WAV written with a WAVE_FORMAT_EXTENSIBLE fmt chunk, by hand."""
    data = x16.astype("<i2").tobytes()
    sub = bytes.fromhex("0100000000001000800000aa00389b71")  # KSDATAFORMAT_SUBTYPE_PCM
    fmt = struct.pack("<HHIIHH", 0xFFFE, 1, SR, SR * 2, 2, 16) + struct.pack("<HHI", 22, 16, 4)
    body = b"WAVE" + b"fmt " + struct.pack("<I", len(fmt) + len(sub)) + fmt + sub
    body += b"data" + struct.pack("<I", len(data)) + data
    path.write_bytes(b"RIFF" + struct.pack("<I", len(body)) + body)
    return path


def _direct_rms(x: np.ndarray, t_s: float) -> float:
    """RMS of 25 ms centred on ``t_s``, computed directly (the test's own)."""
    c = round(t_s * SR)
    w = x[max(0, c - 200) : c + 201]
    return float(np.sqrt(np.mean(w * w)))


def test_extensible_wav_is_read_where_python_wave_is_not(tmp_path: Path) -> None:
    x = _burst_signal()
    p = _extensible(tmp_path / "talk.wav", np.round(x * 32767).astype(np.int16))
    with pytest.raises(wave.Error), wave.open(str(p)):
        pass
    track = read_speech(p)
    assert track.kind == "wav" and track.duration_s == pytest.approx(2.0)
    np.testing.assert_allclose(np.diff(track.times), 1 / ENVELOPE_HZ)
    # the envelope follows the bursts: peak 1 inside, ~0 in silence, the direct RMS ratio between
    peak = max(_direct_rms(x, s) for s in np.arange(0.52, 0.78, 0.01))
    for s in (0.6, 1.45, 0.2, 1.1):
        got = float(track.envelope_at([s])[0])
        assert got == pytest.approx(_direct_rms(x, s) / peak, abs=0.02), s
    assert np.isnan(track.envelope_at([-1.0, 5.0])).all()


@pytest.mark.parametrize("dtype", ["uint8", "int32", "float32"])
def test_other_sample_formats_and_stereo(tmp_path: Path, dtype: str) -> None:
    x = _burst_signal()
    if dtype == "uint8":
        data = np.round(x * 127 + 128).astype(np.uint8)
    elif dtype == "int32":
        data = np.round(x * 2**31 * 0.99).astype(np.int32)
    else:
        data = x.astype(np.float32)
    stereo = np.stack([data, data], axis=1)
    wavfile.write(tmp_path / "a.wav", SR, stereo)
    env = read_speech(tmp_path / "a.wav").envelope_at([0.6, 0.2])
    assert env[0] > 0.9 and env[1] < 0.02


def test_envelope_csv_and_its_errors(tmp_path: Path) -> None:
    p = tmp_path / "talk.envelope.csv"
    p.write_text("time,value\n10.0,0\n10.5,2\n11.0,0\n")
    track = read_speech(p)
    assert track.kind == "envelope" and track.duration_s == pytest.approx(1.0)
    assert track.envelope_at([0.25])[0] == pytest.approx(1.0)  # aligned by start: 10 s -> 0
    for body, pattern in (
        ("0,1\n0.5,x\n", r"line 2: '0.5,x' is not 'time,value'"),
        ("0,1\n0.5,-1\n", r"line 2: .* the value >= 0"),
        ("0,1\n0,2\n", r"line 2: time 0 s does not come after 0 s"),
        ("0,1\n", r"at least two rows"),
    ):
        p.write_text(body)
        with pytest.raises(IngestError, match=pattern) as err:
            read_speech(p)
        assert str(p) in str(err.value)


def test_textgrid_words(tmp_path: Path) -> None:
    p = tmp_path / "talk.TextGrid"
    head = (
        'File type = "ooTextFile"\nObject class = "TextGrid"\n\nxmin = 0\nxmax = 2\n'
        "tiers? <exists>\nsize = 1\nitem []:\n    item [1]:\n"
        '        class = "IntervalTier"\n        name = "words"\n        xmin = 0\n'
        "        xmax = 2\n        intervals: size = 3\n"
    )
    rows = [(0, 0.5, ""), (0.5, 1.2, "hello"), (1.2, 2, "there")]
    body = "".join(
        f"        intervals [{i}]:\n            xmin = {a}\n            xmax = {b}\n"
        f'            text = "{t}"\n'
        for i, (a, b, t) in enumerate(rows, start=1)
    )
    p.write_text(head + body)
    track = read_speech(p)
    assert track.kind == "textgrid" and track.duration_s == 2.0
    assert [w[2] for w in track.words] == ["hello", "there"]
    np.testing.assert_allclose(track.onsets_s(), [0.5, 1.2])
    assert np.isnan(track.envelope_at([1.0])).all()


def test_found_by_name_and_bad_input(tmp_path: Path) -> None:
    rec = tmp_path / "talk.mcap"
    rec.write_bytes(b"")
    assert find_speech(rec) is None
    wavfile.write(tmp_path / "talk.wav", SR, np.zeros(SR, np.int16))
    assert find_speech(rec) == tmp_path / "talk.wav"
    (tmp_path / "trial_p0_body_world.csv").write_text("")
    (tmp_path / "trial_p0.envelope.csv").write_text("0,0\n1,1\n")
    assert find_speech(tmp_path / "trial_p0_body_world.csv") == tmp_path / "trial_p0.envelope.csv"
    bad = tmp_path / "broken.wav"
    bad.write_bytes(b"RIFF\x10\x00\x00\x00WAVEjunk")
    with pytest.raises(IngestError, match=r"broken\.wav: not a readable WAV file"):
        read_speech(bad)
    with pytest.raises(IngestError, match="not a speech file"):
        read_speech(rec)


def test_a_length_mismatch_is_warned_with_both_durations(tmp_path: Path) -> None:
    wavfile.write(tmp_path / "s.wav", SR, np.zeros(3 * SR, np.int16))
    track = read_speech(tmp_path / "s.wav")
    with pytest.warns(GestureDataWarning, match=r"lasts 3\.00 s and the motion 60\.00 s"):
        check_alignment(track, 60.0, "talk.mcap")
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        check_alignment(track, 3.2, "talk.mcap")
