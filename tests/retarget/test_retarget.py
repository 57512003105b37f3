"""retarget(): missing points, bad input, limits, hands, provenance."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest
from retarget_helpers import body_points_from_q, build_seq, sample_in_limits

from gesturedata import layouts
from gesturedata.errors import GestureDataWarning, RetargetError
from gesturedata.retarget import retarget
from gesturedata.retarget.hands import hand_side
from gesturedata.robots import get_robot


def _smooth_q(n: int, rate: float, rng: np.random.Generator, robot: str = "pepper") -> np.ndarray:
    model = get_robot(robot)
    lo, hi, _ = model.limits()
    t = np.arange(n) / rate
    mid, half = (lo + hi) / 2, (hi - lo) / 2 * 0.6
    phase = rng.uniform(0, 2 * np.pi, 14)
    freq = rng.uniform(0.2, 0.8, 14)
    return mid + half * np.sin(2 * np.pi * freq * t[:, None] + phase)


def _seq(n: int = 120, rate: float = 30.0, seed: int = 0, layout: str = "BODY_25"):  # type: ignore[no-untyped-def]
    model = get_robot("pepper")
    q = _smooth_q(n, rate, np.random.default_rng(seed))
    q, _ = model.clip(q)
    return q, build_seq(body_points_from_q(model, q), layout=layout, times=np.arange(n) / rate)


def _with_points(seq, name: str, frames: slice | np.ndarray, value: float = np.nan):  # type: ignore[no-untyped-def]
    pts = seq.points.copy()
    pts[frames, layouts.index(seq.layout, name)] = value
    return dataclasses.replace(seq, points=pts)


def test_missing_elbow_holds_last_valid_and_warns() -> None:
    _, seq = _seq()
    good = retarget(seq)
    bad = _with_points(seq, "LElbow", slice(40, 50))
    with pytest.warns(GestureDataWarning, match="L arm points .* in 10 of 120 frames"):
        traj = retarget(bad)
    assert np.isfinite(traj.q).all()
    j = [traj.joints.index(f"L{a}") for a in ("ShoulderPitch", "ShoulderRoll", "ElbowRoll")]
    # frames 40..49 hold frame 39 (up to the velocity limiter catching up at frame 50)
    np.testing.assert_allclose(traj.q[40:50, j], np.tile(good.q[39, j], (10, 1)), atol=1e-9)
    np.testing.assert_allclose(traj.q[:40], good.q[:40])
    # the right arm is untouched
    r = [traj.joints.index(f"R{a}") for a in ("ShoulderPitch", "ElbowRoll")]
    np.testing.assert_allclose(traj.q[:, r], good.q[:, r])


def test_degenerate_bone_counts_as_missing() -> None:
    _, seq = _seq()
    sh = seq.points[:, layouts.index("BODY_25", "RShoulder")]
    pts = seq.points.copy()
    pts[5:8, layouts.index("BODY_25", "RElbow")] = sh[5:8]  # zero-length upper arm
    with pytest.warns(GestureDataWarning, match="R arm points .* in 3 of 120"):
        traj = retarget(dataclasses.replace(seq, points=pts))
    assert np.isfinite(traj.q).all()


def test_arm_missing_everywhere_uses_neutral() -> None:
    _, seq = _seq()
    bad = _with_points(_with_points(seq, "RWrist", slice(None)), "Nose", slice(None))
    with pytest.warns(GestureDataWarning) as record:
        traj = retarget(bad)
    messages = " ".join(str(w.message) for w in record)
    assert "neutral arm pose" in messages and "head kept straight" in messages
    model = get_robot("pepper")
    for j in ("RShoulderPitch", "RElbowRoll", "HeadYaw"):
        assert traj.column(j) == pytest.approx(model.neutral[j])


def test_missing_shoulder_for_whole_sequence_is_an_error() -> None:
    _, seq = _seq()
    with pytest.raises(RetargetError, match="LShoulder is missing in all 120 frames"):
        retarget(_with_points(seq, "LShoulder", slice(None)))


def test_bad_input_errors() -> None:
    _, seq = _seq()
    with pytest.raises(RetargetError, match=r"not the body frame.*gesturedata.normalize"):
        retarget(dataclasses.replace(seq, frame_id="camera_color_optical_frame"))
    with pytest.raises(RetargetError, match=r"metric 3-D.*lift 2-D keypoints"):
        retarget(dataclasses.replace(seq, points=seq.points[..., :2], space="pixel"))
    with pytest.raises(RetargetError, match="known robots: pepper, nao"):
        retarget(seq, robot="atlas")
    with pytest.raises(RetargetError, match="unknown method 'ik'; known methods: closed_form"):
        retarget(seq, method="ik")
    with pytest.raises(RetargetError, match="unknown head mapping"):
        retarget(seq, head="gaze")
    with pytest.raises(RetargetError, match="unknown retarget parameters \\['cutoff'\\]"):
        retarget(seq, cutoff=3.0)
    with pytest.raises(RetargetError, match="layout 'HAND_21' cannot be retargeted"):
        retarget(dataclasses.replace(seq, layout="HAND_21"))


@pytest.mark.parametrize("robot", ["pepper", "nao"])
def test_outputs_within_position_and_velocity_limits(robot: str) -> None:
    model = get_robot(robot)
    rng = np.random.default_rng(1)
    n, rate = 600, 30.0
    q = sample_in_limits(model, n, rng)  # independent poses 1/30 s apart: far too fast
    pts = body_points_from_q(model, q)
    pts = {k: v + rng.normal(0, 0.01, v.shape) for k, v in pts.items()}
    seq = build_seq(pts, times=np.arange(n) / rate)
    seq = dataclasses.replace(seq, segments=np.repeat(np.arange(3, dtype=np.int32), n // 3))
    traj = retarget(seq, robot=robot, head="seed")
    lo, hi, vmax = model.limits()
    assert np.isfinite(traj.q).all()
    assert np.all(traj.q >= lo - 1e-12) and np.all(traj.q <= hi + 1e-12)
    seg = traj.segment_ids()
    same = np.diff(seg) == 0
    speed = np.abs(np.diff(traj.q, axis=0)) / np.diff(traj.times)[:, None]
    assert np.all(speed[same] <= vmax * (1 + 1e-9))
    for c in model.coupled:
        blo, bhi = model.coupled_bounds(c.joint, traj.column(c.depends_on))
        assert np.all(traj.column(c.joint) >= blo - 1e-9)
        assert np.all(traj.column(c.joint) <= bhi + 1e-9)
    step = traj.provenance.steps[-1]
    assert step["step"] == "retarget" and step["robot"] == robot
    assert traj.clipped is not None
    assert step["clipped_frames"] == {
        j: int(traj.clipped[:, i].sum()) for i, j in enumerate(traj.joints)
    }
    assert sum(step["clipped_frames"].values()) > 0
    np.testing.assert_array_equal(traj.segments, seq.segments)  # type: ignore[arg-type]


def test_provenance_records_every_parameter() -> None:
    _, seq = _seq()
    traj = retarget(seq, wrist_yaw_max=0.8)
    step = traj.provenance.steps[-1]
    keys = ("robot", "mirror", "method", "head", "hands", "singular_deg", "straight_elbow_deg",
            "wrist_yaw_max", "percentiles", "clipped_frames")  # fmt: skip
    for key in keys:
        assert key in step
    assert step["wrist_yaw_max"] == 0.8
    assert step["hands"].startswith("neutral")  # BODY_25 has no hand points
    assert traj.column("LHand") == pytest.approx(0.5)
    assert traj.column("RWristYaw") == pytest.approx(0.0)


def _hand(side: str, n: int, opening: np.ndarray, palm: bool) -> dict[str, np.ndarray]:
    """A flat hand in the frontal plane in front of the chest, fingers up."""
    sign = 1.0 if side == "L" else -1.0
    wrist = np.tile([0.3, sign * 0.15, -0.1], (n, 1))
    # facing the viewer with the palm: the thumb is on the hand's medial side
    thumb_dir = -sign if palm else sign
    out = {f"{side}Hand.Wrist": wrist}
    for k, finger in enumerate(("Thumb", "Index", "Middle", "Ring", "Pinky")):
        lateral = thumb_dir * (0.04 - 0.02 * k)
        up = 0.05 if finger == "Thumb" else 0.06 + 0.02 * (k == 2)
        out[f"{side}Hand.{finger}Tip"] = wrist + np.stack(
            [np.zeros(n), np.full(n, lateral), up * opening], 1
        )
    return out


def test_hand_side_convention() -> None:
    n = 4
    for side in ("L", "R"):
        for palm in (True, False):
            h = _hand(side, n, np.ones(n), palm)
            tips = [h[f"{side}Hand.{f}Tip"] for f in ("Thumb", "Index", "Middle", "Ring", "Pinky")]
            got = hand_side(*tips, side=side)  # type: ignore[arg-type]
            assert np.all(got == (1.0 if palm else -1.0)), (side, palm)


def test_hands_from_points() -> None:
    _, seq = _seq(n=120, layout="BODY_25+HANDS")
    n = seq.n_frames
    opening = 0.6 + 0.4 * np.sin(np.linspace(0, 6 * np.pi, n))
    palm = np.arange(n) < n // 2
    pts = seq.points.copy()
    for side in ("L", "R"):
        for palm_value, rows in ((True, palm), (False, ~palm)):
            for name, p in _hand(side, n, opening, palm_value).items():
                pts[rows, layouts.index(seq.layout, name)] = p[rows]
    traj = retarget(dataclasses.replace(seq, points=pts))
    assert traj.provenance.steps[-1]["hands"] == "seed"
    hand = traj.column("LHand")
    assert np.corrcoef(hand, opening)[0, 1] > 0.95
    assert hand.min() == pytest.approx(0.02, abs=0.02) and hand.max() == pytest.approx(
        0.98, abs=0.02
    )
    ly, ry = traj.column("LWristYaw"), traj.column("RWristYaw")
    # palm shown: positive left WristYaw, the right hand mirrored; after the turn at n // 2 the
    # wrist needs a few frames at its maximum speed (17.4 rad/s) to get there
    settled = ~palm & (np.arange(n) >= n // 2 + 4)
    assert np.all(ly[palm] > 0) and np.all(ly[settled] < 0)
    np.testing.assert_array_equal(np.sign(ry[palm | settled]), -np.sign(ly[palm | settled]))
    # a hand lost for some frames holds, with a counted warning
    lost = pts.copy()
    lost[10:20, layouts.index(seq.layout, "LHand.MiddleTip")] = np.nan
    with pytest.warns(GestureDataWarning) as record:
        traj2 = retarget(dataclasses.replace(seq, points=lost))
    messages = [str(w.message) for w in record]
    assert any("L hand points for LHand" in m and "10 of 120" in m for m in messages)
    assert any("L hand points for LWristYaw" in m for m in messages)  # side needs the middle tip
    np.testing.assert_allclose(traj2.column("LHand")[10:20], traj2.column("LHand")[9], atol=0.05)


@pytest.mark.parametrize("layout", ["COCO_18", "MEDIAPIPE_33", "MEDIAPIPE_33+HANDS"])
def test_other_layouts(layout: str) -> None:
    model = get_robot("pepper")
    q = _smooth_q(60, 30.0, np.random.default_rng(2))
    q, _ = model.clip(q)
    pts = body_points_from_q(model, q)
    names = set(layouts.layout_points(layout))
    seq = build_seq({k: v for k, v in pts.items() if k in names}, layout=layout,
                    times=np.arange(60) / 30.0)  # fmt: skip
    if layout.endswith("+HANDS"):
        with pytest.warns(GestureDataWarning, match="hand points .* in 60 of 60 frames; neutral"):
            traj = retarget(seq, head_neutral_pitch=0.0)
    else:
        traj = retarget(seq, head_neutral_pitch=0.0)
    ref = retarget(build_seq(pts, times=np.arange(60) / 30.0), head_neutral_pitch=0.0)
    np.testing.assert_allclose(traj.q[:, 2:6], ref.q[:, 2:6], atol=1e-5)
    np.testing.assert_allclose(traj.q[:, :2], ref.q[:, :2], atol=1e-5)


def test_pantilt_dispatch_is_lazy() -> None:
    """method="pantilt" imports gesturedata.retarget.pantilt only when asked for."""
    import importlib.util

    _, seq = _seq(n=30)
    if importlib.util.find_spec("gesturedata.retarget.pantilt") is None:
        with pytest.raises(RetargetError, match="'pantilt' is not available"):
            retarget(seq, method="pantilt")
    else:
        traj = retarget(seq, method="pantilt")
        assert traj.provenance.steps[-1]["method"] == "pantilt"
        assert np.isfinite(traj.q).all()


def test_losing_one_ear_does_not_turn_the_head() -> None:
    """A frame with one ear only is held, not read as a ~35° turn (the ear is off-centre)."""
    import numpy as np

    from gesturedata.retarget.head import head_angles_3d

    nose = np.array([[0.10, 0.0, 0.05]] * 4)
    lear = np.array([[0.0, 0.075, 0.07]] * 4)
    rear = np.array([[0.0, -0.075, 0.07]] * 4)
    lear[2] = np.nan
    yaw, _, valid = head_angles_3d(nose, lear, rear)
    assert valid.tolist() == [True, True, False, True]
    assert np.allclose(yaw[valid], 0.0)


def test_arms_on_two_threads_give_the_one_thread_result(monkeypatch: pytest.MonkeyPatch) -> None:
    """Long sequences solve the two arms on threads: the same joints, provenance and warnings,
    in the same order, as solving them in turn."""
    from gesturedata.retarget import core

    _, seq = _seq(n=600, layout="BODY_25+HANDS", seed=5)
    bad = _with_points(seq, "LElbow", slice(40, 50))
    bad = _with_points(bad, "RWrist", slice(300, 303))
    bad = _with_points(bad, "Nose", slice(10, 12))
    monkeypatch.setattr(core, "_THREADED_FRAMES", 0)
    results = []
    for threads in (1, 2):
        monkeypatch.setattr(core, "stage_threads", lambda threads=threads: threads)
        with pytest.warns(GestureDataWarning) as record:
            traj = retarget(bad)
        results.append((traj, [str(w.message) for w in record], [w.filename for w in record]))
    (one, m1, f1), (two, m2, f2) = results
    assert m1 == m2
    # head, left arm, right arm, then the hands (these synthetic points have no fingers)
    assert [m.split(" missing")[0] for m in m1[:3]] == [
        "retarget: head points (Nose, ears)",
        "retarget: L arm points (Shoulder, Elbow, Wrist)",
        "retarget: R arm points (Shoulder, Elbow, Wrist)",
    ]
    assert len(m1) == 7 and all("hand points" in m for m in m1[3:])
    assert set(f1) == set(f2) == {__file__}  # the warnings point at the caller of retarget
    np.testing.assert_array_equal(one.q, two.q)
    assert one.provenance == two.provenance
