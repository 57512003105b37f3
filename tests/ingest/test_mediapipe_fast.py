"""The MediaPipe CSV fast path (pyarrow) against numpy's loadtxt, bit for bit."""

from __future__ import annotations

import io
from pathlib import Path

import numpy as np
import pytest
from conftest import SHARED_DATA

from gesturedata.ingest import _arrow_text, _mediapipe
from gesturedata.ingest._mediapipe import _BODY_FIELDS, _read_numeric_csv

_FLESH = SHARED_DATA / "keypoints" / "mediapipe_flesh"


def _same_bits(a: np.ndarray, b: np.ndarray) -> bool:
    return a.shape == b.shape and bool((a.view(np.int64) == b.view(np.int64)).all())


def _loadtxt(raw: bytes) -> np.ndarray:
    return np.loadtxt(io.BytesIO(raw), delimiter=",", skiprows=1, ndmin=2, dtype=np.float64)


@pytest.mark.parametrize("name", sorted(p.name for p in _FLESH.glob("*_body*.csv")))
def test_fast_path_equals_loadtxt_on_every_shared_body_file(
    shared_data: Path, name: str, monkeypatch: pytest.MonkeyPatch
) -> None:
    path = shared_data / "keypoints" / "mediapipe_flesh" / name
    raw = path.read_bytes()
    start = raw.index(b"\n") + 1
    fast = _arrow_text.read_regular(raw, start, _BODY_FIELDS, raw.count(b"\n"), delimiter=",")
    assert fast is not None
    assert _same_bits(np.ascontiguousarray(fast), _loadtxt(raw))
    monkeypatch.setattr(_mediapipe, "_FAST_MIN_BYTES", 0)  # the reader takes the fast path
    got = _read_numeric_csv(path, _BODY_FIELDS)
    assert got is not None and got.flags.c_contiguous and _same_bits(got, _loadtxt(raw))


def _csv(rng: np.random.Generator, n_rows: int, n: int, newline: str) -> bytes:
    spell = [
        lambda v: f"{v:.4f}", lambda v: repr(v), lambda v: f"{v:.17g}", lambda v: f"{v:e}",
        lambda v: f"{v:+.3f}", lambda v: f"{v:.25f}", lambda v: str(int(v)),
    ]  # fmt: skip
    vals = rng.normal(0, 1, (n_rows, n)) * 10.0 ** rng.integers(-8, 8, (n_rows, n))
    rows = [",".join(spell[int(rng.integers(len(spell)))](float(v)) for v in row) for row in vals]
    return ("time" + ",x" * (n - 1) + newline + newline.join(rows) + newline).encode()


@pytest.mark.parametrize("newline", ["\n", "\r\n"])
def test_random_spellings_read_bit_identically(newline: str) -> None:
    raw = _csv(np.random.default_rng(16), 400, 7, newline)
    fast = _arrow_text.read_regular(raw, raw.index(b"\n") + 1, 7, 401, delimiter=",")
    assert fast is not None and _same_bits(np.ascontiguousarray(fast), _loadtxt(raw))


@pytest.mark.parametrize(
    "body",
    [
        "1,2,3\n4,,6\n",  # an empty field
        "1,2,3\n4,5\n",  # a short row
        "1,2,3\n4,5,x\n",  # a non-number
        "1,2,3\n4,nan,6\n",  # a non-finite value (loadtxt's to judge)
        "1, 2,3\n4,5,6 \n",  # spaces around values (both readers take them)
        "1,2,3\n4,5,6,\n",  # a trailing comma on one line
        "1,2,3\n\n4,5,6\n",  # a blank line (both readers skip it)
    ],
)
def test_irregular_files_fall_back_or_read_the_same(
    body: str, tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    raw = ("time,a,b\n" + body).encode()
    fast = _arrow_text.read_regular(raw, 9, 3, 3, delimiter=",")
    try:
        want: np.ndarray | None = _loadtxt(raw)
    except ValueError:
        want = None
    if want is None or not np.isfinite(want).all():
        assert fast is None
    else:
        assert fast is not None and _same_bits(np.ascontiguousarray(fast), want)
    path = tmp_path / "t_body.csv"
    path.write_bytes(raw)
    monkeypatch.setattr(_mediapipe, "_FAST_MIN_BYTES", 0)  # the reader tries the fast path
    got = _read_numeric_csv(path, 3)
    if want is None or want.shape[1] != 3:
        assert got is None
    else:
        assert got is not None and _same_bits(got, want)
