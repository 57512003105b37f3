"""Shape error as an output (retarget --json, dataset manifest, report table) and bad input."""

from __future__ import annotations

import json
import warnings
from pathlib import Path

import numpy as np
import pytest
from limit_oracle import ARM, Oracle
from retarget_helpers import body_points_from_q, build_seq, sample_in_limits

from gesturedata.cli import main as cli_main
from gesturedata.errors import GestureDataWarning, RetargetError
from gesturedata.retarget import retarget
from gesturedata.robots import get_robot


def _trial(shared_data: Path) -> Path:
    files = sorted((shared_data / "keypoints" / "mediapipe_flesh").glob("*_body_world.csv"))
    assert files
    return files[0]


def test_retarget_json_reports_shape_error_and_solver(
    shared_data: Path, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    docs = {}
    for solver in ("limit-aware", "closed-form"):
        out = tmp_path / f"{solver}.parquet"
        capsys.readouterr()
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", GestureDataWarning)
            cli_main(
                ["retarget", str(_trial(shared_data)), "-o", str(out), "--json", "--solver", solver]
            )
        docs[solver] = json.loads(capsys.readouterr().out)
    la, cf = docs["limit-aware"], docs["closed-form"]
    for side in "LR":
        se = la["shape_error"][side]
        assert se["frames"] == la["frames"] and se["missing_frames"] == 0
        assert 0.0 <= se["at_limit_fraction"] <= 1.0
        for part in ("upper_arm_deg", "forearm_deg"):
            assert 0.0 <= se[part]["median"] <= se[part]["p95"] < 90.0
        # the solver is never worse than clipping joint by joint on the worse segment
        worst = max(se["at_limit"]["upper_arm_deg"]["p95"], se["at_limit"]["forearm_deg"]["p95"])
        cfs = cf["shape_error"][side]["at_limit"]
        assert worst <= max(cfs["upper_arm_deg"]["p95"], cfs["forearm_deg"]["p95"]) + 1e-6
        assert la["solver_counts"][side]["not_converged_frames"] == 0
    assert cf["solver_counts"] == {}
    steps = [s for s in la["steps"] if s["step"] == "retarget"]
    assert steps[0]["solver"] == "limit_aware" and steps[0]["upper_arm_weight"] == 1.0


def test_manifest_and_report_table_carry_the_shape_error(shared_data: Path, tmp_path: Path) -> None:
    from gesturedata.dataset import convert, read_dataset
    from gesturedata.report.shape_table import shape_error_rows

    with warnings.catch_warnings():
        warnings.simplefilter("ignore", GestureDataWarning)
        convert([_trial(shared_data)], tmp_path / "ds", jobs=1)
    man = read_dataset(tmp_path / "ds").manifest
    se = man["recordings"][0]["shape_error"]
    assert set(se) == {"L", "R"} and se["L"]["frames"] > 10
    header, rows = shape_error_rows(man)
    assert len(rows) == 2 and len(rows[0]) == len(header)
    assert rows[0][0] == man["recordings"][0]["name"] and rows[0][1] == "L"
    assert rows[0][3] == f"{100 * se['L']['at_limit_fraction']:.0f}"


def test_missing_and_degenerate_arm_frames_are_held_and_counted() -> None:
    model = get_robot("pepper")
    q = sample_in_limits(model, 60, np.random.default_rng(2))
    q[:, model.unit_joints.index("LShoulderRoll")] = np.radians(89.0)
    pts = body_points_from_q(model, q)
    pts["LWrist"][10:14] = np.nan  # missing
    pts["LWrist"][20] = pts["LElbow"][20]  # degenerate: zero-length forearm
    seq = build_seq(pts, times=np.arange(60) * 10.0)
    with pytest.warns(GestureDataWarning, match=r"L arm points .* in 5 of 60 frames"):
        traj = retarget(seq, head_neutral_pitch=0.0)
    assert np.isfinite(traj.q).all()
    se = traj.provenance.steps[-1]["shape_error"]["L"]
    assert se["missing_frames"] == 5 and se["frames"] == 55
    cols = [model.unit_joints.index(f"L{j}") for j in ARM]
    assert np.array_equal(traj.q[10:14, cols], np.tile(traj.q[9, cols], (4, 1)))


def test_non_convergence_is_counted_and_never_nan(shared_data: Path) -> None:
    from gesturedata.ingest import read
    from gesturedata.normalize import normalize

    with warnings.catch_warnings():
        warnings.simplefilter("ignore", GestureDataWarning)
        seq = normalize(read(_trial(shared_data)))
        traj = retarget(seq, max_iter=1)
    counts = traj.provenance.steps[-1]["solver_counts"]
    assert counts["L"]["not_converged_frames"] > 0
    assert counts["L"]["fallback_frames"] <= counts["L"]["not_converged_frames"]
    assert np.isfinite(traj.q).all()
    lo, hi, _ = get_robot("pepper").limits()
    assert np.all(traj.q >= lo - 1e-12) and np.all(traj.q <= hi + 1e-12)


def test_bad_solver_and_parameters_are_clear_errors() -> None:
    model = get_robot("pepper")
    seq = build_seq(body_points_from_q(model, sample_in_limits(model, 5, np.random.default_rng(1))))
    with pytest.raises(RetargetError, match="unknown solver 'fast'; known solvers"):
        retarget(seq, solver="fast")
    with pytest.raises(RetargetError, match="forearm_weight"):
        retarget(seq, forearm_weight=-1.0)
    with pytest.raises(RetargetError, match="max_iter"):
        retarget(seq, max_iter=0)


def test_pantilt_gets_the_limit_aware_treatment(shared_data: Path) -> None:
    from gesturedata.ingest import read
    from gesturedata.normalize import normalize

    with warnings.catch_warnings():
        warnings.simplefilter("ignore", GestureDataWarning)
        seq = normalize(read(_trial(shared_data)))
        la = retarget(seq, method="pantilt")
        cf = retarget(seq, method="pantilt", solver="closed_form")
    for side in "LR":
        a = la.provenance.steps[-1]["shape_error"][side]["at_limit"]
        b = cf.provenance.steps[-1]["shape_error"][side]["at_limit"]
        worst_a = max(a["upper_arm_deg"]["p95"], a["forearm_deg"]["p95"])
        worst_b = max(b["upper_arm_deg"]["p95"], b["forearm_deg"]["p95"])
        assert worst_a <= worst_b + 1e-6, side


def test_hand_weight_pulls_the_hand_point_closer() -> None:
    # arm raised sideways 20° below horizontal with the forearm up: unreachable exactly
    u = np.array([[0.0, np.cos(0.35), -np.sin(0.35)]])
    f = np.array([[0.0, 0.0, 1.0]])
    model = get_robot("pepper")
    oracle = Oracle(model, "L", n_grid=(5, 3, 5, 3))
    from gesturedata.retarget.limit_aware import solve_arm

    def hand_error(q: np.ndarray) -> float:
        ru, rf = oracle.directions(q)
        return float(np.linalg.norm(0.18 * (ru - u) + 0.15 * (rf - f)))

    fb = np.zeros((1, 4))
    q0, _ = solve_arm(u, f, model, "L", fb)
    q1, _ = solve_arm(u, f, model, "L", fb, {"hand_weight": 10.0})
    assert hand_error(q1) <= hand_error(q0) + 1e-9


def test_real_trials_continuity_no_jumps_beyond_the_closed_form(shared_data: Path) -> None:
    """The limit-aware poses move no faster than the robot may wherever the clipped closed form
    does not either: the velocity limits add no error the closed form's would not."""
    from gesturedata.ingest import read
    from gesturedata.normalize import normalize

    files = sorted((shared_data / "keypoints" / "mediapipe_flesh").glob("*_body_world.csv"))
    model = get_robot("pepper")
    _, _, vmax = model.limits()
    for path in files:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", GestureDataWarning)
            seq = normalize(read(path))
            la = retarget(seq)
            cf = retarget(seq, solver="closed_form")
        same = np.diff(la.segment_ids()) == 0
        speed = np.abs(np.diff(la.q, axis=0))[same] / np.diff(la.times)[same, None]
        assert np.all(speed <= vmax * (1 + 1e-9)), path.name
        for side in "LR":
            a = la.provenance.steps[-1]["shape_error"][side]["velocity_added_deg"]
            b = cf.provenance.steps[-1]["shape_error"][side]["velocity_added_deg"]
            if a["max"] is not None:
                assert a["p95"] <= b["p95"] + 1e-6 and a["max"] <= b["max"] + 1e-6, (path, side)
