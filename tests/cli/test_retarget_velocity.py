"""``gesturedata retarget --velocity plan|rate-limit`` and ``--reach-sweeps``: the choice reaches
the retarget step, and the JSON reports what is played (median / p95 / max per arm)."""

from __future__ import annotations

import json
from pathlib import Path

import pytest
from click.testing import CliRunner

from gesturedata.cli import _group as main

# several seconds each (child processes, real conversions): in the fuller target, which CI runs
pytestmark = [
    pytest.mark.slow,
    pytest.mark.filterwarnings("ignore::gesturedata.errors.GestureDataWarning"),
]


def test_velocity_choice_and_what_is_played(shared_data: Path, tmp_path: Path) -> None:
    clip = shared_data / "bvh" / "cmu_13_26_direct_traffic_wave__mb_rig.bvh"
    if not clip.is_file():
        pytest.skip(f"no BVH clip at {clip}")
    runner = CliRunner()
    docs = {}
    for choice in ("plan", "rate-limit"):
        out = tmp_path / f"{choice}.parquet"
        r = runner.invoke(
            main, ["retarget", str(clip), "-o", str(out), "--velocity", choice, "--json"]
        )
        assert r.exit_code == 0, r.output
        docs[choice] = json.loads(r.stdout)
    for side in "LR":
        plan, plain = docs["plan"]["shape_error"][side], docs["rate-limit"]["shape_error"][side]
        for key in ("final_deg", "velocity_added_deg"):
            assert set(plan[key]) == {"median", "p95", "max"}
        assert plan["velocity_windows"] >= 1 and "velocity_windows" not in plain
        # this clip waves faster than Pepper can: planning plays less error than the rate limiter
        assert plan["velocity_added_deg"]["max"] < plain["velocity_added_deg"]["max"]
    r = runner.invoke(
        main, ["retarget", str(clip), "-o", str(tmp_path / "x.parquet"), "--reach-sweeps", "-1"]
    )
    assert r.exit_code == 2 and "--reach-sweeps" in r.output


def test_convert_and_report_config_carry_the_choice(shared_data: Path, tmp_path: Path) -> None:
    from gesturedata.dataset import read_dataset
    from gesturedata.report.config import load_config

    clip = shared_data / "bvh" / "cmu_13_26_direct_traffic_wave__mb_rig.bvh"
    if not clip.is_file():
        pytest.skip(f"no BVH clip at {clip}")
    out = tmp_path / "ds"
    r = CliRunner().invoke(main, ["convert", str(clip), "-o", str(out), "--velocity", "rate-limit"])
    assert r.exit_code == 0, r.output
    man = read_dataset(out).manifest
    assert man["params"]["retarget"] == {"velocity_plan": False}
    se = man["recordings"][0]["shape_error"]["R"]
    assert "velocity_windows" not in se
    toml = tmp_path / "r.toml"
    toml.write_text(f'[data]\nrecordings = ["{clip}"]\nvelocity = "slow"\n')
    from gesturedata.errors import ConfigError

    with pytest.raises(ConfigError, match=r"data\.velocity"):
        load_config(toml)
