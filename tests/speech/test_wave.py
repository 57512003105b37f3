"""The text-driven "wave" on "goodbye" is a lateral wave, checked through forward kinematics.

A listener facing the robot sees a wave when the raised hand swings side to side: along the
robot's y axis (left-right in the torso frame), not along x (towards and away from the listener).
The palm's normal is calibrated from the rest posture, where Pepper's palms face the thighs
(the right palm towards +y): that hand-frame direction must point to the listener (+x) while
waving.
"""

from __future__ import annotations

import numpy as np

from gesturedata.robots import get_robot
from gesturedata.speech import speak
from gesturedata.speech.lexicon import REST

LATERAL_OVER_FORWARD = 3.0
"""Over the whole stroke (the hand settling into the raised pose included), the hand's
side-to-side excursion is at least this many times its excursion along x."""
SWING_LATERAL_OVER_FORWARD = 10.0
"""Between the first and the last side-to-side reversal (the swing itself), at least this."""

ARM = ("RShoulderPitch", "RShoulderRoll", "RElbowYaw", "RElbowRoll", "RWristYaw")


def test_goodbye_wave_swings_the_raised_hand_sideways_with_the_palm_to_the_listener() -> None:
    res = speak("Goodbye!", expressivity=1.0, seed=0)
    waves = [s for s in res.spans if s.lexeme == "wave"]
    assert len(waves) == 1
    wave = waves[0]
    traj = res.trajectory
    model = get_robot("pepper")
    stroke = (traj.times >= wave.stroke_start_s) & (traj.times <= wave.stroke_end_s)
    assert stroke.sum() >= 10
    poses = model.link_poses(traj.q[stroke], traj.joints)
    hand = poses["RHand"][1]
    elbow = poses["RElbow"][1]
    shoulder = poses["RShoulder"][1]
    dx, dy = np.ptp(hand[:, 0]), np.ptp(hand[:, 1])
    assert dy >= 0.08, f"the hand swings only {dy * 100:.1f} cm sideways"
    assert dy >= LATERAL_OVER_FORWARD * dx, (dx, dy)
    # raised: the hand above the shoulder, the forearm upright, the elbow out to the side
    assert np.all(hand[:, 2] > shoulder[:, 2] + 0.05)
    fore = hand - elbow
    upright = fore[:, 2] / np.linalg.norm(fore, axis=1)
    assert np.median(upright) > 0.85
    assert np.all(elbow[:, 1] < shoulder[:, 1])  # the right elbow is right of the shoulder
    # the palm: its hand-frame normal from the rest posture (palm to the thigh, +y for the right
    # hand), carried into the waving poses, faces forward
    rest = np.array([[REST[j] for j in ARM]])
    rot_rest = model.link_poses(rest, ARM)["RHand"][0][0]
    normal_in_hand = rot_rest.T @ np.array([0.0, 1.0, 0.0])
    palm = poses["RHand"][0] @ normal_in_hand
    assert np.median(palm[:, 0]) > 0.8, np.round(np.median(palm, axis=0), 2)
    # and the swing is a repeated one (several side-to-side reversals), within the limits
    vy = np.diff(hand[:, 1])
    turns = np.flatnonzero(np.sign(vy[1:]) * np.sign(vy[:-1]) < 0) + 1
    assert turns.size >= 2
    swing = hand[turns[0] : turns[-1] + 1]
    sdx, sdy = np.ptp(swing[:, 0]), np.ptp(swing[:, 1])
    assert sdy >= 0.08 and sdy >= SWING_LATERAL_OVER_FORWARD * sdx, (sdx, sdy)
    lo, hi, _ = model.limits(traj.joints)
    assert np.all(traj.q >= lo - 1e-9) and np.all(traj.q <= hi + 1e-9)
