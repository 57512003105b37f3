"""Empty cells of a real MediaPipe export are missing points, never a refused file.

Oracle: the same shared trial read unmodified; the copy has about 5 % of its hand cells and a few
body cells emptied (where a tracker loses a point, exports leave the cell empty).
"""

from __future__ import annotations

import shutil
import warnings
from pathlib import Path

import numpy as np
import pytest

from gesturedata.errors import GestureDataWarning, IngestError
from gesturedata.ingest import read_mediapipe

TRIAL = "0_1_trial_24_p0_lopen_combinatie_video_raw_cam2.avi"


def _blank(path: Path, rng: np.random.Generator, fraction: float) -> set[tuple[int, int]]:
    """Empty ``fraction`` of the landmark cells of a CSV in place; the (row, column) emptied."""
    lines = path.read_text().splitlines()
    out, emptied = [lines[0]], set()
    for i, line in enumerate(lines[1:]):
        cells = line.split(",")
        for j in range(1, len(cells)):
            if rng.uniform() < fraction:
                cells[j] = ""
                emptied.add((i, j))
        out.append(",".join(cells))
    path.write_text("\n".join(out) + "\n")
    return emptied


@pytest.fixture
def trial_copy(shared_data: Path, tmp_path: Path) -> Path:
    src = shared_data / "keypoints" / "mediapipe_flesh"
    for suffix in ("_body.csv", "_hands.csv"):
        shutil.copy(src / f"{TRIAL}{suffix}", tmp_path / f"{TRIAL}{suffix}")
    return tmp_path / TRIAL


def test_empty_cells_are_missing_points_and_counted(shared_data: Path, trial_copy: Path) -> None:
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", GestureDataWarning)
        want = read_mediapipe(trial_copy, world=False).people
    rng = np.random.default_rng(0)
    hand_cells = _blank(Path(f"{trial_copy}_hands.csv"), rng, 0.05)
    body_cells = _blank(Path(f"{trial_copy}_body.csv"), rng, 0.002)
    with pytest.warns(GestureDataWarning, match="empty or NaN values") as caught:
        got = read_mediapipe(trial_copy, world=False).people
    text = " ".join(str(w.message) for w in caught)
    assert f"{len(body_cells)} empty or NaN values in {TRIAL}_body.csv" in text
    # hand rows of this trial hold one or two hands: every emptied cell of a hand row is counted
    assert f"{len(hand_cells)} empty or NaN values in {TRIAL}_hands.csv" in text
    assert got is not None and want is not None
    assert got.points.shape == want.points.shape
    # a body point with an emptied x, y or visibility is missing; every other point is unchanged
    gone = np.zeros(want.confidence.shape[::2], dtype=bool)  # (T, 75)
    for i, j in body_cells:
        landmark, field = divmod(j - 1, 4)
        if field != 2:  # z is not read for image landmarks
            gone[i, landmark] = True
    body_conf = got.confidence[:, 0, :33]
    assert (body_conf[gone[:, :33]] == 0).all()
    assert np.isnan(got.points[:, 0, :33][gone[:, :33]]).all()
    keep = ~gone[:, :33]
    np.testing.assert_array_equal(body_conf[keep], want.confidence[:, 0, :33][keep])
    np.testing.assert_array_equal(got.points[:, 0, :33][keep], want.points[:, 0, :33][keep])
    # hands: fewer points than before, none invented
    hands_got, hands_want = got.confidence[:, 0, 33:] > 0, want.confidence[:, 0, 33:] > 0
    assert not (hands_got & ~hands_want).any()
    assert hands_got.sum() < hands_want.sum()


def test_text_in_a_cell_is_named(trial_copy: Path) -> None:
    body = Path(f"{trial_copy}_body.csv")
    lines = body.read_text().splitlines()
    cells = lines[3].split(",")
    cells[5] = "oops"
    lines[3] = ",".join(cells)
    body.write_text("\n".join(lines) + "\n")
    with pytest.raises(IngestError, match=r"row 4, column 6: a body value 'oops' is not a number"):
        read_mediapipe(trial_copy, world=False)


def test_an_unreadable_hands_file_leaves_the_body(trial_copy: Path) -> None:
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", GestureDataWarning)
        want = read_mediapipe(trial_copy, world=False).people
    Path(f"{trial_copy}_hands.csv").write_bytes(b"\x00\xffnot a csv export\n")
    with pytest.warns(GestureDataWarning, match="the hands file cannot be read") as caught:
        got = read_mediapipe(trial_copy, world=False).people
    assert "cannot read MediaPipe CSV" in str(caught[0].message)
    assert got is not None and want is not None
    np.testing.assert_array_equal(got.points[:, 0, :33], want.points[:, 0, :33])
    assert (got.confidence[:, 0, 33:] == 0).all()
