"""Without Ray installed, ``--executor ray`` is a clear error naming the extra (Ray's absence
simulated in a fresh interpreter: ``sys.modules['ray'] = None`` makes ``import ray`` fail as it
does where the package is missing)."""

from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]


def test_executor_ray_without_ray_names_the_extra(tmp_path):
    rec = tmp_path / "x.qianim"
    rec.write_text("<x/>")
    code = (
        "import sys; sys.modules['ray'] = None\n"
        "from gesturedata.cli import main\n"
        f"main(['convert', {str(rec)!r}, '-o', {str(tmp_path / 'ds')!r}, '--executor', 'ray'])\n"
    )
    env = {**os.environ, "PYTHONPATH": str(ROOT)}
    res = subprocess.run(
        [sys.executable, "-c", code], env=env, capture_output=True, text=True, timeout=120
    )
    assert res.returncode == 1
    assert "pip install 'gesturedata[ray]'" in res.stderr and "--executor local" in res.stderr
    assert "Traceback" not in res.stderr
    assert not (tmp_path / "ds").exists()
