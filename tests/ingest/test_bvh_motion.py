"""The BVH motion-block readers: pyarrow's fast path gives numpy ``loadtxt``'s values bit for bit
(every shared file, random numbers in many spellings), irregular layouts fall back, bad values
keep their line-numbered errors in every layout, and the reader works in a forked worker."""

from __future__ import annotations

import concurrent.futures as cf
import multiprocessing
import re
from pathlib import Path

import numpy as np
import pytest
from conftest import SHARED_DATA

from gesturedata.errors import IngestError
from gesturedata.ingest import _arrow_text, _bvh_motion
from gesturedata.ingest._bvh_motion import _read_any_spacing, _read_regular, read_motion
from gesturedata.ingest._bvh_parse import parse_bvh


def _block(path: Path) -> tuple[bytes, int]:
    """The file's bytes and where its data block starts."""
    raw = path.read_bytes()
    m = re.search(rb"Frame Time[^\n]*\n", raw)
    assert m is not None
    return raw, m.end()


def _same_bits(a: np.ndarray, b: np.ndarray) -> bool:
    return a.shape == b.shape and bool((a.view(np.int64) == b.view(np.int64)).all())


@pytest.mark.parametrize("name", sorted(p.name for p in (SHARED_DATA / "bvh").glob("*.bvh")))
def test_fast_path_equals_loadtxt_on_every_shared_file(shared_data: Path, name: str) -> None:
    path = shared_data / "bvh" / name
    bvh = parse_bvh(path)
    n = bvh.hierarchy.n_channels
    raw, start = _block(path)
    slow = _read_any_spacing(memoryview(raw)[start:], n)
    fast = _read_regular(raw, start, n, bvh.n_frames)
    assert slow is not None
    if name.startswith("odd_blank_lines_tabs"):  # tabs and runs of spaces: the fallback's
        assert fast is None
    else:
        assert fast is not None and _same_bits(fast, slow)
    assert _same_bits(parse_bvh(path).motion, slow)


def _spellings(rng: np.random.Generator, n: int) -> list[str]:
    """n decimal strings in the spellings exporters and hand edits produce."""
    mags = 10.0 ** rng.uniform(-30, 30, n) * rng.choice([-1.0, 1.0], n)
    small = rng.normal(0, 200, n)
    fixed = [
        "0", "-0", "+0", "-0.0", "0.000", ".5", "-.5", "5.", "+5.", "007.25", "1e5", "1E+05",
        "1e-005", "-1.5E-3", "+1.5e+3", "1.e5", "4.9e-324", "2.2250738585072011e-308",
        "1e-320", "1.7976931348623157e308", "9007199254740993", "0.1", "0.30000000000000004",
        "123456789012345678901234567890", "0.000000000000000000000000000012345678901234567",
        "3.14159265358979323846264338327950288419716939937510582097494459",
    ]  # fmt: skip
    out = list(fixed)
    for k in range(n):
        v, s = float(mags[k]), float(small[k])
        out += [
            f"{s:.4f}", f"{s:.6f}", f"{s:+.3f}", repr(s), f"{v:.17g}", f"{v:e}", f"{v:.10E}",
            f"{s:.25f}", f"{v:.3g}", str(int(s)),
        ]  # fmt: skip
    return out


@pytest.mark.parametrize(
    ("newline", "trailing"), [("\n", ""), ("\r\n", ""), ("\n", " "), ("\r\n", " ")]
)
def test_random_spellings_read_bit_identically(newline: str, trailing: str) -> None:
    rng = np.random.default_rng(14)
    toks = _spellings(rng, 400)
    n = 9
    toks = toks[: len(toks) // n * n]
    rows = [" ".join(toks[i : i + n]) + trailing for i in range(0, len(toks), n)]
    text = newline + newline.join(rows[:5]) + newline * 3 + newline.join(rows[5:])  # blank lines
    raw = text.encode()
    fast = _read_regular(raw, 0, n, len(rows))
    slow = _read_any_spacing(memoryview(raw), n)
    assert fast is not None and slow is not None and _same_bits(fast, slow)
    want = np.array([float(t) for t in toks]).reshape(-1, n)
    assert _same_bits(fast, want)  # Python's correctly rounded float() too


@pytest.mark.parametrize(
    "text",
    [
        "1 2 3\n4\t5 6\n",  # a tab
        "1 2 3\n4  5 6\n",  # a run of spaces
        " 1 2 3\n 4 5 6\n",  # leading spaces
        "1 2 3 \n4 5 6\n",  # a trailing space on some lines only
        "1 2 3\n   \n4 5 6\n",  # a line of spaces
        "1 2 3\n4 5 6  \n",  # two trailing spaces
    ],
)
def test_irregular_layouts_fall_back_to_the_same_values(text: str) -> None:
    raw = text.encode()
    assert _read_regular(raw, 0, 3, 2) is None
    got = read_motion(Path("x.bvh"), raw, 0, 1, 3, 2)
    np.testing.assert_array_equal(got, [[1, 2, 3], [4, 5, 6]])


def test_pieces_and_the_row_count(monkeypatch: pytest.MonkeyPatch) -> None:
    """Small pieces (one of only blank lines) give the one-piece values; fewer rows than the
    count are read, more go to the fallback."""
    rng = np.random.default_rng(5)
    rows = [" ".join(f"{v:.5f}" for v in r) for r in rng.normal(0, 50, (300, 6))]
    raw = ("\n".join(rows[:150]) + "\n" * 400 + "\n".join(rows[150:]) + "\n").encode()
    whole = _read_regular(raw, 0, 6, 300)
    monkeypatch.setattr(_arrow_text, "PIECE_BYTES", 97)
    pieces = _read_regular(raw, 0, 6, 300)
    assert whole is not None and pieces is not None and _same_bits(whole, pieces)
    fewer = _read_regular(raw, 0, 6, 400)
    assert fewer is not None and _same_bits(fewer, whole)
    assert _read_regular(raw, 0, 6, 299) is None
    assert read_motion(Path("x.bvh"), raw, 0, 1, 6, 299).shape == (300, 6)


_HEAD = (
    "HIERARCHY\nROOT Hips\n{\n OFFSET 0 0 0\n CHANNELS 6 Xposition Yposition Zposition "
    "Zrotation Xrotation Yrotation\n JOINT Spine\n {\n  OFFSET 0 10 0\n  CHANNELS 3 Zrotation "
    "Xrotation Yrotation\n  End Site\n  {\n   OFFSET 0 5 0\n  }\n }\n}\nMOTION\nFrames: 3\n"
    "Frame Time: 0.01\n"
)  # data from line 19
_ROW = "0 1 2 3 4 5 6 7 8"


@pytest.mark.parametrize(
    ("newline", "trailing"), [("\n", ""), ("\r\n", ""), ("\n", " "), ("\r\n", " ")]
)
@pytest.mark.parametrize(
    ("bad", "pattern"),
    [
        ("0 1 2 3 x 5 6 7 8", r"line 20: motion value 'x' is not a number"),
        ("0 1 2 3 4 5 6 7", r"line 20: a motion row has 8 values"),
        ("0 1 2 3 4 5 6 7 8 9", r"line 20: a motion row has 10 values"),
        ("0 1 nan 3 4 5 6 7 8", r"line 20: motion value 'nan' is not finite"),
        ("0 1 2 inf 4 5 6 7 8", r"line 20: motion value 'inf' is not finite"),
        ("0 1 2 1e400 4 5 6 7 8", r"line 20: motion value '1e400' is not finite"),
        ("0 1 2 3 4 5 6 7 8 x", r"line 20: motion value 'x' is not a number"),
        ("0 1 2 3 4 5 6 7 8 0", r"line 20: a motion row has 10 values"),
        ("0 1 2 3 4 5 6 7 1_0", r"line 20: motion value '1_0' is not a number"),
        ("0 1 2 3 4 5 6 7 0x10", r"line 20: motion value '0x10' is not a number"),
    ],
)
def test_bad_values_keep_their_line_in_every_layout(
    tmp_path: Path,
    monkeypatch: pytest.MonkeyPatch,
    newline: str,
    trailing: str,
    bad: str,
    pattern: str,
) -> None:
    monkeypatch.setattr(_bvh_motion, "_FAST_MIN_BYTES", 0)  # the fast path tried first

    def write(name: str, rows: list[str]) -> Path:
        text = _HEAD.replace("\n", newline) + newline.join(r + trailing for r in rows) + newline
        path = tmp_path / name
        path.write_bytes(text.encode())
        return path

    with pytest.raises(IngestError, match=pattern):
        parse_bvh(write("bad.bvh", [_ROW, bad, _ROW]))
    good = parse_bvh(write("good.bvh", [_ROW] * 3)).motion
    assert good.shape == (3, 9) and good.flags.f_contiguous  # read by the fast path


def _parse_in_child(path: Path) -> np.ndarray:
    return parse_bvh(path).motion


def test_reads_in_a_forked_worker_after_the_parent_did(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    """Arrow's thread pool has run in the parent; a forked child's read must not hang."""
    monkeypatch.setattr(_bvh_motion, "_FAST_MIN_BYTES", 0)
    rng = np.random.default_rng(3)
    rows = "\n".join(" ".join(f"{v:.4f}" for v in r) for r in rng.normal(0, 90, (40_000, 9)))
    path = tmp_path / "big.bvh"  # ~2.6 MB: several blocks, so several threads
    path.write_text(_HEAD.replace("Frames: 3", "Frames: 40000") + rows + "\n")
    want = parse_bvh(path).motion
    assert want.flags.f_contiguous  # pyarrow's result (loadtxt's is C-ordered)
    ctx = multiprocessing.get_context("fork")
    with cf.ProcessPoolExecutor(1, mp_context=ctx) as pool:
        got = pool.submit(_parse_in_child, path).result(timeout=120)
    assert _same_bits(got, want)
