"""Inputs that cannot be reached are failures said as such, never "not a recording" (issue 33):
a folder holding a symlink loop under a recording's name, and a symlink loop given itself."""

from __future__ import annotations

import os
from pathlib import Path

import pytest

from gesturedata.dataset.conversion import convert
from gesturedata.errors import DatasetError


@pytest.mark.skipif(not hasattr(os, "symlink"), reason="no symbolic links on this platform")
@pytest.mark.parametrize("inside", [True, False], ids=["in-a-folder", "given"])
def test_a_symlink_loop_is_reported_as_one(tmp_path: Path, inside: bool) -> None:
    folder = tmp_path / "in"
    folder.mkdir()
    loop = folder / "x.mcap"
    os.symlink(loop.name, loop)  # x.mcap -> x.mcap
    with pytest.raises(DatasetError) as info:
        convert([folder if inside else loop], tmp_path / "ds")
    message = str(info.value)
    assert "symlink loop" in message and "x.mcap" in message
    assert "not a recording" not in message and "does not exist" not in message
    assert not (tmp_path / "ds").exists()
