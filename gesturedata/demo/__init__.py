"""Demo recordings: synthetic speakers making beat gestures, written the way real tools write them.

``write_demo(out_dir)`` writes, deterministically (same seed, byte-identical files):

- ``speaker_a.mcap``: ROS 2 MCAP with ``/openpose/human_list`` (``OpenPoseHumanList``, 30 Hz),
  ``/camera/aligned_depth_to_color/image_raw/compressedDepth`` (``CompressedImage``, 15 Hz) and
  ``/camera/color/camera_info`` (1 Hz); with duplicate and out-of-order stamps;
- ``speaker_b.bag``: ROS 1 bag of a second speaker, depth as raw ``sensor_msgs/Image`` 16UC1 on
  ``/camera/aligned_depth_to_color/image_raw``;
- ``speaker_c_openpose/`` and ``speaker_d_openpose/``: OpenPose ``--write_json`` folders (2-D
  pixels and 3-D metres) of a third and a fourth speaker at 30 fps (two speakers per capture
  pipeline, so that a held-out speaker is never the only one of their pipeline);
- ``robot_joint_states.mcap``: a Pepper's ``/joint_states`` (17 joints, 50 Hz);
- ``demo_manifest.json``: seed, hashes, counts and where every fault falls.

Speaker files carry missed detections, jitter, low-confidence hands, a second person crossing
the background, and dropped frames (:mod:`gesturedata.demo.faults`). The truth behind them is
public: :func:`true_keypoints` and :func:`demo_observations` recompute exactly what was written.
"""

from __future__ import annotations

from gesturedata.demo._writer import (
    DEMO_FILES,
    DEPTH_HZ,
    JOINT_STATES_HZ,
    KEYPOINT_HZ,
    MANIFEST_NAME,
    QUESTIONNAIRE_NAME,
    demo_observations,
    missing_files,
    true_keypoints,
    write_demo,
)
from gesturedata.demo.camera import camera_info
from gesturedata.demo.speaker import DEMO_SPEAKERS, SpeakerMotion, demo_speaker

__all__ = [
    "DEMO_FILES",
    "DEMO_SPEAKERS",
    "DEPTH_HZ",
    "JOINT_STATES_HZ",
    "KEYPOINT_HZ",
    "MANIFEST_NAME",
    "QUESTIONNAIRE_NAME",
    "SpeakerMotion",
    "camera_info",
    "demo_observations",
    "demo_speaker",
    "missing_files",
    "true_keypoints",
    "write_demo",
]
