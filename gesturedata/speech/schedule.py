"""From chosen gestures and word timings to continuous joint motion (Ng-Thow-Hing et al.
(2010), section IV-D).

Every stroke starts on the first word boundary of its span and lasts at least to the end of its
last word (longer when the lexeme needs it and the next stroke leaves room). The style of the
span's first word draws α uniformly from its range ([0.6, 1] excited, [0.3, 0.7] neutral,
[0, 0.4] calm) and sets the style parameters of eq. 3 as linear functions of α:

====================  ==========================  ===============================================
parameter             function of α               effect
====================  ==========================  ===============================================
amplitude A           0.7 + 0.5 α                 scales the stroke's offsets from the rest pose
frequency F           0.6 + 0.8 α                 repetitions per second, preparation speed
tension T             0.5 − α                     tight strokes when calm, round when excited
continuity C          0.4 (α − 0.5)               sharper (−) or bulging (+) corners at keys
bias B                0.4 (α − 0.5)               undershoot (−) or overshoot (+) into a key
====================  ==========================  ===============================================

α also perturbs the stroke's first key by Gaussian offsets of 0.04 α rad per joint. Preparation
moves from wherever the arms are to the stroke's first key just before the word; strokes close in
time blend (the spline runs from one into the next); after a pause longer than ``retract_gap_s``
and at the end the arms retract to rest. All keys go into one TCB spline per joint. The head looks
at the centroid of the active hands (forward kinematics), fading in and out around each gesture.

References
----------
Ng-Thow-Hing et al. (2010), "Synchronized gesture and speech production for humanoid robots",
section IV-D, eq. 3.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from gesturedata.robots import get_robot
from gesturedata.speech.lexicon import LEXICON, REST
from gesturedata.speech.tcb import tcb_evaluate
from gesturedata.types import F64

__all__ = ["STYLE_RANGES", "GestureSpan", "StyleParams", "render", "style_params"]

STYLE_RANGES: dict[str, tuple[float, float]] = {
    "excited": (0.6, 1.0),
    "neutral": (0.3, 0.7),
    "calm": (0.0, 0.4),
}
_HANDS = ("LHand", "RHand")
_MIN_PREP_S = 0.25
_RETRACT_S = 0.6
_FADE_S = 0.3


@dataclass(frozen=True)
class StyleParams:
    """Eq. 3's style parameters of one gesture, from α."""

    alpha: float
    amplitude: float
    frequency: float
    tension: float
    continuity: float
    bias: float


def style_params(style: str, rng: np.random.Generator) -> StyleParams:
    """Draw α uniformly from the style's range and map it to the parameters (module table)."""
    lo, hi = STYLE_RANGES[style]
    a = float(rng.uniform(lo, hi))
    return StyleParams(
        alpha=a,
        amplitude=0.7 + 0.5 * a,
        frequency=0.6 + 0.8 * a,
        tension=0.5 - a,
        continuity=0.4 * (a - 0.5),
        bias=0.4 * (a - 0.5),
    )


@dataclass(frozen=True)
class GestureSpan:
    """One performed gesture.

    Attributes
    ----------
    gtype, lexeme
        Gesture type and template name.
    first_word, last_word
        Word indices spanned (inclusive).
    prep_start_s, stroke_start_s, stroke_end_s
        Times, s: preparation begins, stroke begins (a word boundary), stroke ends.
    hands
        ``"left"``, ``"right"`` or ``"both"``.
    style
        Style parameters used.
    """

    gtype: str
    lexeme: str
    first_word: int
    last_word: int
    prep_start_s: float
    stroke_start_s: float
    stroke_end_s: float
    hands: str
    style: StyleParams


def _pose_vector(pose: dict[str, float], joints: tuple[str, ...], rest: F64, amp: float) -> F64:
    v = rest.copy()
    for j, name in enumerate(joints):
        if name in pose:
            target = pose[name]
            v[j] = target if name in _HANDS else rest[j] + amp * (target - rest[j])
    return v


def _stroke(tpl_name: str, d: float, sp: StyleParams) -> list[tuple[float, dict[str, float]]]:
    tpl = LEXICON[tpl_name]
    if not tpl.cycle:
        return [(ph * d, pose) for ph, pose in tpl.keys]
    n = max(1, round(tpl.cycles_per_s * sp.frequency * d))
    seq = [tpl.keys[0][1], *(list(tpl.cycle) * n), tpl.keys[-1][1]]
    return [(d * i / (len(seq) - 1), pose) for i, pose in enumerate(seq)]


def render(
    chosen: list[tuple[str, str, int, int, str]],
    starts: F64,
    ends: F64,
    *,
    rate_hz: float,
    joints: tuple[str, ...],
    rng: np.random.Generator,
    retract_gap_s: float = 1.2,
    tail_s: float = 0.8,
) -> tuple[F64, F64, list[GestureSpan], dict[str, F64]]:
    """Key frames of all gestures and their TCB interpolation at ``rate_hz``.

    Parameters
    ----------
    chosen
        (type, lexeme, first word, last word, style) per gesture, in word order, no ``none``.
    starts, ends
        (W,) word start and end times, s.
    rate_hz
        Output frame rate, Hz.
    joints
        Joint order of the output (names of :data:`REST`).
    rng
        Draws α per gesture and the start perturbations.
    retract_gap_s
        Idle time after which the arms go back to rest between gestures, s.
    tail_s
        Time after the last word (or stroke) at which the motion ends at rest, s.

    Returns
    -------
    times, q, spans, keys
        (T,) s; (T, J) joint values before limits and head control; the gestures performed;
        the key frames (``times`` (K,), ``values`` (K, J), ``tension``, ``continuity``, ``bias``).
    """
    rest = np.array([REST[j] for j in joints])
    kt: list[float] = [0.0]
    kv: list[F64] = [rest]
    tcb: list[tuple[float, float, float]] = [(0.0, 0.0, 0.0)]
    spans: list[GestureSpan] = []
    last_t, at_rest = 0.0, True
    for n, (gtype, lexeme, first, last, style) in enumerate(chosen):
        sp = style_params(style, rng)
        tpl = LEXICON[lexeme]
        t0 = float(starts[first])
        nxt = float(starts[chosen[n + 1][2]]) if n + 1 < len(chosen) else np.inf
        d = max(float(ends[last]) - t0, tpl.min_stroke_s)
        d = max(min(d, nxt - t0 - _MIN_PREP_S), 0.2)
        prep = max(last_t + 0.02, t0 - 0.5 / sp.frequency)
        if not at_rest and prep - last_t > retract_gap_s:
            kt.append(last_t + _RETRACT_S)
            kv.append(rest)
            tcb.append((0.0, 0.0, 0.0))
            at_rest = True
        if at_rest and prep > kt[-1] + 0.05:
            kt.append(prep)
            kv.append(rest)
            tcb.append((0.0, 0.0, 0.0))
        for k, (dt, pose) in enumerate(_stroke(lexeme, d, sp)):
            v = _pose_vector(pose, joints, rest, sp.amplitude)
            if k == 0:
                named = np.array([j in pose and j not in _HANDS for j in joints])
                v = v + named * rng.normal(0.0, 0.04 * sp.alpha, v.shape)
            if t0 + dt > kt[-1] + 1e-3:
                kt.append(t0 + dt)
                kv.append(v)
                tcb.append((sp.tension, sp.continuity, sp.bias))
        last_t, at_rest = t0 + d, False
        spans.append(GestureSpan(gtype, lexeme, first, last, prep, t0, t0 + d, tpl.hands, sp))
    end = max(float(ends[-1]), last_t) + tail_s
    if not at_rest:
        kt.append(min(last_t + _RETRACT_S, end - 0.05))
        kv.append(rest)
        tcb.append((0.0, 0.0, 0.0))
    kt.append(end)
    kv.append(rest)
    tcb.append((0.0, 0.0, 0.0))
    key_t = np.asarray(kt)
    key_v = np.stack(kv)
    par = np.asarray(tcb)
    times = np.arange(int(np.floor(end * rate_hz)) + 1, dtype=np.float64) / rate_hz
    q = tcb_evaluate(key_t, key_v, times, par[:, 0], par[:, 1], par[:, 2])
    keys = {
        "times": key_t,
        "values": key_v,
        "tension": par[:, 0],
        "continuity": par[:, 1],
        "bias": par[:, 2],
    }
    return times, q, spans, keys


def look_at_hands(
    times: F64, q: F64, joints: tuple[str, ...], spans: list[GestureSpan], robot: str
) -> F64:
    """Set HeadYaw and HeadPitch to look at the centroid of each gesture's active hands.

    Parameters
    ----------
    times
        (T,) s.
    q
        (T, J) joint values including ``HeadYaw`` and ``HeadPitch``.
    joints, robot
        Column names and robot (forward kinematics, neck origin).
    spans
        Gestures with their hands and times.

    Returns
    -------
    ndarray
        (T, J) copy with the head columns replaced; outside gestures the head is at rest, with a
        fade of 0.3 s in and out.
    """
    model = get_robot(robot)
    fk = model.forward_kinematics(q, joints)
    neck = np.asarray(model.spec("HeadYaw").xyz, dtype=np.float64)
    out = q.copy()
    yaw_i, pitch_i = joints.index("HeadYaw"), joints.index("HeadPitch")
    weight = np.zeros(times.shape[0])
    target = np.zeros((times.shape[0], 3))
    for s in spans:
        pts = {"left": [fk["LHand"]], "right": [fk["RHand"]]}.get(
            s.hands, [fk["LHand"], fk["RHand"]]
        )
        centroid = np.mean(pts, axis=0)
        w = np.interp(
            times,
            [s.prep_start_s, s.prep_start_s + _FADE_S, s.stroke_end_s, s.stroke_end_s + _FADE_S],
            [0.0, 1.0, 1.0, 0.0],
            left=0.0,
            right=0.0,
        )
        take = w > weight
        target[take] = centroid[take]
        weight = np.maximum(weight, w)
    d = target - neck
    yaw = np.arctan2(d[:, 1], d[:, 0])
    pitch = np.arctan2(-d[:, 2], np.hypot(d[:, 0], d[:, 1]))
    out[:, yaw_i] = weight * yaw + (1 - weight) * REST["HeadYaw"]
    out[:, pitch_i] = weight * pitch + (1 - weight) * REST["HeadPitch"]
    return out
