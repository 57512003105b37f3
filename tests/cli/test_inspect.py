"""``inspect`` in the manner of ``mcap info``: storage, size, compression, times, totals, what is
readable and what reading needs; and ``inspect`` agreeing with ``convert`` on what a file is.

Oracles: the numbers the test wrote with the ``mcap`` and ``rosbags`` writers (compression asked
for, messages and log times written), ``os.stat`` for sizes, and ``convert`` itself for the
agreement (a file ``inspect`` calls readable converts, given what ``needs`` lists).
"""

from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np
import pytest
from mcap.writer import CompressionType, Writer
from rosbags.rosbag1 import Writer as Bag1Writer
from rosbags.typesys import Stores, get_typestore

from gesturedata.cli import main
from gesturedata.cli._inspect import format_inspect
from gesturedata.dataset import read_dataset
from gesturedata.dataset.conversion import convert
from gesturedata.errors import GestureDataError
from gesturedata.ingest import inspect
from gesturedata.robots import UNIT_JOINTS

T0 = 1_700_000_000_000_000_000
STORE = get_typestore(Stores.ROS2_HUMBLE)
ROS1 = get_typestore(Stores.ROS1_NOETIC)


def _run(capsys: pytest.CaptureFixture[str], *args: str) -> tuple[int, str, str]:
    with pytest.raises(SystemExit) as exc:
        main(list(args))
        raise SystemExit(0)
    out, err = capsys.readouterr()
    return int(exc.value.code or 0), out, err


def _joint_state_mcap(path: Path, names: tuple[str, ...], n: int = 90, hz: float = 30.0) -> Path:
    """A ROS 2 MCAP of ``n`` sensor_msgs/JointState messages naming ``names``."""
    msgtype = "sensor_msgs/msg/JointState"
    text, _ = STORE.generate_msgdef(msgtype, ros_version=2)
    t = np.arange(n) / hz
    with path.open("wb") as fh:
        w = Writer(fh, compression=CompressionType.ZSTD)
        w.start(profile="ros2", library="test")
        ch = w.register_channel(
            "/joint_states", "cdr", w.register_schema(msgtype, "ros2msg", text.encode())
        )
        for i in range(n):
            ns = T0 + round(float(t[i]) * 1e9)
            q = 0.2 * np.sin(2 * np.pi * 0.5 * t[i] + np.arange(len(names)))
            hdr = STORE.types["std_msgs/msg/Header"](
                stamp=STORE.types["builtin_interfaces/msg/Time"](
                    sec=ns // 10**9, nanosec=ns % 10**9
                ),
                frame_id="",
            )
            msg = STORE.types[msgtype](
                header=hdr,
                name=list(names),
                position=q.astype(np.float64),
                velocity=np.zeros(0),
                effort=np.zeros(0),
            )
            w.add_message(
                ch, log_time=ns, publish_time=ns, data=bytes(STORE.serialize_cdr(msg, msgtype))
            )
        w.finish()
    return path


@pytest.mark.parametrize(
    ("compression", "chunked", "shown"),
    [
        (CompressionType.ZSTD, True, "zstd (chunks)"),
        (CompressionType.LZ4, True, "lz4 (chunks)"),
        (CompressionType.NONE, True, "none (chunks)"),
        (CompressionType.NONE, False, "none (unchunked)"),
    ],
)
def test_mcap_storage_compression_times_and_totals(
    tmp_path: Path, compression: CompressionType, chunked: bool, shown: str
) -> None:
    path = tmp_path / "x.mcap"
    times = {"/a": [T0 + 10**9 + i * 50_000_000 for i in range(7)], "/b": [T0, T0 + 3 * 10**9]}
    with path.open("wb") as fh:
        w = Writer(fh, compression=compression, use_chunking=chunked, chunk_size=256)
        w.start(profile="", library="test")
        for topic, stamps in times.items():
            ch = w.register_channel(
                topic, "json", w.register_schema(f"t{topic}", "jsonschema", b"{}")
            )
            for s in stamps:
                w.add_message(
                    ch, log_time=s, publish_time=s, data=json.dumps({"v": s}).encode() * 20
                )
        w.finish()
    res = inspect(path)
    assert res.storage == "mcap" and res.files == 1
    assert res.size_bytes == path.stat().st_size
    assert res.compression == shown
    assert res.message_count == 9
    assert res.start_time_ns == T0 and res.end_time_ns == T0 + 3 * 10**9
    assert res.duration_s == pytest.approx(3.0)
    counts = {t.name: t.count for t in res.topics}
    assert counts == {"/a": 7, "/b": 2}
    rate = {t.name: t.rate_hz for t in res.topics}["/a"]
    assert rate == pytest.approx(20.0)
    assert res.readable_as == () and res.needs == ()
    doc = res.to_dict()
    assert doc["compression"] == shown and doc["message_count"] == 9
    assert doc["end_time"].startswith("2023-11-14T22:13:23")


@pytest.mark.parametrize("comp", ["none", "bz2", "lz4"])
def test_ros1_bag_chunk_compression(tmp_path: Path, comp: str) -> None:
    path = tmp_path / "x.bag"
    msgtype = "std_msgs/msg/String"
    w = Bag1Writer(path)
    if comp != "none":
        w.set_compression(getattr(Bag1Writer.CompressionFormat, comp.upper()))
    with w:
        conn = w.add_connection("/s", msgtype, typestore=ROS1)
        for i in range(5):
            msg = ROS1.types[msgtype](data=f"m{i}")
            w.write(conn, T0 + i * 10**8, ROS1.serialize_ros1(msg, msgtype))
    res = inspect(path)
    assert res.storage == "ros1 bag" and res.compression == f"{comp} (chunks)"
    assert res.size_bytes == path.stat().st_size and res.message_count == 5
    assert res.end_time_ns - res.start_time_ns == 4 * 10**8


@pytest.mark.slow  # several seconds: the fuller target (make test-slow, CI)
def test_openpose_folder_needs_fps_and_convert_agrees(
    shared_data: Path,
    demo_recordings: Path,
    tmp_path: Path,
    capsys: pytest.CaptureFixture[str],
) -> None:
    flat = shared_data / "keypoints" / "openpose_json"  # 2D pixels, no depth
    res = inspect(flat)
    assert res.needs == ("--fps",) and res.readable_as == ("keypoints",)
    assert res.storage == "json files" and res.topics[0].type.endswith("2D")
    assert res.size_bytes == sum(f.stat().st_size for f in flat.rglob("*") if f.is_file())
    assert math.isnan(res.duration_s) and res.end_time is None
    assert any("cannot lift them to 3D" in n for n in res.notes)
    lines = "\n".join(format_inspect(res))
    assert "needs:       --fps" in lines and "unknown (no clock)" in lines
    code, _, err = _run(capsys, "convert", str(flat), "--fps", "30", "-o", str(tmp_path / "f"))
    assert code == 1 and "lifted to 3D" in err  # as inspect said
    deep = demo_recordings / "speaker_c_openpose"  # 3D keypoints
    res = inspect(deep)
    assert res.needs == ("--fps",) and res.topics[0].type.endswith("3D")
    assert not any("lift" in n for n in res.notes)
    code, _, err = _run(capsys, "convert", str(deep), "-o", str(tmp_path / "no_fps"))
    assert code == 1 and "fps" in err  # what inspect said it needs
    code, _, err = _run(capsys, "convert", str(deep), "--fps", "30", "-o", str(tmp_path / "ds"))
    assert code == 0, err


def test_animations_are_readable_as_convert_takes_them(shared_data: Path, tmp_path: Path) -> None:
    qianim = sorted((shared_data / "robot_animations").rglob("*.qianim"))[0]
    py = tmp_path / "wave.py"
    py.write_text(
        "names = list()\ntimes = list()\nkeys = list()\n"
        'names.append("RShoulderPitch")\ntimes.append([0.0, 0.8, 1.6])\n'
        "keys.append([0.2, -0.4, 0.2])\n",
        encoding="utf-8",
    )
    for path, fmt in ((qianim, "qianim"), (py, "choregraphe_py")):
        res = inspect(path)
        assert res.format == fmt and res.readable_as == ("animation",) and res.needs == ()
        assert res.topics[0].role == "animation" and res.topics[0].count > 1
        # convert takes it without any option (a .py export is sampled at --rate)
        summary = convert([path], tmp_path / f"ds_{fmt}", jobs=1)
        assert not summary.failures and summary.frames > 0
    res = inspect(py)
    assert any("--rate" in n for n in res.notes)
    assert res.duration_s == pytest.approx(1.6)
    # at --rate 15 Hz: 1.6 s of keys give 25 frames (0 .. 24 / 15 s)
    assert res.topics[0].count == 25


def test_joint_states_recording_is_readable_and_robot_is_honoured(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    rec = _joint_state_mcap(tmp_path / "arms.mcap", tuple(UNIT_JOINTS))
    res = inspect(rec)
    assert res.readable_as == ("joint_states",) and res.message_count == 90
    assert any("joint values" in n for n in res.notes)
    for robot in ("nao", "pepper"):
        out = tmp_path / f"ds_{robot}"
        code, _, err = _run(capsys, "convert", str(rec), "--robot", robot, "-o", str(out))
        assert code == 0, err
        ds = read_dataset(out)
        assert ds.manifest["robot"] == robot and ds.units.robot == robot
        assert ds.trajectories()["arms"].robot == robot


def test_joint_states_of_no_known_robot_is_a_clear_error(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    from gesturedata.pipeline import recording_to_trajectory

    ur = _joint_state_mcap(tmp_path / "ur5.mcap", ("shoulder_pan_joint", "elbow_joint"))
    with pytest.raises(GestureDataError, match="matches no known robot") as err:
        recording_to_trajectory(ur, robot="pepper")
    assert err.value.path == str(ur) and err.value.field == "robot"
    legs = _joint_state_mcap(tmp_path / "pepper.mcap", ("HipPitch", "KneePitch", "HeadYaw"))
    with pytest.raises(GestureDataError, match="--robot pepper"):
        recording_to_trajectory(legs, robot="nao")
    code, _, err_text = _run(capsys, "convert", str(ur), "-o", str(tmp_path / "ds"))
    assert code == 1 and "matches no known robot" in err_text
    assert not (tmp_path / "ds").exists()
