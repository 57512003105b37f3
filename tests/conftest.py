"""Shared test fixtures.

``shared_data`` is ``../shared/data`` (the real public recordings of MANIFEST.md), read in place; a
test that needs it skips with a clear reason when the folder is absent (a user's fresh clone). In
CI the folder is present and such tests must run: there, a missing folder fails instead of skipping.
"""

from __future__ import annotations

import os
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
SHARED = ROOT.parent / "shared"
SHARED_DATA = SHARED / "data"
"""``../shared/data``; no test names an absolute path (``tests/ingest/conftest.py`` repeats this
rule for modules that list the folder's files at collection time)."""


def _shared_or_skip(sub: str) -> Path:
    path = SHARED / sub
    if not path.exists():
        if os.environ.get("CI"):
            pytest.fail(f"{path} is missing in CI, where ../shared must be present")
        pytest.skip(f"{path} is absent (no ../shared beside this checkout); real-data test skipped")
    return path


@pytest.fixture(scope="session")
def shared_data() -> Path:
    """``../shared/data``: real public recordings (skip when absent outside CI)."""
    return _shared_or_skip(SHARED_DATA.name)


@pytest.fixture(scope="session")
def shared_robots() -> Path:
    """``../shared/robots``: Pepper and NAO URDF files (skip when absent outside CI)."""
    return _shared_or_skip("robots")


@pytest.fixture(scope="session")
def demo_recordings(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """The demo recordings, generated once per test session into a temporary folder."""
    from gesturedata.demo import write_demo

    out = tmp_path_factory.mktemp("demo_recordings")
    write_demo(out)
    return out
