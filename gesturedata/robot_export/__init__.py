"""Robot exports: a dataset (converted or generated) or a trajectory, to what a robot plays.

Formats
-------
``qianim``
    Choregraphe / QiSDK timeline animations, one ``.qianim`` per unit sequence (default) or per
    recording, in a folder with ``export.json`` (:func:`export_qianim`).
``ros2``
    An MCAP file (ROS 2 CDR): ``trajectory_msgs/msg/JointTrajectory`` per unit sequence and
    ``sensor_msgs/msg/JointState`` at the data's rate (:func:`export_ros2`).
``ros1``
    The same as a ROS 1 bag (:func:`export_ros1`).
``naoqi``
    A Python script calling ``ALMotion.angleInterpolation`` and the same data as JSON
    (:func:`export_naoqi`).

Every export clips values beyond the robot's joint limits and slows steps beyond its velocity
limits, counts them per joint (a :class:`~gesturedata.errors.GestureDataWarning` says how many,
never silently), and records in its metadata the robot, the data's rate (Hz) and the source
(path and content sha256). A dataset of another robot than the one asked for is refused. See
docs/export.md.

Public names: ``ROBOT_FORMATS``, ``PER``, ``ExportResult``, ``ExportSource``, ``load_source``,
``export_robot``, ``export_qianim``, ``export_ros2``, ``export_ros1``, ``export_naoqi``,
``auto_tangents``.
"""

from __future__ import annotations

from pathlib import Path

from gesturedata.dataset.folder import Dataset
from gesturedata.errors import DatasetError
from gesturedata.robot_export._meta import ExportResult
from gesturedata.robot_export._naoqi import export_naoqi
from gesturedata.robot_export._qianim import auto_tangents, export_qianim
from gesturedata.robot_export._ros import export_ros1, export_ros2
from gesturedata.robot_export._source import PER, ExportSource, load_source

__all__ = [
    "PER",
    "ROBOT_FORMATS",
    "ExportResult",
    "ExportSource",
    "auto_tangents",
    "export_naoqi",
    "export_qianim",
    "export_robot",
    "export_ros1",
    "export_ros2",
    "load_source",
]

ROBOT_FORMATS: tuple[str, ...] = ("qianim", "ros2", "ros1", "naoqi")
"""The robot export formats, as ``gesturedata export --to`` names them."""


def export_robot(
    fmt: str,
    source: str | Path | Dataset | ExportSource,
    out: str | Path,
    *,
    robot: str | None = None,
    per: str = "sequence",
    fps: int | None = None,
    force: bool = False,
) -> ExportResult:
    """Write one robot export (the function ``gesturedata export --to FMT`` calls).

    Parameters
    ----------
    fmt
        One of :data:`ROBOT_FORMATS`.
    source
        Dataset folder, trajectory parquet, a :class:`Dataset`, or an :class:`ExportSource`.
    out
        Folder (qianim), ``.mcap`` (ros2), ``.bag`` (ros1) or ``.py`` (naoqi) to write.
    robot
        Export target (None: the data's robot); another robot's data is refused.
    per
        qianim and naoqi: one animation per unit sequence (``"sequence"``) or ``"recording"``;
        the ROS exports always hold one trajectory message per unit sequence.
    fps
        qianim: the animations' frame rate (default: the data's rate when whole, else 25).
    force
        qianim: replace an existing folder (the files of the other formats are replaced; the
        CLI refuses an existing output without ``--force``).

    Returns
    -------
    ExportResult
        What was written.
    """
    if fmt not in ROBOT_FORMATS:
        raise DatasetError(
            f"unknown robot export format {fmt!r}; known: {', '.join(ROBOT_FORMATS)}",
            field="to",
            value=fmt,
        )
    src = source if isinstance(source, ExportSource) else load_source(source, robot=robot)
    if fmt == "qianim":
        return export_qianim(src, out, per=per, fps=fps, force=force)
    if fmt == "ros2":
        return export_ros2(src, out)
    if fmt == "ros1":
        return export_ros1(src, out)
    return export_naoqi(src, out, per=per)
