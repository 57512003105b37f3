"""Shared test fixtures.

``shared_data`` is ``../shared/data`` (the real public recordings of MANIFEST.md), read in place; a
test that needs it skips with a clear reason when the folder is absent (a user's fresh clone). In
CI the folder is present and such tests must run: there, a missing folder fails instead of skipping.
"""

from __future__ import annotations

import os
import sys
from collections.abc import Callable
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


_SLOW_WRITE_CLI = """\
import sys
import time

import polars as pl

_write = pl.DataFrame.write_parquet


def _slow_write(self, *args, **kwargs):
    time.sleep(float(sys.argv[1]))
    return _write(self, *args, **kwargs)


pl.DataFrame.write_parquet = _slow_write
from gesturedata.cli import main  # noqa: E402

sys.exit(main(sys.argv[2:]))
"""


@pytest.fixture
def slow_write_cli(tmp_path_factory: pytest.TempPathFactory) -> Callable[[float], list[str]]:
    """``make(delay_s)`` -> the argv prefix of a ``gesturedata`` command whose every parquet
    write first sleeps ``delay_s`` seconds (a test can then kill it while it writes a dataset).

    The delay lives here, in the tests, not in the package: the launcher wraps polars'
    ``DataFrame.write_parquet`` in the child process before running the CLI.
    """
    script = tmp_path_factory.mktemp("slow_write_cli") / "slow_write_cli.py"
    script.write_text(_SLOW_WRITE_CLI, encoding="utf-8")

    def make(delay_s: float) -> list[str]:
        return [sys.executable, str(script), str(delay_s)]

    return make
