"""The project's own copies of the public keypoint message layouts, and typestores holding them.

Field layouts (facts, from the public packages ``openpose_ros_msgs`` of the ROS 1 ``openpose_ros``
wrapper and ROS4HRI's ``hri_msgs``), used when a recording does not embed its definitions (rosbag2
sqlite3 files before Iron) and by the demo writer. Definitions embedded in a file win when present.
"""

from __future__ import annotations

from functools import cache
from typing import Any, Literal

from rosbags.typesys import Stores, get_types_from_msg, get_typestore
from rosbags.typesys.base import TypesysError

__all__ = ["MESSAGE_DEFINITIONS", "OPENPOSE_HUMAN_LIST", "SKELETON_2D", "store_for", "typestore"]

OPENPOSE_HUMAN_LIST = "openpose_ros_msgs/msg/OpenPoseHumanList"
SKELETON_2D = "hri_msgs/msg/Skeleton2D"

# type name -> .msg text (field order matters: it is the wire order)
MESSAGE_DEFINITIONS: dict[str, str] = {
    "openpose_ros_msgs/msg/PointWithProb": "float64 x\nfloat64 y\nfloat64 prob\n",
    "openpose_ros_msgs/msg/BoundingBox": "float64 x\nfloat64 y\nfloat64 width\nfloat64 height\n",
    "openpose_ros_msgs/msg/OpenPoseHuman": (
        "int32 num_body_key_points_with_non_zero_prob\n"
        "int32 num_face_key_points_with_non_zero_prob\n"
        "int32 num_right_hand_key_points_with_non_zero_prob\n"
        "int32 num_left_hand_key_points_with_non_zero_prob\n"
        "openpose_ros_msgs/BoundingBox body_bounding_box\n"
        "openpose_ros_msgs/BoundingBox face_bounding_box\n"
        "openpose_ros_msgs/PointWithProb[25] body_key_points_with_prob\n"
        "openpose_ros_msgs/PointWithProb[70] face_key_points_with_prob\n"
        "openpose_ros_msgs/PointWithProb[21] right_hand_key_points_with_prob\n"
        "openpose_ros_msgs/PointWithProb[21] left_hand_key_points_with_prob\n"
    ),
    OPENPOSE_HUMAN_LIST: (
        "std_msgs/Header header\n"
        "std_msgs/Header image_header\n"
        "int32 num_humans\n"
        "openpose_ros_msgs/OpenPoseHuman[] human_list\n"
    ),
    "hri_msgs/msg/NormalizedPointOfInterest2D": "float32 x\nfloat32 y\nfloat32 c\n",
    SKELETON_2D: (
        "std_msgs/Header header\n"
        "uint8 NOSE=0\nuint8 NECK=1\nuint8 RIGHT_SHOULDER=2\nuint8 RIGHT_ELBOW=3\n"
        "uint8 RIGHT_WRIST=4\nuint8 LEFT_SHOULDER=5\nuint8 LEFT_ELBOW=6\nuint8 LEFT_WRIST=7\n"
        "uint8 RIGHT_HIP=8\nuint8 RIGHT_KNEE=9\nuint8 RIGHT_ANKLE=10\nuint8 LEFT_HIP=11\n"
        "uint8 LEFT_KNEE=12\nuint8 LEFT_ANKLE=13\nuint8 LEFT_EYE=14\nuint8 RIGHT_EYE=15\n"
        "uint8 LEFT_EAR=16\nuint8 RIGHT_EAR=17\n"
        "hri_msgs/NormalizedPointOfInterest2D[18] skeleton\n"
    ),
}


@cache
def typestore(ros: Literal[1, 2] = 2) -> Any:
    """A rosbags typestore with the standard ROS types and the keypoint types above.

    Parameters
    ----------
    ros
        1 for ROS 1 (Noetic) serialisation, 2 for ROS 2 (Humble) CDR.
    """
    store = get_typestore(Stores.ROS1_NOETIC if ros == 1 else Stores.ROS2_HUMBLE)
    types: dict[str, Any] = {}
    for name, text in MESSAGE_DEFINITIONS.items():
        types.update(get_types_from_msg(text, name))
    store.register(types)
    return store


def store_for(msgdef: str, msgtype: str, ros: int) -> Any:
    """A typestore holding ``msgdef`` (a ROS message definition) as ``msgtype``, or the
    project's own store when the text is empty or does not parse."""
    if msgdef:
        store = get_typestore(Stores.EMPTY)
        try:
            store.register(get_types_from_msg(msgdef, msgtype))
        except (TypesysError, ValueError, KeyError, IndexError, RecursionError):
            return typestore(ros)
        return store
    return typestore(ros)
