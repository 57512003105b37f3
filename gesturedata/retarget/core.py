"""``retarget``: body-frame keypoints of one speaker → a robot joint trajectory of 14 joints."""

from __future__ import annotations

from concurrent.futures import ThreadPoolExecutor
from typing import Any, Literal

import numpy as np
import numpy.typing as npt

from gesturedata import layouts
from gesturedata.errors import RetargetError
from gesturedata.retarget import _armstage, hands, head, shape
from gesturedata.retarget._fill import finite_rows, hold_last, norm_rows
from gesturedata.retarget.head_depth import head_angles_lateral
from gesturedata.retarget.limit_aware import SOLVER_DEFAULTS
from gesturedata.retarget.retarget_params import RetargetParams
from gesturedata.robots import RobotModel, get_robot
from gesturedata.types import F64, JointTrajectory, KeypointSequence
from gesturedata.util.threads import stage_threads

__all__ = [
    "DEFAULTS",
    "KNOWN_HEADS",
    "KNOWN_METHODS",
    "KNOWN_SOLVERS",
    "SUPPORTED_LAYOUTS",
    "RetargetParams",
    "retarget",
]


KNOWN_METHODS: tuple[str, ...] = ("closed_form", "pantilt")
KNOWN_HEADS: tuple[str, ...] = ("3d", "seed")
KNOWN_SOLVERS = _armstage.KNOWN_SOLVERS
SUPPORTED_LAYOUTS: tuple[str, ...] = (
    "BODY_25",
    "BODY_25+HANDS",
    "MEDIAPIPE_33",
    "MEDIAPIPE_33+HANDS",
    "COCO_18",
)

DEFAULTS: dict[str, Any] = RetargetParams().as_dict()
"""Retarget parameters and their defaults (every one is recorded in the provenance step): the
fields of :class:`~gesturedata.retarget.retarget_params.RetargetParams`, in order."""


def _check(
    seq: KeypointSequence, robot: str, method: str, head_mode: str, solver: str
) -> RobotModel:
    where = seq.provenance.file or "the keypoint sequence"
    if solver not in KNOWN_SOLVERS:
        raise RetargetError(
            f"unknown solver {solver!r}; known solvers: {', '.join(KNOWN_SOLVERS)}",
            field="solver",
            value=solver,
        )
    if method not in KNOWN_METHODS:
        raise RetargetError(
            f"unknown method {method!r}; known methods: {', '.join(KNOWN_METHODS)}",
            field="method",
            value=method,
        )
    if head_mode not in KNOWN_HEADS:
        raise RetargetError(
            f"unknown head mapping {head_mode!r}; known: {', '.join(KNOWN_HEADS)}",
            field="head",
            value=head_mode,
        )
    model = get_robot(robot)
    if seq.layout not in SUPPORTED_LAYOUTS:
        raise RetargetError(
            f"{where}: layout {seq.layout!r} cannot be retargeted; supported layouts: "
            f"{', '.join(SUPPORTED_LAYOUTS)}",
            path=seq.provenance.file or None,
            field="layout",
            value=seq.layout,
        )
    if seq.points.ndim != 3 or seq.points.shape[2] != 3 or seq.space != "metric":
        raise RetargetError(
            f"{where}: retargeting needs metric 3-D keypoints, got {seq.space} points of shape "
            f"{seq.points.shape}; lift 2-D keypoints to 3-D first (gesturedata.normalize with "
            "a depth stream and camera info, or `gesturedata retarget`, which normalises)",
            path=seq.provenance.file or None,
            field="points",
            value=seq.space,
        )
    if seq.frame_id != "body":
        raise RetargetError(
            f"{where}: keypoints are in frame {seq.frame_id!r}, not the body frame; express them "
            "in the body frame first (gesturedata.normalize), or run `gesturedata retarget` on "
            "the recording",
            path=seq.provenance.file or None,
            field="frame_id",
            value=seq.frame_id,
        )
    if seq.n_frames > 1 and not np.all(np.diff(seq.times) > 0):
        raise RetargetError(
            f"{where}: times must be strictly increasing", field="times", value="not increasing"
        )
    return model


def _plan_arms(
    q: npt.NDArray[np.float64],
    res: dict[Any, Any],
    model: RobotModel,
    times: npt.NDArray[np.float64],
    seg: npt.NDArray[np.int32] | None,
    p: dict[str, Any],
) -> tuple[npt.NDArray[np.float64], dict[str, Any]]:
    """Each limit-aware arm's joints planned over windows around its velocity violations
    (:func:`gesturedata.retarget._velocity.plan_arm`), on the frames with valid arm points."""
    from gesturedata.retarget._gn import Problem
    from gesturedata.retarget._velocity import plan_arm

    out = q.copy()
    plans: dict[str, Any] = {}
    joints = model.unit_joints
    for side, r in res.items():
        v = r.valid
        if r.info is None or int(v.sum()) < 2:
            continue
        cols = [joints.index(f"{side}{j}") for j in _ARM]
        pb = Problem(model, side, {k: p[k] for k in SOLVER_DEFAULTS})
        qv, plan = plan_arm(
            out[v][:, cols],
            r.u_t,
            r.f_t,
            times[v],
            None if seg is None else np.asarray(seg)[v],
            model,
            side,
            pb,
            int(p["max_iter"]),
        )
        sub = out[v]
        sub[:, cols] = qv
        out[v] = sub
        plans[side] = plan
    return out, plans


def _mirrored_name(name: str) -> str:
    if name.startswith("L"):
        return "R" + name[1:]
    if name.startswith("R"):
        return "L" + name[1:]
    return name


_HAND_USED = ("Wrist", "ThumbTip", "IndexTip", "MiddleTip", "RingTip", "PinkyTip")
_USED = (
    frozenset(f"{s}{n}" for s in "LR" for n in ("Shoulder", "Elbow", "Wrist", "Ear", "Hip"))
    | frozenset(f"{s}Hand.{n}" for s in "LR" for n in _HAND_USED)
    | {"Nose", "Neck", "MidHip"}
)
"""The points retargeting reads; the others are not converted."""


class _Points:
    """Named (T, 3) float64 access to the (T, K, 3) points of one layout.

    Only the points asked for are converted (a whole BODY_25+HANDS hour in float64 is 170 MB).
    Absent names give NaN. With ``mirror`` a name reads its left/right counterpart with the
    lateral (Y) axis negated: mirror imitation.
    """

    def __init__(self, points: npt.NDArray[np.floating[Any]], layout: str, mirror: bool) -> None:
        self._names = set(layouts.layout_points(layout))
        self._layout = layout
        self._mirror = mirror
        self._cache: dict[str, F64] = {}
        self._n = points.shape[0]
        # gather the points retargeting reads in one pass over the (T, K, 3) array
        wanted = [n for n in layouts.layout_points(layout) if n in _USED]
        self._slot = {n: k for k, n in enumerate(wanted)}
        idx = [layouts.index(layout, n) for n in wanted]
        self._p = np.take(points, idx, axis=1).astype(np.float64)

    def has(self, name: str) -> bool:
        return name in self._names

    def __getitem__(self, name: str) -> F64:
        if name in self._cache:
            return self._cache[name]
        source = _mirrored_name(name) if self._mirror else name
        if source not in self._names:
            source = name
        if source not in self._slot:
            out = np.full((self._n, 3), np.nan)
        else:
            out = self._p[:, self._slot[source]]
            if self._mirror:
                out = out * np.array([1.0, -1.0, 1.0])
        self._cache[name] = out
        return out

    def mid(self, a: str, b: str) -> F64:
        return 0.5 * (self[a] + self[b])


def _head(
    pts: _Points, model: RobotModel, mode: str, p: dict[str, Any]
) -> tuple[F64, list[str | None]]:
    if mode == "3d":
        yaw, pitch, valid = head.head_angles_3d(
            pts["Nose"], pts["LEar"], pts["REar"], neutral_pitch=p["head_neutral_pitch"]
        )
    elif mode == "3d_lateral":
        yaw, pitch, valid = head_angles_lateral(
            pts["Nose"], pts["LEar"], pts["REar"], neutral_pitch=p["head_neutral_pitch"]
        )
    else:
        neck = pts["Neck"] if pts.has("Neck") else pts.mid("LShoulder", "RShoulder")
        yaw, pitch, valid = head.head_angles_seed(
            pts["Nose"], neck, yaw_range=tuple(p["head_yaw_range"]),
            pitch_range=tuple(p["head_pitch_range"]), percentiles=tuple(p["percentiles"]),
        )  # fmt: skip
    neutral = np.array([model.neutral["HeadYaw"], model.neutral["HeadPitch"]])
    n = yaw.shape[0]
    fallback = "held the last valid head angles" if valid.any() else "head kept straight"
    message = _armstage.missing_message(
        "head points (Nose, ears)", int((~valid).sum()), n, fallback
    )
    return hold_last(np.stack([yaw, pitch], 1), valid, neutral), [message]


def _hands(
    pts: _Points, model: RobotModel, layout: str, p: dict[str, Any]
) -> tuple[F64, str, list[str | None]]:
    n = pts["Nose"].shape[0]
    neutral = np.array([[model.neutral[f"{s}{j}"] for j in ("WristYaw", "Hand")] for s in "LR"])
    if not layout.endswith("+HANDS"):
        return np.tile(neutral.ravel(), (n, 1)), "neutral (layout has no hand points)", []
    hips = pts["MidHip"] if pts.has("MidHip") else pts.mid("LHip", "RHip")
    neck = pts["Neck"] if pts.has("Neck") else pts.mid("LShoulder", "RShoulder")
    lengths = norm_rows(hips - neck)
    lengths = lengths[np.isfinite(lengths)]
    torso = float(np.median(lengths)) if lengths.size else float(p["torso_length_m"])
    cols, messages = [], []
    sides: tuple[hands.Side, hands.Side] = ("L", "R")
    for k, side in enumerate(sides):
        hp = f"{side}Hand."
        tips = {f: pts[f"{hp}{f}Tip"] for f in ("Thumb", "Index", "Middle", "Ring", "Pinky")}
        lo, hi, _ = model.limits((f"{side}Hand",))
        yaw, opening, yv, ov = hands.hand_values(
            tips, pts[f"{hp}Wrist"], pts[f"{side}Wrist"][:, 2] - neck[:, 2], torso, side=side,
            ranges=hands.HandRanges(
                wrist_yaw_max=float(p["wrist_yaw_max"]), hand_range=(float(lo[0]), float(hi[0])),
                low_scale=float(p["wrist_low_scale"]), percentiles=tuple(p["percentiles"]),
            ),
        )  # fmt: skip
        for vals, ok, what, default in (
            (yaw, yv, "WristYaw", neutral[k, 0]),
            (opening, ov, "Hand", neutral[k, 1]),
        ):
            fallback = "held the last valid value" if ok.any() else f"neutral {default}"
            what_pts = f"{side} hand points for {side}{what}"
            messages.append(_armstage.missing_message(what_pts, int((~ok).sum()), n, fallback))
            cols.append(hold_last(vals, ok, default))
    return np.stack(cols, 1), "seed", messages


_ARM = ("ShoulderPitch", "ShoulderRoll", "ElbowYaw", "ElbowRoll")

_THREADED_FRAMES = 4_000
"""Longer sequences solve the two arms on threads of their own (numpy's array operations release
the GIL: on two cores the arms take about the time of one); shorter ones solve them in turn."""


def _solve_parts(
    pts: _Points,
    model: RobotModel,
    layout: str,
    method: str,
    head_mode: str,
    solver: str,
    times: F64,
    p: dict[str, Any],
) -> tuple[
    dict[Literal["L", "R"], _armstage.ArmResult],
    tuple[F64, list[str | None]],
    tuple[F64, str, list[str | None]],
]:
    """Both arms, the head and the hands; the arms on two threads for long sequences, while
    this thread does the head and the hands. The results are the same either way."""

    def arm(side: Literal["L", "R"]) -> _armstage.ArmResult:
        return _armstage.arm(
            pts[f"{side}Shoulder"], pts[f"{side}Elbow"], pts[f"{side}Wrist"],
            side, model, method, solver, times, p,
        )  # fmt: skip

    sides: tuple[Literal["L"], Literal["R"]] = ("L", "R")
    for name in ("Shoulder", "Elbow", "Wrist"):  # converted here, not raced for on the threads
        for side in sides:
            pts[f"{side}{name}"]
    if times.shape[0] >= _THREADED_FRAMES and stage_threads() > 1:
        with ThreadPoolExecutor(2) as pool:
            jobs = {side: pool.submit(arm, side) for side in sides}
            head_q = _head(pts, model, head_mode, p)
            hands_q = _hands(pts, model, layout, p)
            res = {side: job.result() for side, job in jobs.items()}
    else:
        head_q = _head(pts, model, head_mode, p)
        res = {side: arm(side) for side in sides}
        hands_q = _hands(pts, model, layout, p)
    return res, head_q, hands_q


def retarget(
    seq: KeypointSequence,
    *,
    robot: str = "pepper",
    mirror: bool = False,
    method: str = "closed_form",
    head: str = "3d",
    solver: str = "limit_aware",
    timings: dict[str, float] | None = None,
    params: RetargetParams | None = None,
    **overrides: Any,
) -> JointTrajectory:
    """Map one speaker's body-frame keypoints onto a robot's 14 unit joints.

    Parameters
    ----------
    seq
        Metric 3-D keypoints in the body frame (``frame_id == "body"``: X forward out of the
        chest, Y to the person's left, Z up, origin at the neck), layout ``BODY_25``,
        ``BODY_25+HANDS``, ``MEDIAPIPE_33``, ``MEDIAPIPE_33+HANDS`` or ``COCO_18``; NaN where
        missing.
    robot
        ``"pepper"`` or ``"nao"``.
    mirror
        Mirror imitation (for a robot facing the person): swap left and right keypoints and
        negate the lateral axis. Off: the robot's right arm follows the person's right arm.
    method
        Arm inverse: ``"closed_form"`` (:func:`gesturedata.retarget.arms.arm_angles`) or
        ``"pantilt"`` (Yan et al., :mod:`gesturedata.retarget.pantilt`).
    head
        ``"3d"`` (default: nose relative to the ears, no calibration) or ``"seed"`` (Zabala et al.
        (2022) eqs. 1–2 with per-speaker range conversion); see :mod:`gesturedata.retarget.head`.
        With ``"3d"`` and points lifted from a depth camera (a ``lift_to_3d`` provenance step),
        the angles come from the face points' lateral and vertical offsets only
        (:mod:`gesturedata.retarget.head_depth`), since the ears' depth is unreliable.
    solver
        ``"limit_aware"`` (default: per frame the in-limit arm pose of least weighted upper-arm
        and forearm direction error, :mod:`gesturedata.retarget.limit_aware`) or
        ``"closed_form"`` (each joint clipped on its own, the behaviour before issue 12).
    timings
        A dict to receive the seconds the limit-aware solver spent in the constrained frames,
        per arm (``"L"``, ``"R"``); wall times are kept out of the provenance so that the same
        input always gives the same bytes.
    params
        The tunable parameters
        (:class:`~gesturedata.retarget.retarget_params.RetargetParams`; default its defaults,
        :data:`DEFAULTS`).
    **overrides
        Fields of ``params`` replaced by name (``retarget(seq, velocity_plan=False)``).

    Returns
    -------
    JointTrajectory
        (T, 14) joints :attr:`RobotModel.unit_joints` (rad; hands 0 … 1) within the position
        limits (coupled ones included) and velocity limits, ``clipped`` set where a limit changed
        a value, segments carried over, and a ``"retarget"`` provenance step with every parameter,
        ``clipped_frames`` per joint, ``solver_counts`` (constrained, not converged and fallback
        frames, per arm) and ``shape_error`` per arm
        (:func:`gesturedata.retarget.shape.summary`).

    Notes
    -----
    Missing points never give NaN angles: an arm, the head or a hand value whose points are
    missing (or whose bones are shorter than ``min_bone_m``) holds its last valid value (the
    first valid one at the start); with no valid frame at all it takes the robot's neutral pose.
    Each fallback raises one :class:`~gesturedata.errors.GestureDataWarning` with the count.
    Without hand points (a layout without ``+HANDS``) WristYaw is 0 and hands are half open.

    Raises
    ------
    RetargetError
        For an unknown robot, method, head mapping or parameter, points that are not metric 3-D
        body-frame, or a shoulder that is missing in every frame.
    """
    model = _check(seq, robot, method, head, solver)
    rp = RetargetParams.from_overrides(overrides, params) if overrides else params
    p = (rp or RetargetParams()).as_dict()
    pts = _Points(seq.points, seq.layout, bool(mirror))
    for name in ("LShoulder", "RShoulder"):
        if not finite_rows(pts[name]).any():
            raise RetargetError(
                f"{seq.provenance.file or 'the keypoint sequence'}: {name} is missing in all "
                f"{seq.n_frames} frames, so the arms cannot be retargeted; check the keypoint "
                "source (confidence threshold, speaker choice) or the layout",
                path=seq.provenance.file or None,
                field=name,
            )
    times = np.asarray(seq.times, dtype=np.float64)
    # from a depth camera the ears' depth is unreliable: the head angles use the face points'
    # lateral and vertical offsets only (gesturedata.retarget.head_depth)
    depth_lifted = any(st.get("step") == "lift_to_3d" for st in seq.provenance.steps)
    head_mode = "3d_lateral" if head == "3d" and depth_lifted else head
    res, (head_q, head_w), (hands_q, hands_mode, hands_w) = _solve_parts(
        pts, model, seq.layout, method, head_mode, solver, times, p
    )
    # the warnings about missing points, in a fixed order whichever thread found them
    _armstage.warn_all([*head_w, res["L"].warning, res["R"].warning, *hands_w], stacklevel=2)
    q = np.concatenate(
        [head_q, res["L"].q, hands_q[:, 0:2], res["R"].q, hands_q[:, 2:4]], axis=1
    )  # HeadYaw, HeadPitch, L arm, LWristYaw, LHand, R arm, RWristYaw, RHand
    joints = model.unit_joints
    if not np.isfinite(q).all():
        raise RetargetError(
            "retarget produced non-finite joint values; please report this with the input",
            field="q",
        )
    seg = seq.segments
    q_pos, _ = model.clip(q, joints)
    plans: dict[str, Any] = {}
    if solver == "limit_aware" and p["velocity_plan"]:
        q, plans = _plan_arms(q, res, model, times, seg, p)
    q, clipped = model.enforce_limits(q, times, joints, segments=seg)
    shape_error, solver_counts = {}, {}
    monocular = any(st.get("step") == "monocular_lift" for st in seq.provenance.steps)
    for side, r in res.items():
        cols = [joints.index(f"{side}{j}") for j in _ARM]
        limited = shape.at_limit(q_pos[:, cols], model, side)
        if r.info is not None:
            # the solver placed these joints on a limit: count them as clipped
            cons = np.zeros(q.shape[0], dtype=bool)
            cons[r.valid] = r.info.constrained
            clipped[:, cols] |= cons[:, None] & shape.at_bounds(q_pos[:, cols], model, side)
            solver_counts[side] = {
                "constrained_frames": int(r.info.constrained.sum()),
                "not_converged_frames": r.info.not_converged,
                "fallback_frames": r.info.fallback,
            }
            if timings is not None:
                timings[side] = float(r.info.constrained_s)
        v = r.valid
        q_v, pos_v = q[v][:, cols], q_pos[v][:, cols]
        e_pos = shape.arm_errors_deg(pos_v, r.u_t, r.f_t, model, side)
        e_fin = e_pos
        moved = np.any(q_v != pos_v, axis=1)  # frames the velocity limits changed
        if moved.any():
            e_mov = shape.arm_errors_deg(q_v[moved], r.u_t[moved], r.f_t[moved], model, side)
            e_fin = (e_pos[0].copy(), e_pos[1].copy())
            e_fin[0][moved], e_fin[1][moved] = e_mov
        shape_error[side] = shape.summary(e_fin, e_pos, limited[v], int((~v).sum()))
        if side in plans:
            shape_error[side]["velocity_windows"] = len(plans[side].windows)
        if monocular:
            # the arm's 3-D shape came from one camera's image (MediaPipe image landmarks)
            shape_error[side]["depth"] = "monocular"
    counts = {j: int(clipped[:, i].sum()) for i, j in enumerate(joints)}
    prov = seq.provenance.with_step(
        "retarget",
        robot=model.name,
        mirror=bool(mirror),
        method=method,
        head=head,
        head_points=(
            "lateral and vertical offsets of the face points (depth-camera points)"
            if head_mode == "3d_lateral"
            else "3-D"
        ),
        solver=solver,
        hands=hands_mode,
        **{k: (list(v) if isinstance(v, tuple) else v) for k, v in p.items()},
        clipped_frames=counts,
        solver_counts=solver_counts,
        shape_error=shape_error,
    )
    return JointTrajectory(
        times=times.copy(),
        q=q,
        joints=joints,
        robot=model.name,
        start_ns=seq.start_ns,
        segments=None if seg is None else np.asarray(seg, dtype=np.int32).copy(),
        clipped=clipped,
        provenance=prov,
    )
