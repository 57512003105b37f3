"""Recognition: gesture segmentation and few-shot recognition with localist attractor networks.

The stage of Yan et al. (2012): a velocity segmenter with thresholds relative to each recording's
rest level finds where gestures start and stop (:mod:`~gesturedata.recognition.segment`,
:mod:`~gesturedata.recognition.motion`; whole keypoint recordings by wrist speed:
:mod:`~gesturedata.recognition.recording`), each segment of the arm joints (the pan-tilt inverse
kinematics, :mod:`gesturedata.retarget.pantilt`) becomes the first ``M`` FFT coefficients per
joint (:mod:`~gesturedata.recognition.features`), and a localist attractor network with one
attractor per class centre of the demonstrations labels it or answers "unknown"
(:mod:`~gesturedata.recognition.lan`). Nearest centroid and k-nearest neighbours on the same
features are the baseline (:mod:`~gesturedata.recognition.baseline`).

Public names: ``Segment``, ``SegmentParams``, ``segment_motion``, ``segment_speeds``,
``segment_trajectory``, ``segment_keypoints``,
``joint_speeds``, ``moving_segments``, ``ARM_JOINTS``, ``fft_features``, ``segment_features``,
``LanResult``, ``LanStep``, ``lan_step``, ``run_lan``.
"""

from __future__ import annotations

from gesturedata.recognition.features import fft_features, segment_features
from gesturedata.recognition.lan import LanResult, LanStep, lan_step, run_lan
from gesturedata.recognition.motion import SegmentParams
from gesturedata.recognition.segment import (
    ARM_JOINTS,
    Segment,
    joint_speeds,
    moving_segments,
    segment_keypoints,
    segment_motion,
    segment_speeds,
    segment_trajectory,
)

__all__ = [
    "ARM_JOINTS",
    "LanResult",
    "LanStep",
    "Segment",
    "SegmentParams",
    "fft_features",
    "joint_speeds",
    "lan_step",
    "moving_segments",
    "run_lan",
    "segment_features",
    "segment_keypoints",
    "segment_motion",
    "segment_speeds",
    "segment_trajectory",
]
