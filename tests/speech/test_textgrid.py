"""TextGrids through praatio: text formats in UTF-8 and UTF-16, validation, clear refusals."""

from __future__ import annotations

from pathlib import Path

import pytest

from gesturedata.speech.text import SpeechError
from gesturedata.speech.timing import read_textgrid

SHORT = """File type = "ooTextFile"
Object class = "TextGrid"

0
{xmax}
<exists>
1
"IntervalTier"
"words"
0
{xmax}
{n}
{items}
"""


def _short(items: list[tuple[float, float, str]], xmax: float) -> str:
    body = "\n".join(f'{a}\n{b}\n"{lab}"' for a, b, lab in items)
    return SHORT.format(xmax=xmax, n=len(items), items=body)


def test_utf16_and_quotes_read_as_written(tmp_path: Path) -> None:
    items = [(0.0, 0.4, ""), (0.4, 0.9, 'say ""hi""'), (0.9, 1.2, "café")]
    path = tmp_path / "a.TextGrid"
    path.write_text(_short(items, 1.2), encoding="utf-16")
    tiers = read_textgrid(path)
    assert tiers == {"words": [(0.0, 0.4, ""), (0.4, 0.9, 'say "hi"'), (0.9, 1.2, "café")]}


@pytest.mark.parametrize(
    ("items", "xmax"),
    [
        ([(0.0, 0.5, "a"), (0.4, 0.9, "b")], 0.9),  # overlapping intervals
        ([(0.0, 0.5, "a"), (0.5, 1.5, "b")], 1.0),  # an interval past the grid's end
        ([(0.6, 0.5, "a")], 1.0),  # ends before it starts
    ],
)
def test_invalid_grids_are_refused_naming_the_file(
    tmp_path: Path, items: list[tuple[float, float, str]], xmax: float
) -> None:
    path = tmp_path / "bad.TextGrid"
    path.write_text(_short(items, xmax), encoding="utf-8")
    with pytest.raises(SpeechError, match="invalid TextGrid") as err:
        read_textgrid(path)
    assert err.value.path == str(path)


def test_binary_and_truncated_grids_say_what_to_do(tmp_path: Path) -> None:
    binary = tmp_path / "b.TextGrid"
    binary.write_bytes(b"ooBinaryFile\x08TextGrid\x00\x00")
    with pytest.raises(SpeechError, match="binary Praat TextGrid; save it from Praat as a text"):
        read_textgrid(binary)
    cut = tmp_path / "c.TextGrid"
    cut.write_text(_short([(0.0, 0.5, "a"), (0.5, 1.0, "b")], 1.0)[:-12], encoding="utf-8")
    with pytest.raises(SpeechError, match="export it again from Praat"):
        read_textgrid(cut)
