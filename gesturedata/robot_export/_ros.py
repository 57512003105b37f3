"""ROS exports: a ROS 2 MCAP file (CDR) or a ROS 1 bag, with the standard message types.

Topics
------
``/joint_trajectory`` (``trajectory_msgs/msg/JointTrajectory``)
    One message per unit sequence, stamped (header and log time) at the sequence's first frame:
    ``joint_names``, and one point per frame with ``positions`` (rad; hands 0 … 1),
    ``velocities`` (rad/s; hands 1/s: central differences inside the sequence, one-sided at its
    ends) and ``time_from_start`` (s from the sequence's first frame); no accelerations or efforts.
``/joint_states`` (``sensor_msgs/msg/JointState``)
    One message per frame at the data's rate: ``name``, ``position``, ``velocity`` (the same
    values as the trajectory points), no effort.
``/gesturedata/export`` (``std_msgs/msg/String``, latched in ROS 1)
    One message at the start: the export's metadata as JSON (robot, rate, source path and hash,
    the limits' changes, the sequences). The MCAP file also holds it as a metadata record
    ``gesturedata.export`` (``{"json": ...}``).

Time line: recordings one after another, :data:`GAP_S` apart, from the first recording's start
time (``start_ns``; 0 when unknown, as for generated data). Messages are written in time order.
The ROS 2 messages are serialised with rosbags' ROS 2 Humble definitions as CDR (``ros2msg``
schemas with their dependencies, as rosbag2 writes them); the ROS 1 bag with its Noetic
definitions (ROS 1 serialisation, md5sums and definitions in the connection records).
"""

from __future__ import annotations

import json
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import Any, TypeVar

import numpy as np
from mcap.writer import CompressionType, Writer
from rosbags.rosbag1 import Writer as Bag1Writer
from rosbags.typesys import Stores, get_typestore

from gesturedata.robot_export._meta import ExportResult, limited_pieces, metadata
from gesturedata.robot_export._source import ExportSource, Piece, load_source
from gesturedata.types import F64
from gesturedata.util.files import atomic_file
from gesturedata.util.ros2_mcap import add_ros2_messages

__all__ = [
    "GAP_S",
    "INFO_TOPIC",
    "JOINT_STATES_TOPIC",
    "TRAJECTORY_TOPIC",
    "export_ros1",
    "export_ros2",
]

_F = TypeVar("_F", bound=Callable[..., ExportResult])

JOINT_STATES_TOPIC = "/joint_states"
TRAJECTORY_TOPIC = "/joint_trajectory"
INFO_TOPIC = "/gesturedata/export"
GAP_S = 1.0
"""Pause between consecutive recordings on the export's time line, s."""
_TRAJ = "trajectory_msgs/msg/JointTrajectory"
_STATE = "sensor_msgs/msg/JointState"
_STRING = "std_msgs/msg/String"
_LIBRARY = "gesturedata robot_export"


@dataclass(frozen=True)
class _Msg:
    log_ns: int
    order: int  # at equal times: info, trajectory, then joint state
    topic: str
    msgtype: str
    msg: Any


def _velocities(times: F64, q: F64) -> F64:
    if q.shape[0] < 2:
        return np.zeros_like(q)
    return np.gradient(q, times, axis=0)


def _time(store: Any, ns: int, kind: str) -> Any:
    cls = store.types[f"builtin_interfaces/msg/{kind}"]
    return cls(sec=int(ns // 10**9), nanosec=int(ns % 10**9))


def _header(store: Any, ros: int, ns: int, seq: int) -> Any:
    hdr = store.types["std_msgs/msg/Header"]
    if ros == 1:
        return hdr(seq=seq, stamp=_time(store, ns, "Time"), frame_id="")
    return hdr(stamp=_time(store, ns, "Time"), frame_id="")


def _messages(src: ExportSource, parts: list[Piece], info: str, store: Any, ros: int) -> list[_Msg]:
    origin = int(src.recordings[0].start_ns)
    offsets: dict[str, float] = {}
    cursor = 0.0
    for rec in src.recordings:
        offsets[rec.name] = cursor - float(rec.times_s[0])
        cursor += float(rec.times_s[-1] - rec.times_s[0]) + GAP_S
    types = store.types
    point = types["trajectory_msgs/msg/JointTrajectoryPoint"]
    empty = np.zeros(0, dtype=np.float64)
    names = list(src.joints)
    out = [_Msg(origin, 0, INFO_TOPIC, _STRING, types[_STRING](data=info))]
    n_state = 0
    for n_traj, p in enumerate(parts):
        stamps = origin + np.rint((p.times_s + offsets[p.recording]) * 1e9).astype(np.int64)
        vel = _velocities(p.times_s, p.q)
        rel = stamps - stamps[0]
        points = [
            point(
                positions=p.q[k].copy(),
                velocities=vel[k].copy(),
                accelerations=empty,
                effort=empty,
                time_from_start=_time(store, int(rel[k]), "Duration"),
            )
            for k in range(p.q.shape[0])
        ]
        traj = types[_TRAJ](
            header=_header(store, ros, int(stamps[0]), n_traj), joint_names=names, points=points
        )
        out.append(_Msg(int(stamps[0]), 1, TRAJECTORY_TOPIC, _TRAJ, traj))
        for k in range(p.q.shape[0]):
            state = types[_STATE](
                header=_header(store, ros, int(stamps[k]), n_state),
                name=names,
                position=p.q[k].copy(),
                velocity=vel[k].copy(),
                effort=empty,
            )
            out.append(_Msg(int(stamps[k]), 2, JOINT_STATES_TOPIC, _STATE, state))
            n_state += 1
    out.sort(key=lambda m: (m.log_ns, m.order))
    return out


def _prepare(
    source: str | Path | ExportSource, robot: str | None, fmt: str
) -> tuple[ExportSource, list[Piece], dict[str, Any]]:
    src = source if isinstance(source, ExportSource) else load_source(source, robot=robot)
    parts, counts = limited_pieces(src, "sequence", fmt)
    items = [
        {
            "recording": p.recording,
            "segment": p.segment,
            "frames": int(p.times_s.shape[0]),
            "start_s": round(float(p.times_s[0]), 6),
            "duration_s": round(float(p.times_s[-1] - p.times_s[0]), 6),
        }
        for p in parts
    ]
    meta = metadata(fmt, src, "sequence", counts, items)
    meta["topics"] = {
        "joint_trajectory": TRAJECTORY_TOPIC,
        "joint_states": JOINT_STATES_TOPIC,
        "export": INFO_TOPIC,
    }
    meta["recording_gap_s"] = GAP_S
    meta["start_ns"] = int(src.recordings[0].start_ns)
    return src, parts, meta


def _result(
    fmt: str, out: Path, src: ExportSource, parts: list[Piece], meta: dict[str, Any]
) -> ExportResult:
    return ExportResult(
        fmt,
        out,
        (out,),
        src.robot,
        src.rate_hz,
        "sequence",
        len(parts),
        sum(int(p.times_s.shape[0]) for p in parts),
        meta["limits"],
        meta,
    )


def _write_mcap(out: Path, msgs: list[_Msg], store: Any, info: str) -> None:
    """``msgs`` as a ``ros2`` profile MCAP (CDR, ``ros2msg`` schemas, zstd chunks) with the
    export's metadata record, written atomically to ``out``."""
    with atomic_file(out) as tmp, tmp.open("wb") as fh:
        writer = Writer(fh, chunk_size=1 << 20, compression=CompressionType.ZSTD)
        writer.start(profile="ros2", library=_LIBRARY)
        writer.add_metadata("gesturedata.export", {"json": info})
        add_ros2_messages(writer, msgs, store)
        writer.finish()  # type: ignore[no-untyped-call]  # mcap's writer lacks annotations


def _write_bag1(out: Path, msgs: list[_Msg], store: Any, info: str) -> None:
    """``msgs`` as a ROS 1 bag (format 2.0, uncompressed chunks; the info topic latched),
    written atomically to ``out`` (``info`` travels in its message)."""
    with atomic_file(out) as tmp:
        tmp.unlink()  # rosbags creates the file itself and refuses an existing one
        writer = Bag1Writer(tmp)
        with writer:
            conns: dict[str, Any] = {}
            for m in msgs:
                if m.topic not in conns:
                    conns[m.topic] = writer.add_connection(
                        m.topic,
                        m.msgtype,
                        typestore=store,
                        callerid="/gesturedata_export",
                        latching=1 if m.topic == INFO_TOPIC else None,
                    )
                writer.write(conns[m.topic], m.log_ns, store.serialize_ros1(m.msg, m.msgtype))


_Write = Callable[[Path, list[_Msg], Any, str], None]
_FORMATS: dict[str, tuple[Stores, int, _Write]] = {
    "ros2": (Stores.ROS2_HUMBLE, 2, _write_mcap),
    "ros1": (Stores.ROS1_NOETIC, 1, _write_bag1),
}


def _export(
    fmt: str, source: str | Path | ExportSource, out: str | Path, robot: str | None
) -> ExportResult:
    """The ROS export ``fmt`` (a key of :data:`_FORMATS`) of ``source`` to ``out``."""
    stores, ros, write = _FORMATS[fmt]
    src, parts, meta = _prepare(source, robot, fmt)
    info = json.dumps(meta, sort_keys=True)
    store = get_typestore(stores)
    out = Path(out)
    write(out, _messages(src, parts, info, store, ros=ros), store, info)
    return _result(fmt, out, src, parts, meta)


_DOC = """{summary}; topics in the module docstring.

    Parameters
    ----------
    source
        Dataset folder, trajectory parquet, or an :class:`ExportSource` loaded already.
    out
        ``{suffix}`` file to write (atomically; replaced if present — the CLI refuses that
        without ``--force``).
    robot
        Export target (None: the data's robot); another robot's data is refused.

    Returns
    -------
    ExportResult
        What was written (``items``: trajectory messages, one per unit sequence).
    """


def _documented(summary: str, suffix: str) -> Callable[[_F], _F]:
    """Give a ROS export function the shared docstring, with its summary and file suffix."""

    def decorate(fn: _F) -> _F:
        fn.__doc__ = _DOC.format(summary=summary, suffix=suffix)
        return fn

    return decorate


@_documented("Write a ROS 2 MCAP file (``ros2`` profile, CDR, zstd chunks)", ".mcap")
def export_ros2(
    source: str | Path | ExportSource, out: str | Path, *, robot: str | None = None
) -> ExportResult:
    return _export("ros2", source, out, robot)


@_documented("Write a ROS 1 bag (format 2.0, uncompressed chunks) via rosbags", ".bag")
def export_ros1(
    source: str | Path | ExportSource, out: str | Path, *, robot: str | None = None
) -> ExportResult:
    return _export("ros1", source, out, robot)
