"""ReadOptions: every reader option the private reader takes, passed on by name."""

from __future__ import annotations

import dataclasses
import inspect

from gesturedata.ingest import ReadOptions, read
from gesturedata.ingest._read import read as private_read


def test_read_options_cover_the_readers_keywords() -> None:
    own = {"path", "topic", "fps", "salvage"}
    wanted = [n for n in inspect.signature(private_read).parameters if n not in own]
    assert list(ReadOptions().as_kwargs()) == wanted
    assert [f.name for f in dataclasses.fields(ReadOptions)] == wanted
    # the defaults are the reader's
    defaults = {n: inspect.signature(private_read).parameters[n].default for n in wanted}
    assert ReadOptions().as_kwargs() == defaults
    assert len(inspect.signature(read).parameters) <= 8
