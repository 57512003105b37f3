"""BVH inputs that must fail clearly: a FIFO named like a BVH file in a folder, and a ``Frame Time``
outside the accepted range (issue 33)."""

from __future__ import annotations

import os
import warnings
from pathlib import Path

import pytest
from click.testing import CliRunner

from gesturedata.cli import _group
from gesturedata.errors import IngestError
from gesturedata.ingest import read
from gesturedata.ingest._bvh_parse import FRAME_TIME_RANGE_S

_TINY = """HIERARCHY
ROOT Hips
{
  OFFSET 0 0 0
  CHANNELS 6 Xposition Yposition Zposition Zrotation Xrotation Yrotation
  End Site
  {
    OFFSET 0 1 0
  }
}
MOTION
Frames: 2
Frame Time: FT
0 0 0 0 0 0
0 0 0 0 0 0
"""


@pytest.mark.skipif(not hasattr(os, "mkfifo"), reason="no FIFOs on this platform")
def test_a_fifo_in_a_bvh_folder_fails_and_is_named(tmp_path: Path, shared_data: Path) -> None:
    src = shared_data / "bvh" / "test_mocapbank.bvh"
    if not src.is_file():
        pytest.skip(f"no BVH file at {src}")
    folder = tmp_path / "in"
    folder.mkdir()
    (folder / "a.bvh").write_bytes(src.read_bytes())
    os.mkfifo(folder / "b.bvh")
    res = CliRunner().invoke(_group, ["convert", str(folder), "-o", str(tmp_path / "ds")])
    assert res.exit_code == 1, res.output
    assert "b.bvh" in res.output and "FIFO" in res.output
    assert "Traceback" not in res.output


@pytest.mark.parametrize("ft", ["1e300", "1e-300", "0", "-0.01", "inf", "nan", "20"])
def test_frame_time_outside_the_range_is_refused(tmp_path: Path, ft: str) -> None:
    path = tmp_path / "t.bvh"
    path.write_text(_TINY.replace("FT", ft))
    with warnings.catch_warnings():
        warnings.simplefilter("error")  # no numpy RuntimeWarning on the way
        with pytest.raises(
            IngestError, match=r"line 13: 'Frame Time: .*' must be .* from 0\.0001 to 10"
        ):
            read(path)


@pytest.mark.parametrize("ft", [FRAME_TIME_RANGE_S[0], 1 / 120, FRAME_TIME_RANGE_S[1]])
def test_frame_times_inside_the_range_parse(tmp_path: Path, ft: float) -> None:
    from gesturedata.ingest._bvh_parse import parse_bvh

    path = tmp_path / "t.bvh"
    path.write_text(_TINY.replace("FT", repr(ft)))
    assert parse_bvh(path).frame_time == ft
