"""Audits: rerun ``.rrd`` recordings a reviewer opens to see what the person did and what the
robot will do, side by side.

:func:`write_audit` takes a dataset folder or a recording and writes the human 3-D skeleton
(confidence as colour, hands included), the robot's forward-kinematics stick figure beside it,
one time-series panel per joint group with the joint limits, clipping markers and unit
boundaries, and for raw 2-D recordings the image-space skeletons; timelines ``time`` (s) and
``frame``; an explicit blueprint derived from the data. The logging functions take the
:class:`rerun.RecordingStream` to write to (no global rerun state) and log columnar
(``send_columns``), so long recordings log quickly.
"""

from __future__ import annotations

from gesturedata.audit.joints import joint_groups, log_joint_series
from gesturedata.audit.skeleton import (
    SkeletonStyle,
    log_skeleton_2d,
    log_skeleton_3d,
    robot_skeleton,
)
from gesturedata.audit.write import (
    AuditItem,
    audit_blueprint,
    log_recording,
    write_audit,
    write_items,
)

__all__ = [
    "AuditItem",
    "SkeletonStyle",
    "audit_blueprint",
    "joint_groups",
    "log_joint_series",
    "log_recording",
    "log_skeleton_2d",
    "log_skeleton_3d",
    "robot_skeleton",
    "write_audit",
    "write_items",
]
