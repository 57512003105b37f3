"""Replays the hostile inputs kept in ``tests/ingest/regressions`` (each once a traceback, a
memory blow-up or a hang): every one is now a clean IngestError, read under a 2 GB memory cap.

Files: an MCAP message logged at 2^64 - 1 ns; a JSON keypoint message nested 100,000 deep; an
MCAP whose Statistics claim 2^40 messages; zstd and lz4 chunk bombs (a header claiming 1,000
bytes, 64 / 16 MiB of zeros inside); a .qianim key at frame 1e10; XML with entity expansion and
an external entity; an OpenPose frame nested 5,000 deep. FIFOs (alone and inside a rosbag2
folder) are made at test time.
"""

from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

import pytest

from gesturedata.errors import IngestError
from gesturedata.ingest import inspect, read

HERE = Path(__file__).resolve().parent / "regressions"
FILES = sorted(p for p in HERE.iterdir() if "statistics" not in p.name) if HERE.exists() else []


def _replay(path: Path) -> None:
    from gesturedata.ingest.animations import read_animation

    if path.suffix in (".qianim", ".xar"):
        read_animation(path)
    elif path.is_dir():
        read(path, fps=30.0)
    else:
        inspect(path)
        read(path, topic="/kp")


@pytest.mark.parametrize("path", FILES, ids=lambda p: p.name)
def test_regression_input_is_an_ingest_error(path: Path) -> None:
    """In a child process capped at 2 GB of address space: exit 0 only if IngestError."""
    code = (
        "import resource, sys\n"
        "from pathlib import Path\n"
        "sys.path.insert(0, sys.argv[2])\n"
        "import gesturedata.ingest, gesturedata.ingest.animations\n"
        "resource.setrlimit(resource.RLIMIT_AS, (2 << 30, 2 << 30))\n"
        "from test_regressions import _replay\n"
        "from gesturedata.errors import IngestError\n"
        "try:\n"
        "    _replay(Path(sys.argv[1]))\n"
        "except IngestError as err:\n"
        "    print('INGESTERROR', err)\n"
        "    sys.exit(0)\n"
        "sys.exit(3)\n"
    )
    env = dict(os.environ, OPENBLAS_NUM_THREADS="1")
    res = subprocess.run(
        [sys.executable, "-c", code, str(path), str(Path(__file__).parent)],
        capture_output=True,
        text=True,
        timeout=120,
        env=env,
    )
    assert res.returncode == 0, res.stdout + res.stderr[-2000:]
    assert str(path) in res.stdout


def test_fifo_is_refused_before_opening(tmp_path: Path) -> None:
    fifo = tmp_path / "live.mcap"
    os.mkfifo(fifo)
    with pytest.raises(IngestError, match="FIFO"):
        inspect(fifo)
    with pytest.raises(IngestError, match="FIFO"):
        read(fifo)


def test_fifo_inside_a_rosbag2_folder_is_refused(tmp_path: Path) -> None:
    folder = tmp_path / "bag"
    folder.mkdir()
    (folder / "metadata.yaml").write_text("rosbag2_bagfile_information: {}\n")
    os.mkfifo(folder / "bag_0.db3")
    with pytest.raises(IngestError, match=r"bag_0\.db3 is a FIFO"):
        inspect(folder)


def test_statistics_claiming_2p40_messages_are_not_trusted() -> None:
    """The Statistics record says 2^40 messages in 3 KB: the chunks are scanned instead, and
    nothing is allocated for the claim."""
    path = HERE / "mcap_statistics_2p40.mcap"
    res = inspect(path)
    assert [(t.name, t.count) for t in res.topics] == [("/kp", 3)]
    assert res.counts_from == "scan"
    seq = read(path, topic="/kp").people
    assert seq is not None and seq.points.shape == (3, 1, 25, 2)
