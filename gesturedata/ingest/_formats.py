"""Which reader a path needs: container and file-format detection by content and layout."""

from __future__ import annotations

from pathlib import Path

from gesturedata.errors import IngestError
from gesturedata.ingest._mcap import MAGIC
from gesturedata.ingest._mediapipe import trial_prefix
from gesturedata.ingest._openpose_reader import FRAME_FILE
from gesturedata.ingest._reader_limits import check_regular
from gesturedata.ingest._rosbag2 import rosbag2_files

__all__ = ["SUPPORTED_FORMATS", "detect", "rosbag2_files"]

SUPPORTED_FORMATS: dict[str, str] = {
    "mcap": "MCAP file (.mcap; ROS 2 CDR or gesturedata JSON channels; zstd/lz4 chunks)",
    "ros1bag": "ROS 1 bag (.bag, format 2.0)",
    "rosbag2": "rosbag2 folder (metadata.yaml + sqlite3 .db3 or .mcap files, split bags)",
    "openpose_json": "OpenPose --write_json folder (*_keypoints.json per frame; needs fps)",
    "mediapipe_csv": "MediaPipe CSV trial (<name>_body[_world].csv [+ _hands[_world].csv])",
    "bvh": "BVH motion capture (.bvh; any common rig, or a mapping file)",
}
_ROSBAG1 = b"#ROSBAG V2.0\n"


def _supported() -> str:
    return "; ".join(f"{k}: {v}" for k, v in SUPPORTED_FORMATS.items())


def _check_children(folder: Path) -> None:
    """Refuse a folder holding a FIFO or device under a name a reader would open."""
    try:
        children = list(folder.iterdir())
    except OSError as err:
        raise IngestError(f"cannot list {folder}: {err.strerror or err}", path=folder) from err
    for child in children:
        n = child.name
        if n == "metadata.yaml" or n.endswith((".mcap", ".db3", ".json", ".csv")):
            check_regular(child, "recording file")


def detect(path: Path) -> str:
    """The format name (a key of :data:`SUPPORTED_FORMATS`) of ``path``.

    Raises
    ------
    IngestError
        The path is missing or holds no supported recording (the message lists the formats).
    """
    if not path.exists():
        if trial_prefix(path) is not None:
            return "mediapipe_csv"
        raise IngestError(f"{path} does not exist", path=path)
    check_regular(path)
    if path.is_dir():
        _check_children(path)
        if (path / "metadata.yaml").is_file():
            return "rosbag2"
        names = [p.name for p in path.iterdir()]
        if any(FRAME_FILE.search(n) for n in names):
            return "openpose_json"
        if any(n.endswith(".mcap") for n in names):
            return "mcap"
        if any(n.lower().endswith(".bvh") for n in names):
            raise IngestError(
                f"{path} is a folder of BVH files: read or inspect one file at a time; "
                "`gesturedata convert` takes the folder",
                path=path,
            )
        if any(n.endswith(".db3") for n in names):
            raise IngestError(
                f"{path} holds .db3 files but no metadata.yaml; rosbag2 sqlite3 bags need their "
                "metadata.yaml (recreate it with `ros2 bag reindex`)",
                path=path,
            )
        raise IngestError(
            f"{path} is a folder without a recording. Supported: {_supported()}", path=path
        )
    try:
        with path.open("rb") as fh:
            head = fh.read(16)
    except OSError as err:
        raise IngestError(f"cannot read {path}: {err}", path=path) from err
    if head.startswith(MAGIC) or (head and MAGIC.startswith(head)):
        return "mcap"
    if head.startswith(_ROSBAG1) or (head and _ROSBAG1.startswith(head)):
        return "ros1bag"
    if path.suffix.lower() == ".bvh" or head.lstrip(b"\xef\xbb\xbf \t\r\n").startswith(
        b"HIERARCHY"
    ):
        return "bvh"
    if path.name == "metadata.yaml":
        return "rosbag2"
    if path.suffix == ".db3":
        raise IngestError(
            f"{path} is one file of a rosbag2 bag: pass its folder {path.parent}", path=path
        )
    if FRAME_FILE.search(path.name):
        raise IngestError(
            f"{path} is one OpenPose frame: pass its folder {path.parent} (and fps)", path=path
        )
    if path.suffix == ".csv" and trial_prefix(path) is not None:
        return "mediapipe_csv"
    raise IngestError(
        f"{path} is not a recording gesturedata can read (starts with {head[:8]!r}). "
        f"Supported: {_supported()}",
        path=path,
    )
