"""What the robot finally plays, against references built here with an independent oracle.

The oracle (``limit_oracle.Oracle``: a dense grid of the four arm joints, then SLSQP, all through
the URDF-checked forward kinematics) gives the per-frame best reachable pose and the best pose on
each ElbowYaw half; a rate limiter written here (each joint's step clipped to its velocity limit,
ElbowRoll to its coupled range at the new ElbowYaw) turns each into a reference trajectory.
``retarget`` must play no worse than the better reference over the stretch where the best poses
move faster than the robot can, and equal the best pose elsewhere.
"""

from __future__ import annotations

import copy
import sys
from pathlib import Path

import numpy as np
import pytest

from gesturedata.retarget import retarget
from gesturedata.robots import get_robot

sys.path.insert(0, str(Path(__file__).parent))
from limit_oracle import Oracle
from retarget_helpers import body_points_from_q, build_seq

ARM = ("ShoulderPitch", "ShoulderRoll", "ElbowYaw", "ElbowRoll")


def _rate_limit(q: np.ndarray, times: np.ndarray, model, names: tuple[str, ...]) -> np.ndarray:  # type: ignore[no-untyped-def]
    """A plain causal rate limiter (this test's own): (T, 4) rad -> (T, 4)."""
    vmax = model.limits(list(names))[2]
    y = q.copy()
    for t in range(1, q.shape[0]):
        step = vmax * (times[t] - times[t - 1])
        y[t] = np.clip(q[t], y[t - 1] - step, y[t - 1] + step)
        lo, hi = model.coupled_bounds(names[3], y[t, 2:3])
        y[t, 3] = np.clip(
            np.clip(q[t, 3], lo[0], hi[0]), y[t - 1, 3] - step[3], y[t - 1, 3] + step[3]
        )
    return y


def _err(oracle: Oracle, q: np.ndarray, u: np.ndarray, f: np.ndarray) -> np.ndarray:
    """(T,) the larger of the upper-arm and forearm errors, degrees, by the oracle's FK."""
    ru, rf = oracle.directions(q)
    eu = np.degrees(np.arccos(np.clip(np.einsum("ij,ij->i", ru, u), -1, 1)))
    ef = np.degrees(np.arccos(np.clip(np.einsum("ij,ij->i", rf, f), -1, 1)))
    return np.maximum(eu, ef)


def _half(oracle: Oracle, positive: bool) -> Oracle:
    """The oracle restricted to ElbowYaw >= 0 (or <= 0)."""
    o = copy.copy(oracle)
    keep = oracle.grid_x[:, 2] >= 0 if positive else oracle.grid_x[:, 2] <= 0
    o.grid_x, o.grid_u, o.grid_f = oracle.grid_x[keep], oracle.grid_u[keep], oracle.grid_f[keep]
    o.lo, o.hi = oracle.lo.copy(), oracle.hi.copy()
    if positive:
        o.lo[2] = 0.0
    else:
        o.hi[2] = 0.0
    return o


def _arm_seq(u: np.ndarray, f: np.ndarray, times: np.ndarray):  # type: ignore[no-untyped-def]
    """Body-frame keypoints: the left arm along (T, 3) ``u``, ``f``; the right arm hanging."""
    n = u.shape[0]
    ls = np.tile([0.0, 0.15, 0.0], (n, 1))
    le = ls + 0.2 * u
    rs = np.tile([0.0, -0.15, 0.0], (n, 1))
    pts = {
        "Neck": np.zeros((n, 3)),
        "MidHip": np.tile([0.0, 0.0, -0.5], (n, 1)),
        "LShoulder": ls,
        "LElbow": le,
        "LWrist": le + 0.2 * f,
        "RShoulder": rs,
        "RElbow": rs + np.array([0.0, 0.0, -0.2]),
        "RWrist": rs + np.array([0.08, 0.0, -0.38]),
    }
    return build_seq(pts, times=times)


def _flip(rate: float, hold_s: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Upper arm hanging, forearm bent 150 degrees pointing up and out, held for ``hold_s``, then
    its azimuth sweeping through the point where the best pose flips ElbowYaw from +119.5 to
    -119.5 degrees."""
    n = round(1.6 * rate)
    times = np.arange(n + round(hold_s * rate)) / rate
    az = np.radians(np.concatenate([np.full(times.size - n, -50.0), np.linspace(-50.0, 30.0, n)]))
    el = np.radians(30.0)
    f = np.stack(
        [np.sin(el) * np.sin(az), np.sin(el) * np.cos(az), np.full(az.size, np.cos(el))], 1
    )
    u = np.tile([0.0, 0.0, -1.0], (az.size, 1))
    return times, u, f


def _solve_all(oracle: Oracle, u: np.ndarray, f: np.ndarray) -> np.ndarray:
    """The oracle on every frame (repeated directions solved once)."""
    seen: dict[bytes, np.ndarray] = {}
    out = []
    for i in range(u.shape[0]):
        key = u[i].tobytes() + f[i].tobytes()
        if key not in seen:
            seen[key] = oracle.solve(u[i], f[i])
        out.append(seen[key])
    return np.array(out)


@pytest.mark.slow
@pytest.mark.parametrize(("rate", "hold_s"), [(30.0, 0.0), (60.0, 0.0), (30.0, 4.0)])
def test_a_branch_flip_plays_no_worse_than_both_references(rate: float, hold_s: float) -> None:
    """Without a hold the arm may start on either branch (the recording's start is free); after
    a 4 s hold on the + branch it must choose when to move (or not)."""
    model = get_robot("pepper")
    names = tuple(f"L{j}" for j in ARM)
    times, u, f = _flip(rate, hold_s)
    oracle = Oracle(model, "L")
    best = _solve_all(oracle, u, f)
    vmax = model.limits(list(names))[2]
    jumps = np.abs(np.diff(best, axis=0)) > vmax * np.diff(times)[:, None] * (1 + 1e-9)
    assert jumps.any(axis=1).sum() >= 1, "the constructed sweep must force a flip"
    assert np.ptp(np.sign(best[:, 2])) == 2, "ElbowYaw changes sign"
    refs = {"per-frame best": _rate_limit(best, times, model, names)}
    for positive in (True, False):
        o = _half(oracle, positive)
        branch = _solve_all(o, u, f)
        refs[f"EY {'>=' if positive else '<='} 0"] = _rate_limit(branch, times, model, names)
    ref_sums = {k: float(_err(oracle, v, u, f).sum()) for k, v in refs.items()}
    seq = _arm_seq(u, f, times)
    cols = [list(model.unit_joints).index(n) for n in names]
    played = retarget(seq).q[:, cols]
    before = retarget(seq, velocity_plan=False).q[:, cols]
    e_played = _err(oracle, played, u, f)
    s_played, s_before = float(e_played.sum()), float(_err(oracle, before, u, f).sum())
    print(f"{rate} Hz, hold {hold_s} s: played {s_played:.0f}, rate limiter alone {s_before:.0f}, "
          f"refs {ref_sums}")  # fmt: skip
    # within the velocity limits, and no worse than the better reference (0.3 deg per frame for
    # the solver's and the oracle's own small differences)
    steps = np.abs(np.diff(played, axis=0))
    assert np.all(steps <= vmax * np.diff(times)[:, None] * (1 + 1e-6) + 1e-9)
    assert s_played <= min(ref_sums.values()) + 0.3 * len(times)
    sweep = times >= hold_s - 1e-9  # the rate limiter alone loses most there
    e_before = _err(oracle, before, u, f)
    print("over the sweep:", float(e_played[sweep].sum()), float(e_before[sweep].sum()))
    assert e_played[sweep].sum() < 0.8 * e_before[sweep].sum()


@pytest.mark.parametrize("rate", [30.0, 60.0])
def test_a_performer_faster_than_the_robot_is_tracked_without_lag(rate: float) -> None:
    """ShoulderPitch swings at twice its velocity limit (every pose reachable, so the per-frame
    best is the pose itself, error 0): played error no worse than the rate limiter's, and its
    worst moment clearly better (the zero-lag tracker does not trail behind)."""
    model = get_robot("pepper")
    names = tuple(f"L{j}" for j in ARM)
    vmax = model.limits(list(names))[2]
    times = np.arange(int(3 * rate)) / rate
    w = 2 * np.pi * 1.5
    amp = 2.0 * vmax[0] / w  # peak speed twice the limit
    q = np.zeros((times.size, 14))
    j = list(model.unit_joints)
    q[:, j.index("LShoulderPitch")] = 0.3 + amp * np.sin(w * times)
    q[:, j.index("LShoulderRoll")] = 0.3
    q[:, j.index("LElbowYaw")] = -0.8
    q[:, j.index("LElbowRoll")] = -0.9
    q[:, j.index("RShoulderPitch")] = 1.4
    q[:, j.index("RShoulderRoll")] = -0.2
    q[:, j.index("RElbowRoll")] = 0.4
    assert amp < 1.6  # within ShoulderPitch's range
    seq = build_seq(body_points_from_q(model, q), times=times)
    cols = [j.index(n) for n in names]
    truth = q[:, cols]
    oracle = Oracle(model, "L", n_grid=(3, 3, 3, 3))  # its FK only
    u, f = oracle.directions(truth)
    played = retarget(seq).q[:, cols]
    ref = _rate_limit(truth, times, model, names)
    e_played, e_ref = _err(oracle, played, u, f), _err(oracle, ref, u, f)
    print(f"{rate} Hz: played sum {e_played.sum():.0f} max {e_played.max():.1f}; "
          f"rate limiter sum {e_ref.sum():.0f} max {e_ref.max():.1f}")  # fmt: skip
    assert e_ref.max() > 5.0, "the swing must be too fast for the robot"
    assert e_played.sum() <= e_ref.sum() * 1.01 + 1e-6
    assert e_played.max() <= 0.75 * e_ref.max()


def _folded(n: int, side: str, seed: int = 0) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Upper arm hanging straight down, forearm up and out: bends 90-178 degrees."""
    rng = np.random.default_rng(seed)
    u = np.tile([0.0, 0.0, -1.0], (n, 1))
    bend = np.radians(rng.uniform(90, 178, n))
    az = rng.uniform(-np.pi / 2, np.pi / 2, n)
    el = np.pi - bend
    sgn = 1.0 if side == "L" else -1.0
    f = np.stack([np.sin(el) * np.sin(az), sgn * np.sin(el) * np.cos(az), np.cos(el)], 1)
    return u, f, bend


@pytest.mark.slow
@pytest.mark.parametrize(("robot", "side"), [("pepper", "L"), ("pepper", "R"), ("nao", "L")])
def test_folded_arms_find_the_best_branch(robot: str, side: str) -> None:
    """Within 0.5 degrees of the oracle in the solver's own objective (the weighted squared
    chords, as an equivalent angle): two poses of a folded arm can tie in it while their larger
    segment errors differ."""
    from gesturedata.retarget.limit_aware import solve_arm

    model = get_robot(robot)
    u, f, _ = _folded(150, side)
    q, _ = solve_arm(u, f, model, side)
    oracle = Oracle(model, side)
    qo = np.array([oracle.solve(u[i], f[i], starts=4) for i in range(u.shape[0])])

    def equiv_deg(qq: np.ndarray) -> np.ndarray:
        ru, rf = oracle.directions(qq)
        cost = np.sum((ru - u) ** 2, 1) + np.sum((rf - f) ** 2, 1)
        return np.degrees(2 * np.arcsin(np.sqrt(np.clip(cost, 0, 8) / 8)))

    gap = equiv_deg(q) - equiv_deg(qo)
    print(robot, side, "gap max", gap.max(), "p95", np.percentile(gap, 95))
    assert gap.max() <= 0.5


def _spans(best: np.ndarray, times: np.ndarray, vmax: np.ndarray) -> list[tuple[int, int]]:
    """This test's own search for the stretches every plan has to leave the best poses in:
    around each violating pair of consecutive best poses, the shortest ``[s0, s1]`` (leftmost of
    equal length, searched exhaustively) whose end pose is reachable from its start pose; spans
    that meet are joined, and a join whose end is out of reach is searched again."""
    n = best.shape[0]

    def reach(a: int, b: int) -> bool:
        return bool(np.all(np.abs(best[b] - best[a]) <= vmax * (times[b] - times[a]) + 1e-12))

    def shortest(a: int, b: int) -> tuple[int, int]:
        for length in range(b - a, n):
            for s0 in range(max(0, b - length), a + 1):
                if s0 + length < n and reach(s0, s0 + length):
                    return s0, s0 + length
        return 0, n - 1

    step = vmax * np.diff(times)[:, None]
    out: list[tuple[int, int]] = []
    for i in np.flatnonzero((np.abs(np.diff(best, axis=0)) > step).any(axis=1)):
        if out and out[-1][0] <= i and i + 1 <= out[-1][1]:
            continue
        s0, s1 = shortest(int(i), int(i) + 1)
        while out and s0 <= out[-1][1]:
            p0, p1 = out.pop()
            s0, s1 = min(s0, p0), max(s1, p1)
            if not reach(s0, s1):
                s0, s1 = shortest(s0, s1)
        out.append((s0, s1))
    return out


def _arm_directions(seq, side: str) -> tuple[np.ndarray, np.ndarray, np.ndarray]:  # type: ignore[no-untyped-def]
    """(T, 3) unit upper-arm and forearm directions of one side of a normalised sequence, and
    (T,) whether its shoulder, elbow and wrist are all there."""
    from gesturedata.layouts import index

    p = np.asarray(seq.points, dtype=np.float64)
    sh, el, wr = (p[:, index(seq.layout, f"{side}{j}")] for j in ("Shoulder", "Elbow", "Wrist"))
    ok = np.isfinite(sh).all(1) & np.isfinite(el).all(1) & np.isfinite(wr).all(1)
    u = (el - sh) / np.linalg.norm(el - sh, axis=1, keepdims=True)
    f = (wr - el) / np.linalg.norm(wr - el, axis=1, keepdims=True)
    return u, f, ok


JOIN_S = 0.07
"""Spans at most this far apart (s) make one stretch: too few frames lie between them for any
plan to settle on the best poses (at 30 Hz one frame; at 15 Hz none)."""


def _stretches(spans: list[tuple[int, int]], times: np.ndarray) -> list[tuple[int, int]]:
    """The stretches of the criterion: this test's spans, those at most ``JOIN_S`` apart
    joined."""
    out: list[tuple[int, int]] = []
    for s0, s1 in spans:
        if out and times[s0] - times[out[-1][1]] <= JOIN_S + 1e-9:
            out[-1] = (out[-1][0], s1)
        else:
            out.append((s0, s1))
    return out


def _against_oracle(  # type: ignore[no-untyped-def]
    played: np.ndarray, u: np.ndarray, f: np.ndarray, times: np.ndarray, model, side: str, what: str
) -> tuple[np.ndarray, float, int]:
    """Assert that no region (from one of the oracle's stretches to the next) plays worse than
    the better reference started from the played state, within 0.3 degrees a frame for the
    solver's and the oracle's own small differences. Returns the added error on the frames
    outside the stretches (degrees), the largest excess over the better reference and the
    number of stretches."""
    names = tuple(f"{side}{j}" for j in ARM)
    oracle = Oracle(model, side)
    best = _solve_all(oracle, u, f)
    spans = _stretches(_spans(best, times, model.limits(list(names))[2]), times)
    halves = [_solve_all(_half(oracle, pos), u, f) for pos in (True, False)] if spans else []
    e_played = _err(oracle, played, u, f)
    starts = [s0 for s0, _ in spans] + [len(times)]
    worst = 0.0
    for k, (s0, _) in enumerate(spans):
        r1 = starts[k + 1]
        sums = []
        for target in (best, *halves):
            if s0 == 0:  # the recording's start: free
                y = _rate_limit(target[:r1], times[:r1], model, names)
            else:
                q = np.concatenate([played[s0 - 1 : s0], target[s0:r1]])
                y = _rate_limit(q, times[s0 - 1 : r1], model, names)[1:]
            sums.append(float(_err(oracle, y, u[s0:r1], f[s0:r1]).sum()))
        got = float(e_played[s0:r1].sum())
        worst = max(worst, got - min(sums))
        assert got <= min(sums) + 0.3 * (r1 - s0), (what, side, s0, r1, got, sums)
    outside = np.ones(len(times), dtype=bool)
    for s0, s1 in spans:
        outside[s0 : s1 + 1] = False
    return e_played[outside] - _err(oracle, best, u, f)[outside], worst, len(spans)


_MOCAP_CASES = [
    (clip, side, rate)
    for clip in ("cmu_13_14_laugh__daz_rig_cm.bvh", "cmu_13_26_direct_traffic_wave__mb_rig.bvh")
    for side in ("L", "R")
    for rate in (15.0, 30.0)
] + [("cmu_131_01_mj_start_walk_stop__3dsmax_rig_metres.bvh", "R", 30.0)]


@pytest.mark.slow
@pytest.mark.parametrize(("clip", "side", "rate"), _MOCAP_CASES)
def test_mocap_plays_no_worse_than_both_references_in_every_region(
    shared_data: Path, clip: str, side: str, rate: float
) -> None:
    """Real mocap (BVH at 30 Hz, played at 15 Hz, the default, and at its own 30 Hz) that moves
    faster than Pepper: per region (from a stretch the best poses cannot be followed through to
    the next), the played error is no more than that of either reference started from the
    state the played arm is in before the region; outside the stretches the played pose is the
    best one (added error p95 <= 0.5, max <= 8.7 deg)."""
    from gesturedata.ingest import read
    from gesturedata.normalize import normalize

    seq = normalize(read(shared_data / "bvh" / clip), rate_hz=rate)
    u, f, _ = _arm_directions(seq, side)
    times = np.asarray(seq.times, dtype=np.float64)
    model = get_robot("pepper")
    cols = [list(model.unit_joints).index(f"{side}{j}") for j in ARM]
    played = retarget(seq).q[:, cols]
    added, worst, n_spans = _against_oracle(played, u, f, times, model, side, clip)
    assert n_spans >= 1, "the clip must move faster than the robot somewhere"
    p95, top = np.percentile(added, 95), added.max()
    print(f"{clip} {side} {rate:g} Hz: {n_spans} regions, played minus the better reference "
          f"<= {worst:.1f}; "
          f"outside the stretches added p95 {p95:.2f} max {top:.2f}")  # fmt: skip
    assert p95 <= 0.5
    assert top <= 8.7


@pytest.mark.parametrize("seed", range(6))
def test_feasible_spans_match_an_exhaustive_search(seed: int) -> None:
    """The stage's spans equal this test's exhaustive search on random walks with jumps (and
    every span's end is reachable from its start, and no violating pair lies outside one)."""
    from gesturedata.retarget._armtrack import feasible_spans

    rng = np.random.default_rng(seed)
    n = 200
    times = np.cumsum(rng.uniform(0.02, 0.04, n))
    vmax = np.array([7.0, 9.0, 7.0, 9.0])
    q = np.cumsum(rng.normal(0.0, 0.08, (n, 4)), axis=0)
    jumps = rng.choice(n - 1, 8, replace=False) + 1
    for j in jumps:
        q[j:] += rng.normal(0.0, 0.8, 4)
    got = feasible_spans(q, times, np.zeros(n, dtype=np.int64), vmax)
    want = _spans(q, times, vmax)
    assert got == want
    step = vmax * np.diff(times)[:, None]
    bad = np.flatnonzero((np.abs(np.diff(q, axis=0)) > step).any(axis=1))
    assert bad.size >= 4
    for i in bad:
        assert any(s0 <= i and i + 1 <= s1 for s0, s1 in got), i
    for s0, s1 in got:
        assert np.all(np.abs(q[s1] - q[s0]) <= vmax * (times[s1] - times[s0]) + 1e-12)


@pytest.mark.slow
@pytest.mark.parametrize("rate", [15.0, 60.0])
def test_mediapipe_trials_play_the_best_pose_outside_the_stretches(
    shared_data: Path, rate: float
) -> None:
    """The seven FLESH MediaPipe trials (world landmarks), both arms, at 15 and 60 Hz: outside
    the oracle's stretches the played pose is the best one (added error p95 <= 0.5, max <= 8.7
    deg), and no region plays worse than the better reference started from the played state."""
    from gesturedata.ingest import read
    from gesturedata.normalize import normalize

    files = sorted((shared_data / "keypoints" / "mediapipe_flesh").glob("*_body_world.csv"))
    assert len(files) == 7
    model = get_robot("pepper")
    added_all: list[np.ndarray] = []
    for path in files:
        seq = normalize(read(path), rate_hz=rate)
        out = retarget(seq)
        times = np.asarray(seq.times, dtype=np.float64)
        for side in ("L", "R"):
            u, f, ok = _arm_directions(seq, side)
            played = out.q[:, [list(model.unit_joints).index(f"{side}{j}") for j in ARM]][ok]
            added, _, _ = _against_oracle(played, u[ok], f[ok], times[ok], model, side, path.name)
            added_all.append(added)
    added = np.concatenate(added_all)
    print(f"{rate:g} Hz: outside the stretches added p95 {np.percentile(added, 95):.2f} "
          f"max {added.max():.2f}")  # fmt: skip
    assert np.percentile(added, 95) <= 0.5
    assert added.max() <= 8.7


@pytest.mark.parametrize("seed", range(4))
def test_batched_tracking_equals_this_tests_rate_limiter_region_by_region(seed: int) -> None:
    """The guard tracks the candidates of many regions in one batch (rows leave it once they
    have caught up with their targets): each region's plans equal this test's own causal rate
    limiter run on that region alone, from its own start state, free starts included."""
    from gesturedata.retarget._guard import _track_many

    model = get_robot("pepper")
    names = tuple(f"R{j}" for j in ARM)
    lo, hi, vmax = model.limits(list(names))
    rng = np.random.default_rng(seed)
    targets, starts, dts = [], [], []
    for _ in range(int(rng.integers(3, 12))):
        n, k = int(rng.integers(1, 90)), int(rng.integers(1, 6))
        walk = np.cumsum(rng.normal(0.0, 0.03, (k, n, 4)), axis=1)
        jumps = rng.random((k, n, 1)) < 0.05  # a few jumps far beyond the limits
        walk += np.cumsum(jumps * rng.normal(0.0, 1.0, (k, n, 4)), axis=1)
        q = np.clip(walk + (lo + hi) / 2, lo, hi)
        er_lo, er_hi = model.coupled_bounds(names[3], q[..., 2].ravel())
        q[..., 3] = np.clip(q[..., 3].ravel(), er_lo, er_hi).reshape(k, n)
        dt = rng.uniform(1 / 60, 1 / 15, n)
        free = bool(rng.random() < 0.3)
        if free:
            dt[0] = 0.0
        targets.append(q)
        starts.append(q[:, 0] if free else np.tile(q[0, 0] + rng.normal(0, 0.5, 4), (k, 1)))
        dts.append(dt)
    got = _track_many(targets, starts, dts, vmax, model, names)
    for q, st, dt, y in zip(targets, starts, dts, got, strict=True):
        times = np.concatenate([[0.0], np.cumsum(dt)])
        for row in range(q.shape[0]):
            want = _rate_limit(np.concatenate([st[row : row + 1], q[row]]), times, model, names)
            np.testing.assert_allclose(y[row], want[1:], atol=1e-9)
