"""Mutation fuzzing of every reader: the outcome on each input is ``ok`` or a GestureDataError.

Seeds: a small MCAP (JSON keypoint channel + CDR OpenPose channel), ROS 1 bag, rosbag2 folders
(sqlite3 and MCAP storage) written with the real writers; OpenPose JSON frames and a MediaPipe
CSV trial cut from ../shared/data (their own small copies when it is absent); a ``.qianim``, a
``.xar`` and a Choregraphe Python export. Mutations are short programs drawn from a generator
with a fixed seed (hypothesis took 20-30 s to draw 2,000 of them on the project's 2-core
machine, more than the readers need for them) of byte edits (bit flips, interesting bytes,
4- and 8-byte integers set to extreme values, insertions, deletions, duplications, truncation)
and for text
formats token edits (numbers replaced by huge / negative / non-finite ones, deep nesting).
Each input is read in a worker process under a 2 GB address-space cap (``RLIMIT_AS``) and a
timeout; a worker that dies or hangs counts as a failure. Every format gets up to
``INPUTS_PER_FORMAT`` inputs within its share of ``BUDGET_S``.
"""

from __future__ import annotations

import os
import pickle
import random
import shutil
import struct
import subprocess
import sys
import time
from pathlib import Path
from typing import Any

import pytest

pytestmark = pytest.mark.fuzz

HERE = Path(__file__).resolve().parent
ROOT = HERE.parents[1]
sys.path.insert(0, str(ROOT / "tests" / "ingest"))  # the ingest tests' writers (ingest_builders)
SHARED = ROOT.parent / "shared" / "data"
REGRESSIONS = ROOT / "tests" / "ingest" / "regressions"
MEM_CAP = 2 << 30
TIMEOUT_S = 20.0
BUDGET_S = float(os.environ.get("GESTUREDATA_FUZZ_BUDGET_S", "150"))
INPUTS_PER_FORMAT = int(os.environ.get("GESTUREDATA_FUZZ_INPUTS", "2000"))
WORKERS = 2
KINDS = (
    "mcap",
    "ros1",
    "rosbag2_sqlite3",
    "rosbag2_mcap",
    "openpose",
    "mediapipe",
    "qianim",
    "xar",
    "py",
)

OPS = ("flip", "byte", "u32", "u64", "insert", "delete", "dup", "truncate", "number", "nest")
_BYTES = (0x00, 0xFF, 0x7F, 0x80, 0x20, 0x0A, 0x5B, 0x7B, 0x22, 0x30)
_U32 = (0, 1, 0x7FFFFFFF, 0xFFFFFFFF, 0x80000000, 0x20202020, 65536)
_U64 = (0, 2**63 - 1, 2**64 - 1, 2**40, 2**32, 1 << 62)
_NUMBERS = (b"1e308", b"-1", b"1e10", b"99999999999999999999", b"NaN", b"-0", b"2e9", b"1e-320")

SEED = 13


def mutate(seed: bytes, program: list[tuple[str, int, int]]) -> bytes:
    """Apply a mutation program to ``seed`` (deterministic)."""
    b = bytearray(seed)
    for op, where, arg in program:
        n = len(b)
        at = where * n >> 16
        if op == "flip" and n:
            b[at] ^= 1 << (arg % 8)
        elif op == "byte" and n:
            b[at] = _BYTES[arg % len(_BYTES)]
        elif op == "u32" and n >= 4:
            at = min(at, n - 4)
            b[at : at + 4] = struct.pack("<I", _U32[arg % len(_U32)])
        elif op == "u64" and n >= 8:
            at = min(at, n - 8)
            b[at : at + 8] = struct.pack("<Q", _U64[arg % len(_U64)])
        elif op == "insert":
            b[at:at] = bytes([_BYTES[arg % len(_BYTES)]]) * (1 + arg % 64)
        elif op == "delete" and n:
            del b[at : at + 1 + arg % 256]
        elif op == "dup" and n:
            piece = b[at : at + 1 + arg % 512]
            b[at:at] = piece
        elif op == "truncate":
            del b[at:]
        elif op == "number":
            # replace the next run of digits with an extreme number (text formats)
            i = next((j for j in range(at, min(n, at + 4096)) if 48 <= b[j] <= 57), None)
            if i is not None:
                j = i
                while j < n and (48 <= b[j] <= 57 or b[j] == 46):
                    j += 1
                b[i:j] = _NUMBERS[arg % len(_NUMBERS)]
        elif op == "nest":
            depth = 100 + arg % 20_000
            b[at:at] = b"[" * depth
    return bytes(b)


# -- seeds ---------------------------------------------------------------------------------------
def _seed_mcap(d: Path) -> Path:
    """A JSON keypoint channel and a CDR OpenPose channel, zstd chunks of 4 KiB, all indexes."""
    import json

    import numpy as np
    from ingest_builders import OP, msgdef
    from mcap.writer import Writer

    from gesturedata.ingest import KEYPOINTS_JSONSCHEMA, KEYPOINTS_SCHEMA, keypoints_json

    topics = _openpose_topics()
    _, cdr, stamps = topics["/openpose/humans"]
    rng = np.random.default_rng(1)
    path = d / "seed.mcap"
    with path.open("wb") as fh:
        w = Writer(fh, chunk_size=4096, enable_crcs=False)  # mutations reach the decoders
        w.start(profile="ros2", library="gesturedata-fuzz")
        js = w.register_schema(
            KEYPOINTS_SCHEMA, "jsonschema", json.dumps(KEYPOINTS_JSONSCHEMA).encode()
        )
        jc = w.register_channel("/gesturedata/keypoints", "json", js)
        cs = w.register_schema(OP, "ros2msg", msgdef(OP).encode())
        cc = w.register_channel("/openpose/humans", "cdr", cs)
        for i, t in enumerate(stamps):
            pts = rng.uniform(0, 600, (1, 25, 2))
            data = keypoints_json(pts, None, stamp_ns=t, layout="BODY_25", space="pixel")
            w.add_message(jc, log_time=t, data=data, publish_time=t)
            w.add_message(cc, log_time=t + 1, data=cdr[i], publish_time=t + 1)
        w.finish()
    return path


def _openpose_topics(n: int = 6, ros: int = 2) -> dict[str, Any]:
    from ingest_builders import OP, make_people, openpose_msgs, serialize

    stored = make_people(n, [1, 2])
    stamps = [1_700_000_000_000_000_000 + i * 33_333_333 for i in range(n)]
    return {
        "/openpose/humans": (OP, serialize(openpose_msgs(stored, stamps, ros), OP, ros), stamps)
    }


def _seed_ros1(d: Path) -> Path:
    from ingest_builders import write_bag1

    return write_bag1(d / "seed.bag", _openpose_topics(ros=1))


def _seed_rosbag2(d: Path, storage: str) -> Path:
    from ingest_builders import write_bag2

    return write_bag2(d / f"bag_{storage}", _openpose_topics(), storage)


def _seed_openpose(d: Path) -> Path:
    folder = d / "openpose"
    folder.mkdir()
    src = SHARED / "keypoints" / "openpose_json"
    frames = sorted(src.glob("*_keypoints.json"))[:2] if src.exists() else []
    if frames:
        for f in frames:
            shutil.copy(f, folder / f.name)
    else:
        import json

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
        lines = bodies[0].read_text().splitlines()[:12]
        out.write_text("\n".join(lines) + "\n")
    else:
        cols = ["time"] + [f"{c}_{i}" for i in range(33) for c in ("X", "Y", "Z", "visibility")]
        rows = [",".join(cols)]
        for t in range(10):
            vals = [f"{t * 16.949:.3f}"] + [f"{0.5 + 0.001 * i:.4f}" for i in range(132)]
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


def _seed_text(d: Path, name: str, text: str) -> Path:
    path = d / name
    path.write_text(text, encoding="utf-8")
    return path


def build_seeds(d: Path) -> dict[str, tuple[Path, Path]]:
    """kind -> (what the reader is given, the file that is mutated)."""
    out: dict[str, tuple[Path, Path]] = {}
    d.mkdir(parents=True, exist_ok=True)
    m = _seed_mcap(d)
    out["mcap"] = (m, m)
    b = _seed_ros1(d)
    out["ros1"] = (b, b)
    for storage in ("sqlite3", "mcap"):
        folder = _seed_rosbag2(d, storage)
        store = next(p for p in folder.iterdir() if p.suffix in (".db3", ".mcap"))
        out[f"rosbag2_{storage}"] = (folder, store)
    op = _seed_openpose(d)
    out["openpose"] = (op, sorted(op.iterdir())[0])
    mp = _seed_mediapipe(d)
    out["mediapipe"] = (mp, mp)
    for kind, name, text in (
        ("qianim", "a.qianim", QIANIM),
        ("xar", "b.xar", XAR),
        ("py", "c.py", PY),
    ):
        p = _seed_text(d, name, text)
        out[kind] = (p, p)
    return out


# -- workers -------------------------------------------------------------------------------------
class Worker:
    """One fuzz_worker.py process (restarted after a crash or a hang)."""

    def __init__(self) -> None:
        self.proc: subprocess.Popen[bytes] | None = None
        self.start()

    def start(self) -> None:
        env = dict(os.environ, OPENBLAS_NUM_THREADS="1", OMP_NUM_THREADS="1")
        env["PYTHONPATH"] = os.pathsep.join([str(ROOT), env.get("PYTHONPATH", "")])
        self.proc = subprocess.Popen(
            [sys.executable, str(HERE / "fuzz_worker.py"), str(MEM_CAP), str(TIMEOUT_S)],
            stdin=subprocess.PIPE,
            stdout=subprocess.PIPE,
            env=env,
        )
        assert self._recv(60.0)[0] == "ready"

    def _recv(self, timeout: float) -> tuple[str, str]:
        import select

        assert self.proc is not None and self.proc.stdout is not None
        out = self.proc.stdout
        if not select.select([out], [], [], timeout)[0]:
            return ("hang", f"no answer within {timeout} s")
        head = out.read(4)
        if len(head) < 4:
            return ("crash", f"worker died (exit {self.proc.wait()})")
        (n,) = struct.unpack("<I", head)
        got: tuple[str, str] = pickle.loads(out.read(n))
        return got

    def send(self, kind: str, path: Path) -> None:
        assert self.proc is not None and self.proc.stdin is not None
        data = pickle.dumps((kind, str(path)))
        self.proc.stdin.write(struct.pack("<I", len(data)) + data)
        self.proc.stdin.flush()

    def result(self) -> tuple[str, str]:
        got = self._recv(TIMEOUT_S + 30.0)
        if got[0] in ("hang", "crash"):
            self.stop()
            self.start()
        return got

    def stop(self) -> None:
        if self.proc is not None:
            self.proc.kill()
            self.proc.wait()
            self.proc = None


def programs(n: int, kind: str) -> list[list[tuple[str, int, int]]]:
    """``n`` mutation programs from a generator seeded with ``SEED`` and the format's name
    (the same inputs on every run)."""
    rng = random.Random(f"{SEED}-{kind}")
    return [
        [(rng.choice(OPS), rng.randrange(1 << 16), rng.randrange(1 << 16)) for _ in range(k)]
        for k in (rng.randint(1, 4) for _ in range(n))
    ]


@pytest.fixture(scope="module")
def seeds(tmp_path_factory: pytest.TempPathFactory) -> dict[str, tuple[Path, Path]]:
    return build_seeds(tmp_path_factory.mktemp("fuzz_seeds"))


@pytest.fixture(scope="module")
def workers() -> Any:
    ws = [Worker() for _ in range(WORKERS)]
    yield ws
    for w in ws:
        w.stop()


@pytest.mark.parametrize("kind", KINDS)
def test_mutated_inputs_give_ok_or_a_gesturedata_error(
    tmp_path: Path, workers: list[Worker], seeds: dict[str, tuple[Path, Path]], kind: str
) -> None:
    given_path, mutated = seeds[kind]
    seed = mutated.read_bytes()
    # every worker gets its own copy of the seed layout (a folder for rosbag2 / OpenPose)
    places: list[tuple[Path, Path]] = []
    for i in range(WORKERS):
        base = tmp_path / f"w{i}"
        root = given_path if given_path.is_dir() else given_path.parent
        copy = base / root.name
        shutil.copytree(root, copy)
        target = copy / mutated.relative_to(root) if given_path.is_dir() else copy / mutated.name
        reader_path = copy if given_path.is_dir() else copy / given_path.name
        places.append((reader_path, target))
    # the seed itself must read cleanly
    workers[0].send(kind, places[0][0])
    assert workers[0].result()[0] == "ok", f"the {kind} seed does not read"
    t0 = time.monotonic()
    progs = programs(INPUTS_PER_FORMAT, kind)
    t_gen = time.monotonic() - t0
    budget = BUDGET_S / len(KINDS)
    outcomes: dict[str, int] = {}
    bad: list[tuple[str, str, bytes]] = []
    done = 0
    while done < len(progs) and time.monotonic() - t0 < budget:
        batch = progs[done : done + WORKERS]
        datas = [mutate(seed, p) for p in batch]
        for w, (reader_path, target), data in zip(workers, places, datas, strict=False):
            target.write_bytes(data)
            w.send(kind, reader_path)
        for w, data in zip(workers, datas, strict=False):
            outcome, detail = w.result()
            outcomes[outcome] = outcomes.get(outcome, 0) + 1
            if outcome not in ("ok", "error"):
                bad.append((outcome, detail, data))
        done += len(batch)
    print(
        f"\nfuzz {kind}: {done} inputs in {time.monotonic() - t0:.1f} s "
        f"({t_gen:.1f} s drawing programs): {outcomes}"
    )
    if bad:
        keep = Path(os.environ.get("GESTUREDATA_FUZZ_KEEP", tmp_path / "failing"))
        keep.mkdir(parents=True, exist_ok=True)
        for i, (_, _, data) in enumerate(bad[:20]):
            (keep / f"{kind}_{i}{mutated.suffix}").write_bytes(data)
        lines = "\n".join(f"- {o}: {d}" for o, d, _ in bad[:5])
        pytest.fail(f"{len(bad)} of {done} mutated {kind} inputs (kept in {keep}):\n{lines}")
    assert done >= min(len(progs), 50), f"only {done} inputs ran within {budget:.0f} s"
