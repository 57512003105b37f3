"""rosbag2 folders read from their storage, every connection regardless of QoS, and the counts
cross-checked with ``metadata.yaml``.

rosbags matches the connections of a bag's storage to those of ``metadata.yaml`` on topic, type
and QoS; when the QoS profiles written in the two differ (rosbag2's own test bags talker,
convert_a/b, rewriter_a/b) some versions yield no messages at all. So sqlite3 storage is queried
here directly (the standard library's :mod:`sqlite3`, read-only) by topic name, and MCAP storage
is read by :mod:`gesturedata.ingest._mcap`; rosbags is used for the message definitions only.
"""

from __future__ import annotations

import contextlib
import re
import sqlite3
import warnings
from collections.abc import Iterator
from pathlib import Path
from typing import Any

from gesturedata.errors import DroppedFramesWarning, IngestError
from gesturedata.ingest._common import TopicStats
from gesturedata.ingest._reader_limits import check_regular, os_error_text
from gesturedata.ingest.msgdefs import store_for

__all__ = ["Sqlite3Storage", "cross_check", "metadata", "rosbag2_files"]


def _numkey(p: Path) -> tuple[str, int]:
    m = re.search(r"(\d+)(?=\.[^.]+$)", p.name)
    return (p.name[: m.start()] if m else p.name, int(m.group(1)) if m else -1)


def rosbag2_files(folder: Path, suffix: str) -> list[Path]:
    """Storage files of a rosbag2 folder in split order (``name_0``, ``name_1``, ...)."""
    return sorted(folder.glob(f"*{suffix}"), key=_numkey)


def metadata(folder: Path) -> dict[str, Any]:
    """The ``rosbag2_bagfile_information`` mapping of ``folder/metadata.yaml``.

    Raises
    ------
    IngestError
        The file is missing, not YAML, or lacks the mapping.
    """
    from ruamel.yaml import YAML
    from ruamel.yaml.error import YAMLError

    path = folder / "metadata.yaml"
    check_regular(path, "rosbag2 metadata.yaml")
    try:
        doc = YAML(typ="safe", pure=True).load(path.read_text(encoding="utf-8"))
        info = doc["rosbag2_bagfile_information"]
        if not isinstance(info, dict):
            raise TypeError("rosbag2_bagfile_information is not a mapping")
    except OSError as err:
        raise IngestError(os_error_text(path, err), path=path) from err
    except (UnicodeDecodeError, YAMLError, KeyError, TypeError, RecursionError) as err:
        raise IngestError(
            f"{path} is not a rosbag2 metadata.yaml ({type(err).__name__}: {err}); recreate it "
            "with `ros2 bag reindex`",
            path=path,
        ) from err
    return info


def yaml_counts(info: dict[str, Any]) -> dict[str, int]:
    """Message count per topic as ``metadata.yaml`` states it (empty when it states none)."""
    out: dict[str, int] = {}
    for t in info.get("topics_with_message_count") or []:
        try:
            name, n = t["topic_metadata"]["name"], int(t["message_count"])
        except (KeyError, TypeError, ValueError):
            continue
        out[str(name)] = out.get(str(name), 0) + n
    return out


def storage_files(folder: Path, info: dict[str, Any], suffix: str) -> list[Path]:
    """The storage files ``metadata.yaml`` lists (in its order), else those in the folder."""
    listed = [folder / Path(str(p)).name for p in info.get("relative_file_paths") or []]
    files = [p for p in listed if p.suffix == suffix] or rosbag2_files(folder, suffix)
    for f in files:
        check_regular(f, "rosbag2 storage file")
    return files


def cross_check(path: Path, stats: list[TopicStats], stated: dict[str, int]) -> None:
    """Warn (naming both numbers) for every topic whose storage count differs from
    ``metadata.yaml``'s."""
    have = {s.name: s.count for s in stats}
    for name in sorted(set(have) | set(stated)):
        got, want = have.get(name, 0), stated.get(name)
        if want is not None and got != want:
            warnings.warn(
                f"{path}: topic {name} holds {got} message(s) in the storage but metadata.yaml "
                f"says {want}; the counts shown are the storage's (recreate metadata.yaml with "
                "`ros2 bag reindex` if the bag was edited)",
                DroppedFramesWarning,
                stacklevel=3,
            )


class Sqlite3Storage:
    """The ``.db3`` files of a bag, queried read-only by topic name."""

    def __init__(self, shown: Path, files: list[Path]) -> None:
        self.path = shown
        self.files = files

    def _connect(self, f: Path) -> sqlite3.Connection:
        try:
            return sqlite3.connect(f"file:{f}?mode=ro", uri=True)
        except sqlite3.Error as err:
            raise self._error(f, err) from err

    def _error(self, f: Path, err: BaseException) -> IngestError:
        try:  # sqlite3 says "unable to open database file" for a file this user may not read
            with f.open("rb"):
                pass
        except OSError as os_err:
            return IngestError(os_error_text(f, os_err), path=self.path)
        return IngestError(
            f"{f} is not a readable rosbag2 sqlite3 file ({type(err).__name__}: {err}); the bag "
            "is damaged: re-copy it (sqlite3 storage cannot be salvaged)",
            path=self.path,
        )

    def stats(self) -> dict[str, TopicStats]:
        """Topic -> stats (type from the storage's ``topics`` table, counts and log times)."""
        out: dict[str, TopicStats] = {}
        for f in self.files:
            db = self._connect(f)
            try:
                for name, typ, fmt in db.execute(
                    "SELECT name, type, serialization_format FROM topics"
                ):
                    out.setdefault(str(name), TopicStats(str(name), str(typ), str(fmt)))
                rows = db.execute(
                    "SELECT topics.name, COUNT(*), MIN(messages.timestamp), "
                    "MAX(messages.timestamp) FROM messages JOIN topics "
                    "ON messages.topic_id = topics.id GROUP BY topics.name"
                ).fetchall()
            except (sqlite3.Error, OverflowError) as err:
                raise self._error(f, err) from err
            finally:
                db.close()
            for name, n, lo, hi in rows:
                st = out[str(name)]
                lo, hi = int(lo), int(hi)
                st.first_ns = lo if st.count == 0 else min(st.first_ns, lo)
                st.last_ns = hi if st.count == 0 else max(st.last_ns, hi)
                st.count += int(n)
        return out

    def messages(self, topic: str) -> Iterator[tuple[int, bytes]]:
        """(log time ns, payload) of ``topic``, file by file, by timestamp within a file."""
        for f in self.files:
            db = self._connect(f)
            try:
                cur = db.execute(
                    "SELECT messages.timestamp, messages.data FROM messages JOIN topics "
                    "ON messages.topic_id = topics.id WHERE topics.name = ? "
                    "ORDER BY messages.timestamp, messages.id",
                    (topic,),
                )
                for t, data in cur:
                    if not isinstance(data, bytes | memoryview):
                        raise sqlite3.DatabaseError(f"a message's data is {type(data).__name__}")
                    yield int(t), bytes(data)
            except (sqlite3.Error, OverflowError) as err:
                raise self._error(f, err) from err
            finally:
                db.close()

    def deserializer(self, topic: str) -> tuple[str, Any]:
        """(message type, ``deserialize(data, type)``) for ``topic`` from the storage's own
        ``topics`` and ``message_definitions`` tables (the project's definitions otherwise).

        Raises
        ------
        IngestError
            No such topic, or a serialization format other than CDR.
        """
        typ = fmt = text = ""
        for f in self.files:
            db = self._connect(f)
            try:
                row = db.execute(
                    "SELECT type, serialization_format FROM topics WHERE name = ?", (topic,)
                ).fetchone()
                if row is not None:
                    typ, fmt = str(row[0]), str(row[1])
                    with contextlib.suppress(sqlite3.Error):
                        found = db.execute(
                            "SELECT encoded_message_definition FROM message_definitions "
                            "WHERE topic_type = ? AND encoding = 'ros2msg'",
                            (typ,),
                        ).fetchone()
                        text = str(found[0]) if found else ""
            except sqlite3.Error as err:
                raise self._error(f, err) from err
            finally:
                db.close()
            if typ:
                break
        if not typ:
            raise IngestError(f"{self.path}: no topic named {topic!r}", path=self.path, field=topic)
        if fmt != "cdr":
            raise IngestError(
                f"{self.path}: {topic} is serialised as {fmt!r}; gesturedata reads CDR only",
                path=self.path,
                field=topic,
            )
        return typ, store_for(text, typ, 2).deserialize_cdr
