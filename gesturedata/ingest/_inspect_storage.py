"""What ``inspect`` says about a recording's storage: files, bytes, compression.

Container records are walked by their length fields with seeks (the payloads are never read or
decompressed), so the cost is one small read per record and memory stays constant; a length
field that points past the end of the file stops the walk (the readers report the damage).
"""

from __future__ import annotations

import struct
from dataclasses import dataclass
from pathlib import Path
from typing import BinaryIO

from gesturedata.ingest._mediapipe import SUFFIXES, trial_prefix

__all__ = ["StorageInfo", "storage_info"]

_MCAP_MAGIC = b"\x89MCAP0\r\n"
_MCAP_CHUNK = 0x06
_ROSBAG1 = b"#ROSBAG V2.0\n"
_ROS1_CHUNK = 0x05
_MAX_RECORDS = 10_000_000
"""Upper bound on the records walked per file (a walk is also bounded by the file size)."""


@dataclass(frozen=True)
class StorageInfo:
    """Storage of one recording.

    Attributes
    ----------
    storage
        ``"mcap"``, ``"sqlite3"`` (rosbag2), ``"ros1 bag"``, ``"json files"`` or ``"csv"``.
    files
        Number of files the recording consists of.
    size_bytes
        Their total size, bytes.
    compression
        Compression of the chunks or files, e.g. ``"zstd"``, ``"lz4 (chunks), none"``,
        ``"none"``; ``"unknown"`` when the storage does not say.
    """

    storage: str
    files: int
    size_bytes: int
    compression: str


def _file_size(p: Path) -> int:
    try:
        return p.stat().st_size
    except OSError:
        return 0


def _mcap_chunk_compressions(fh: BinaryIO, size: int) -> dict[str, int]:
    """Chunk count per compression ("" is none) of an MCAP file, by a linear walk of its records."""
    out: dict[str, int] = {}
    if fh.read(8) != _MCAP_MAGIC:
        return out
    pos = 8
    for _ in range(_MAX_RECORDS):
        head = fh.read(9)
        if len(head) < 9:
            break
        op, length = struct.unpack("<BQ", head)
        if op == 0x02 or pos + 9 + length > size:  # Footer: the summary follows no more chunks
            break
        if op == _MCAP_CHUNK and length >= 36:
            # start u64, end u64, uncompressed size u64, crc u32, compression str (u32 len)
            fixed = fh.read(32)
            (n,) = struct.unpack_from("<I", fixed, 28)
            name = fh.read(min(n, 64)).decode("utf-8", "replace") if n else ""
            out[name] = out.get(name, 0) + 1
        pos += 9 + length
        fh.seek(pos)
    return out


def _ros1_chunk_compressions(fh: BinaryIO, size: int) -> dict[str, int]:
    """Chunk count per compression of a ROS 1 bag, by a walk of its record headers."""
    out: dict[str, int] = {}
    if fh.read(len(_ROSBAG1)) != _ROSBAG1:
        return out
    pos = len(_ROSBAG1)
    for _ in range(_MAX_RECORDS):
        raw = fh.read(4)
        if len(raw) < 4:
            break
        (hlen,) = struct.unpack("<I", raw)
        if pos + 4 + hlen + 4 > size:
            break
        header = fh.read(hlen)
        fields: dict[bytes, bytes] = {}
        i = 0
        while i + 4 <= len(header):
            (flen,) = struct.unpack_from("<I", header, i)
            key, _, value = header[i + 4 : i + 4 + flen].partition(b"=")
            fields[key] = value
            i += 4 + flen
        (dlen,) = struct.unpack("<I", fh.read(4))
        if fields.get(b"op") == bytes([_ROS1_CHUNK]):
            comp = fields.get(b"compression", b"none").decode("ascii", "replace")
            out[comp] = out.get(comp, 0) + 1
        pos += 4 + hlen + 4 + dlen
        fh.seek(pos)
    return out


def _describe(counts: dict[str, int], files_label: str = "") -> str:
    if not counts:
        return "none"
    names = sorted({n or "none" for n in counts})
    return ", ".join(names) + files_label


def _chunks(path: Path, walk: str) -> dict[str, int]:
    size = _file_size(path)
    try:
        with path.open("rb") as fh:
            if walk == "mcap":
                return _mcap_chunk_compressions(fh, size)
            return _ros1_chunk_compressions(fh, size)
    except (OSError, struct.error):
        return {}


def _rosbag2_yaml(folder: Path) -> tuple[str, str, str]:
    """``(storage_identifier, compression_format, compression_mode)`` from metadata.yaml."""
    import yaml  # only for rosbag2 folders: ~50 ms of every command's start-up otherwise

    try:
        doc = yaml.safe_load((folder / "metadata.yaml").read_text(encoding="utf-8"))
        info = doc["rosbag2_bagfile_information"]
    except (OSError, UnicodeDecodeError, yaml.YAMLError, KeyError, TypeError):
        return "", "", ""
    return (
        str(info.get("storage_identifier") or ""),
        str(info.get("compression_format") or ""),
        str(info.get("compression_mode") or ""),
    )


def storage_info(path: Path, fmt: str) -> StorageInfo:
    """Storage, file count, total size and compression of the recording at ``path``.

    Parameters
    ----------
    path
        What :func:`gesturedata.ingest.inspect` was given (file or folder).
    fmt
        Its format (a key of ``SUPPORTED_FORMATS``, or an animation format).
    """
    if fmt == "mediapipe_csv":
        prefix = trial_prefix(path) or path
        files = [f for f in (Path(f"{prefix}{s}") for s in SUFFIXES) if f.is_file()]
        return StorageInfo("csv", len(files), sum(_file_size(f) for f in files), "none")
    files = sorted(f for f in path.rglob("*") if f.is_file()) if path.is_dir() else [path]
    size = sum(_file_size(f) for f in files)
    if fmt == "openpose_json":
        return StorageInfo("json files", len(files), size, "none")
    if fmt in ("qianim", "xar"):
        return StorageInfo("xml", 1, size, "none")
    if fmt == "choregraphe_py":
        return StorageInfo("python", 1, size, "none")
    if fmt == "bvh":
        return StorageInfo("bvh text", 1, size, "none")
    if fmt == "ros1bag":
        return StorageInfo("ros1 bag", 1, size, _describe(_chunks(path, "ros1")) + " (chunks)")
    mcaps = [f for f in files if f.suffix == ".mcap"] if path.is_dir() else [path]
    counts: dict[str, int] = {}
    for f in mcaps:
        for name, n in _chunks(f, "mcap").items():
            counts[name] = counts.get(name, 0) + n
    if fmt == "rosbag2":
        folder = path if path.is_dir() else path.parent
        storage, comp_format, comp_mode = _rosbag2_yaml(folder)
        storage = storage or ("mcap" if mcaps else "sqlite3")
        parts = []
        if comp_format:
            parts.append(f"{comp_format} ({(comp_mode or 'file').lower()})")
        if storage == "mcap" and counts:
            parts.append(_describe(counts) + " (chunks)")
        return StorageInfo(f"rosbag2 {storage}", len(files), size, ", ".join(parts) or "none")
    comp = _describe(counts) + " (chunks)" if counts else "none (unchunked)"
    return StorageInfo("mcap", len(files), size, comp)
