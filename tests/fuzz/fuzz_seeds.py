"""The fuzzer's seed inputs, one layout per kind, written at test time.

An MCAP file (a JSON keypoint channel and a CDR OpenPose channel, zstd chunks of 4 KiB, all
indexes), a ROS 1 bag (an OpenPose topic and a ``std_msgs/String`` topic), rosbag2 folders
(sqlite3 and MCAP storage) written with the real writers; OpenPose JSON frames and a MediaPipe
CSV trial cut from ../shared/data (their own small copies when it is absent); a ``.qianim``, a
``.xar`` and a Choregraphe Python export; a BVH file of a 19-joint rig (and the two smallest
readable BVH files of ../shared/data when present); a questionnaire in wide and in long form.
"""

from __future__ import annotations

import json
import shutil
import sys
from dataclasses import dataclass
from pathlib import Path
from typing import Any

ROOT = Path(__file__).resolve().parents[2]
SHARED = ROOT.parent / "shared" / "data"
if str(ROOT / "tests" / "ingest") not in sys.path:  # the ingest tests' writers (ingest_builders)
    sys.path.append(str(ROOT / "tests" / "ingest"))
KP_TOPIC = "/gesturedata/keypoints"
OP_TOPIC = "/openpose/humans"


@dataclass(frozen=True)
class Seed:
    """What the reader is given (``reader``, a file or folder inside ``root``), the file that a
    mutation replaces (``target``, relative to ``root``) and the seed contents it starts from."""

    root: Path
    reader: Path
    target: Path
    contents: tuple[bytes, ...]


def _seed_mcap(d: Path) -> Path:
    import numpy as np
    from ingest_builders import keypoint_channels
    from mcap.writer import Writer

    from gesturedata.ingest import keypoints_json

    topics = openpose_topics()
    _, cdr, stamps = topics[OP_TOPIC]
    rng = np.random.default_rng(1)
    path = d / "seed.mcap"
    with path.open("wb") as fh:
        w = Writer(fh, chunk_size=4096, enable_crcs=False)  # mutations reach the decoders
        w.start(profile="ros2", library="gesturedata-fuzz")
        jc, cc = keypoint_channels(w, KP_TOPIC, OP_TOPIC)
        for i, t in enumerate(stamps):
            pts = rng.uniform(0, 600, (1, 25, 2))
            data = keypoints_json(pts, None, stamp_ns=t, layout="BODY_25", space="pixel")
            w.add_message(jc, log_time=t, data=data, publish_time=t)
            w.add_message(cc, log_time=t + 1, data=cdr[i], publish_time=t + 1)
        w.finish()  # type: ignore[no-untyped-call]
    return path


def openpose_topics(n: int = 6, ros: int = 2) -> dict[str, Any]:
    from ingest_builders import OP, make_people, openpose_msgs, serialize

    stored = make_people(n, [1, 2])
    stamps = [1_700_000_000_000_000_000 + i * 33_333_333 for i in range(n)]
    return {OP_TOPIC: (OP, serialize(openpose_msgs(stored, stamps, ros), OP, ros), stamps)}


def _seed_ros1(d: Path) -> Path:
    from ingest_builders import serialize, write_bag1

    from gesturedata.ingest.msgdefs import typestore

    topics = openpose_topics(ros=1)
    string = typestore(1).types["std_msgs/msg/String"]
    stamps = [1_700_000_000_000_000_000 + i * 50_000_000 for i in range(3)]
    chatter = serialize([string(data=f"hi {i}") for i in range(3)], "std_msgs/msg/String", 1)
    topics["/chatter"] = ("std_msgs/msg/String", chatter, stamps)
    return Path(write_bag1(d / "seed.bag", topics))


def _seed_rosbag2(d: Path, storage: str) -> Path:
    from ingest_builders import write_bag2

    return Path(write_bag2(d / f"bag_{storage}", openpose_topics(), storage))


def _seed_openpose(d: Path) -> Path:
    folder = d / "openpose"
    folder.mkdir()
    src = SHARED / "keypoints" / "openpose_json"
    frames = sorted(src.glob("*_keypoints.json"))[:2] if src.exists() else []
    if frames:
        for f in frames:
            shutil.copy(f, folder / f.name)
    else:
        pose = [v for i in range(25) for v in (100.0 + i, 200.0 + i, 0.9)]
        hand = [v for i in range(21) for v in (300.0 + i, 400.0 + i, 0.8)]
        doc = {
            "version": 1.3,
            "people": [
                {
                    "pose_keypoints_2d": pose,
                    "hand_left_keypoints_2d": hand,
                    "hand_right_keypoints_2d": hand,
                }
            ],
        }
        for i in range(2):
            (folder / f"clip_{i:012d}_keypoints.json").write_text(json.dumps(doc))
    return folder


def _seed_mediapipe(d: Path) -> Path:
    src = SHARED / "keypoints" / "mediapipe_flesh"
    bodies = sorted(src.glob("*_body.csv")) if src.exists() else []
    out = d / "trial_body.csv"
    if bodies:
        # 40 frames: image landmarks are lifted to 3-D, which needs 30 frames showing both arms
        lines = bodies[0].read_text().splitlines()[:41]
        out.write_text("\n".join(lines) + "\n")
    else:
        cols = ["time"] + [f"{c}_{i}" for i in range(33) for c in ("X", "Y", "Z", "visibility")]
        rows = [",".join(cols)]
        for t in range(40):
            vals = [f"{t * 16.949:.3f}"] + [
                "0.99" if i % 4 == 3 else f"{0.5 + 0.001 * i + 0.01 * (t % 5):.4f}"
                for i in range(132)
            ]
            rows.append(",".join(vals))
        out.write_text("\n".join(rows) + "\n")
    return out


QIANIM = """<?xml version="1.0" encoding="UTF-8"?>
<Animation xmlns:editor="http://www.aldebaran-robotics.com/animation_editor" typeVersion="2.0">
  <ActuatorCurve fps="25" actuator="HeadYaw" mute="false" unit="degree">
    <Key value="0" frame="0"><Tangent side="right" abscissaParam="3" ordinateParam="0"/></Key>
    <Key value="20" frame="12"><Tangent side="left" abscissaParam="-3" ordinateParam="0"/></Key>
    <Key value="-5" frame="30"/>
  </ActuatorCurve>
  <ActuatorCurve fps="25" actuator="LHand" mute="false" unit="dimensionless">
    <Key value="0.2" frame="0"/>
    <Key value="0.9" frame="25"/>
  </ActuatorCurve>
</Animation>
"""

XAR = """<?xml version="1.0" encoding="UTF-8" ?>
<ChoregrapheProject xmlns="http://www.aldebaran-robotics.com/schema/choregraphe/project.xsd"
                    xar_version="3">
  <Box name="root" id="-1" localization="8" tooltip="Root box" x="0" y="0">
    <Timeline enable="1" fps="25" start_frame="1" end_frame="-1" size="60">
      <ActuatorList model="">
        <ActuatorCurve name="value" actuator="HeadPitch" mute="0" unit="0">
          <Key frame="1" value="0">
            <Tangent side="right" interpType="bezier" abscissaParam="3" ordinateParam="0"/>
          </Key>
          <Key frame="15" value="-10.5">
            <Tangent side="left" interpType="bezier" abscissaParam="-4.7" ordinateParam="0"/>
          </Key>
        </ActuatorCurve>
        <ActuatorCurve name="value" actuator="RHand" mute="0" unit="1">
          <Key frame="1" value="0.1"/>
          <Key frame="40" value="0.8"/>
        </ActuatorCurve>
      </ActuatorList>
    </Timeline>
  </Box>
</ChoregrapheProject>
"""

PY = """# Choregraphe bezier export in Python.
names = list()
times = list()
keys = list()

names.append("HeadPitch")
times.append([0.0, 0.45, 1.2])
keys.append([[0.0, [3, -0.1, 0.0], [3, 0.15, 0.17]],
             [0.52, [3, -0.15, 0.0], [3, 0.1, 0.0]], [0.1, [3, -0.2, 0.0], [3, 0.2, 0.0]]])

names.append("LHand")
times.append([0.2, 0.5])
keys.append([0.3, 0.9])
"""

_SHARED_BVH = ("odd_blank_lines_tabs_2frames__bvhio_example.bvh", "test_freebvh.bvh")


def _one(d: Path, name: str, data: bytes) -> Seed:
    folder = d / name.replace(".", "_")
    folder.mkdir()
    (folder / name).write_bytes(data)
    return Seed(folder, folder / name, Path(name), (data,))


def _dir(d: Path, name: str) -> Path:
    (d / name).mkdir()
    return d / name


def build_seeds(d: Path) -> dict[str, Seed]:
    """kind -> its seed (each in its own folder under ``d``)."""
    import fuzz_bvh
    import fuzz_csv

    d.mkdir(parents=True, exist_ok=True)
    out: dict[str, Seed] = {}
    m = _seed_mcap(_dir(d, "mcap"))
    for kind in ("mcap", "mcap_salvage"):
        out[kind] = Seed(m.parent, m, Path(m.name), (m.read_bytes(),))
    b = _seed_ros1(_dir(d, "ros1"))
    for kind in ("ros1", "ros1_salvage"):
        out[kind] = Seed(b.parent, b, Path(b.name), (b.read_bytes(),))
    for storage in ("sqlite3", "mcap"):
        folder = _seed_rosbag2(d, storage)
        store = next(p for p in folder.iterdir() if p.suffix in (".db3", ".mcap"))
        out[f"rosbag2_{storage}"] = Seed(folder, folder, Path(store.name), (store.read_bytes(),))
    op = _seed_openpose(d)
    first = sorted(op.iterdir())[0]
    out["openpose"] = Seed(op, op, Path(first.name), (first.read_bytes(),))
    mp = _seed_mediapipe(_dir(d, "mediapipe"))
    out["mediapipe"] = Seed(mp.parent, mp, Path(mp.name), (mp.read_bytes(),))
    for kind, name, text in (
        ("qianim", "a.qianim", QIANIM),
        ("xar", "b.xar", XAR),
        ("py", "c.py", PY),
    ):
        out[kind] = _one(d, name, text.encode())
    bvh = _one(d, "m.bvh", fuzz_bvh.seed_bvh().encode())
    extra = tuple(
        (SHARED / "bvh" / n).read_bytes() for n in _SHARED_BVH if (SHARED / "bvh" / n).is_file()
    )
    out["bvh"] = Seed(bvh.root, bvh.reader, bvh.target, bvh.contents + extra)
    qdir = _dir(d, "questionnaire")
    qs = fuzz_csv.seed_questionnaires(qdir)
    contents = tuple(p.read_bytes() for p in qs)
    for p in qs:
        p.unlink()
    out["questionnaire"] = Seed(qdir, qdir / "q.csv", Path("q.csv"), contents)
    return out
