"""BVH text → hierarchy and motion arrays (no kinematics here; see ``_bvh_fk``).

The hierarchy is read token by token (it is small); the motion block is parsed in one call of
numpy's C text reader over the whole block. Every error is an :class:`IngestError` naming the file
and the line.

Channel semantics (Biovision, as Blender and bvhio read them): a joint's local transform is a
translation — the ``OFFSET``, with any axis that has a position channel replaced by that channel's
value — followed by the rotations in the order their channels are listed (intrinsic Euler angles in
degrees: ``Zrotation Xrotation Yrotation`` is ``Rz · Rx · Ry``). Position channels may sit on any
joint and before or after the rotations.
"""

from __future__ import annotations

import re
import warnings
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import numpy.typing as npt

from gesturedata.errors import IngestError

__all__ = ["CHANNEL_NAMES", "BvhFile", "BvhHierarchy", "parse_bvh", "parse_hierarchy"]

F64 = npt.NDArray[np.float64]
I64 = npt.NDArray[np.int64]

CHANNEL_NAMES = ("Xposition", "Yposition", "Zposition", "Xrotation", "Yrotation", "Zrotation")


@dataclass(frozen=True, eq=False)
class BvhHierarchy:
    """A BVH skeleton.

    Attributes
    ----------
    names
        (J,) joint names in file order (the root first); parents precede children.
    parents
        (J,) parent index per joint, -1 for a root.
    offsets
        (J, 3) ``OFFSET`` of each joint from its parent, file units.
    channels
        Per joint, its channel names in file order (from :data:`CHANNEL_NAMES`).
    first_channel
        (J,) column of each joint's first channel in a motion row.
    end_parents, end_offsets
        (E,) joint owning each ``End Site`` and (E, 3) its offset, file units.
    lines
        (J,) file line (1-based) of each ``ROOT``/``JOINT`` statement.
    """

    names: tuple[str, ...]
    parents: I64
    offsets: F64
    channels: tuple[tuple[str, ...], ...]
    first_channel: I64
    end_parents: I64
    end_offsets: F64
    lines: tuple[int, ...]

    @property
    def n_channels(self) -> int:
        """Values per motion row."""
        return sum(len(c) for c in self.channels)

    def end_site_names(self) -> tuple[str, ...]:
        """A name per End Site: ``<joint>_End``."""
        return tuple(f"{self.names[int(p)]}_End" for p in self.end_parents)


@dataclass(frozen=True, eq=False)
class BvhFile:
    """A parsed BVH file.

    Attributes
    ----------
    path
        The file.
    hierarchy
        The skeleton.
    frame_time
        ``Frame Time``, seconds per frame.
    motion
        (T, C) float64 channel values per frame (degrees for rotations, file units for positions).
    """

    path: Path
    hierarchy: BvhHierarchy
    frame_time: float
    motion: F64

    @property
    def n_frames(self) -> int:
        """Frames T."""
        return int(self.motion.shape[0])

    @property
    def rate_hz(self) -> float:
        """Frame rate, Hz (1 / ``Frame Time``)."""
        return 1.0 / self.frame_time


class _Tokens:
    """Whitespace tokens of the hierarchy text with their 1-based line numbers."""

    def __init__(self, path: Path, lines: list[str]) -> None:
        self.path = path
        self.items: list[tuple[str, int]] = [
            (tok, i + 1) for i, ln in enumerate(lines) for tok in ln.split()
        ]
        self.pos = 0
        self.last_line = len(lines)

    def error(self, what: str, line: int | None = None) -> IngestError:
        at = line if line is not None else self.line()
        return IngestError(
            f"{self.path}, line {at}: {what}; check the BVH HIERARCHY section",
            path=self.path,
            field=f"line {at}",
        )

    def line(self) -> int:
        if self.pos < len(self.items):
            return self.items[self.pos][1]
        return self.last_line

    def peek(self) -> str | None:
        return self.items[self.pos][0] if self.pos < len(self.items) else None

    def next(self, what: str) -> tuple[str, int]:
        if self.pos >= len(self.items):
            raise self.error(f"the hierarchy ends where {what} was expected (truncated file?)")
        tok = self.items[self.pos]
        self.pos += 1
        return tok

    def name(self, what: str) -> tuple[str, int]:
        """A joint name: the rest of the line (3ds Max Biped names hold spaces)."""
        tok, line = self.next(what)
        parts = [tok]
        while self.pos < len(self.items) and self.items[self.pos][1] == line:
            if self.items[self.pos][0] == "{":
                break
            parts.append(self.items[self.pos][0])
            self.pos += 1
        return " ".join(parts), line

    def expect(self, want: str) -> int:
        tok, line = self.next(f"'{want}'")
        if tok != want:
            raise self.error(f"expected '{want}', found '{tok}'", line)
        return line

    def number(self, what: str) -> float:
        tok, line = self.next(what)
        try:
            v = float(tok)
        except ValueError:
            raise self.error(f"{what} '{tok}' is not a number", line) from None
        if not np.isfinite(v):
            raise self.error(f"{what} is {tok}", line)
        return v


@dataclass
class _Acc:
    names: list[str]
    parents: list[int]
    offsets: list[tuple[float, float, float]]
    channels: list[tuple[str, ...]]
    lines: list[int]
    end_parents: list[int]
    end_offsets: list[tuple[float, float, float]]


def _offset(tk: _Tokens) -> tuple[float, float, float]:
    tk.expect("OFFSET")
    return (tk.number("OFFSET x"), tk.number("OFFSET y"), tk.number("OFFSET z"))


def _joint(tk: _Tokens, acc: _Acc, name: str, line: int, parent: int) -> None:
    if name in acc.names:
        first = acc.lines[acc.names.index(name)]
        raise tk.error(
            f"joint name '{name}' is used twice (also on line {first}); joint names must be "
            "unique to map the rig",
            line,
        )
    me = len(acc.names)
    acc.names.append(name)
    acc.parents.append(parent)
    acc.lines.append(line)
    tk.expect("{")
    acc.offsets.append(_offset(tk))
    chans: tuple[str, ...] = ()
    if tk.peek() == "CHANNELS":
        tk.next("CHANNELS")
        n_tok, n_line = tk.next("the channel count")
        if not n_tok.isdigit():
            raise tk.error(f"channel count '{n_tok}' of joint '{name}' is not a number", n_line)
        got = []
        for _ in range(int(n_tok)):
            ch, ch_line = tk.next(f"a channel name of joint '{name}'")
            if ch not in CHANNEL_NAMES:
                raise tk.error(
                    f"unknown channel '{ch}' on joint '{name}'; BVH channels are "
                    + ", ".join(CHANNEL_NAMES),
                    ch_line,
                )
            if ch in got:
                raise tk.error(f"channel '{ch}' is listed twice on joint '{name}'", ch_line)
            got.append(ch)
        chans = tuple(got)
    acc.channels.append(chans)
    while True:
        tok, tline = tk.next(f"'}}' closing joint '{name}'")
        if tok == "}":
            return
        if tok == "JOINT":
            child, cline = tk.name("a joint name")
            _joint(tk, acc, child, cline, me)
        elif tok == "End":
            site, _ = tk.next("'Site'")
            if site != "Site":
                raise tk.error(f"expected 'End Site', found 'End {site}'", tline)
            tk.expect("{")
            acc.end_parents.append(me)
            acc.end_offsets.append(_offset(tk))
            tk.expect("}")
        else:
            raise tk.error(f"expected JOINT, End Site or '}}' in joint '{name}', found '{tok}'")


def parse_hierarchy(path: Path, lines: list[str]) -> BvhHierarchy:
    """Parse the ``HIERARCHY`` lines (up to, not including, ``MOTION``).

    Raises
    ------
    IngestError
        Syntax errors, unknown channel names, duplicate joint names — with the line.
    """
    tk = _Tokens(path, lines)
    tk.expect("HIERARCHY")
    acc = _Acc([], [], [], [], [], [], [])
    while tk.peek() is not None:
        tok, line = tk.next("ROOT")
        if tok != "ROOT":
            raise tk.error(f"expected ROOT, found '{tok}'", line)
        name, nline = tk.name("the root joint's name")
        _joint(tk, acc, name, nline, -1)
    if not acc.names:
        raise tk.error("the hierarchy has no ROOT joint")
    counts = np.array([len(c) for c in acc.channels], np.int64)
    first = np.concatenate([[0], np.cumsum(counts)[:-1]]).astype(np.int64)
    return BvhHierarchy(
        tuple(acc.names),
        np.array(acc.parents, np.int64),
        np.array(acc.offsets, np.float64).reshape(-1, 3),
        tuple(acc.channels),
        first,
        np.array(acc.end_parents, np.int64),
        np.array(acc.end_offsets, np.float64).reshape(-1, 3),
        tuple(acc.lines),
    )


_HEADER = re.compile(r"^\s*(Frames|Frame\s+Time)\s*:\s*(\S*)\s*$")


def _header_value(path: Path, line: int, text: str, key: str) -> str:
    m = _HEADER.match(text)
    if m is None or re.sub(r"\s+", " ", m.group(1)) != key:
        raise IngestError(
            f"{path}, line {line}: expected '{key}: <number>', found {text.strip()[:60]!r}",
            path=path,
            field=f"line {line}",
        )
    return m.group(2)


def _bad_row(path: Path, text: list[str], first_line: int, n_values: int) -> IngestError | None:
    """The first data line with another number of values or a non-number (slow; errors only)."""
    for i, ln in enumerate(text):
        toks = ln.split()
        if not toks:
            continue
        line = first_line + i
        for tok in toks:
            try:
                v = float(tok)
            except ValueError:
                return IngestError(
                    f"{path}, line {line}: motion value {tok[:30]!r} is not a number",
                    path=path,
                    field=f"line {line}",
                    value=tok[:30],
                )
            if not np.isfinite(v):
                return IngestError(
                    f"{path}, line {line}: motion value {tok!r} is not finite",
                    path=path,
                    field=f"line {line}",
                    value=tok,
                )
        if len(toks) != n_values:
            return IngestError(
                f"{path}, line {line}: a motion row has {len(toks)} values, the hierarchy's "
                f"channels need {n_values} per frame (truncated or damaged row?)",
                path=path,
                field=f"line {line}",
                value=len(toks),
            )
    return None


def _motion(path: Path, raw: bytes, start: int, first_line: int, n_values: int) -> F64:
    """(rows, n_values) of the data block starting at byte ``start`` (file line ``first_line``)."""
    import io

    block = memoryview(raw)[start:]
    try:
        with warnings.catch_warnings():
            warnings.simplefilter("error")
            values = np.loadtxt(
                io.BytesIO(block), dtype=np.float64, ndmin=2, comments=None, encoding="latin-1"
            )
        ok = values.size == 0 or (values.shape[1] == n_values and bool(np.isfinite(values).all()))
    except (ValueError, UserWarning):
        ok = False
        values = np.empty((0, n_values))
    if ok:
        return values
    text = bytes(block).decode("latin-1").splitlines()
    err = _bad_row(path, text, first_line, n_values)
    if err is not None:
        raise err
    raise IngestError(f"{path}: the MOTION data cannot be read", path=path)  # pragma: no cover


def parse_bvh(path: str | Path) -> BvhFile:
    """Read a BVH file: hierarchy, frame time and the (T, C) motion values.

    Raises
    ------
    IngestError
        Unreadable file, syntax errors, unknown channels, duplicate joints, a missing or bad
        ``Frames:`` / ``Frame Time:`` line, rows with the wrong number of values or non-numbers,
        and a row count that disagrees with ``Frames:`` — each naming the line.
    """
    p = Path(path)
    try:
        raw = p.read_bytes()
    except OSError as err:
        raise IngestError(f"cannot read {p}: {err}", path=p) from err
    if raw.startswith(b"\xef\xbb\xbf"):  # UTF-8 byte order mark
        raw = raw[3:]
    m = re.search(rb"^[ \t]*MOTION[ \t\r]*$", raw, re.MULTILINE)
    if m is None:
        raise IngestError(
            f"{p}: no MOTION line; a BVH file is a HIERARCHY section followed by MOTION "
            "(truncated file?)",
            path=p,
        )
    head = raw[: m.start()].decode("latin-1").splitlines()
    first = next((ln.strip() for ln in head if ln.strip()), "")
    if first != "HIERARCHY":
        raise IngestError(f"{p}: does not start with HIERARCHY: not a BVH file", path=p)
    hier = parse_hierarchy(p, head)
    motion_line = len(head) + 1
    rest_start = raw.find(b"\n", m.start())
    rest_start = len(raw) if rest_start < 0 else rest_start + 1
    # the two header lines, skipping blank lines
    pos, line = rest_start, motion_line + 1
    header: list[tuple[int, str]] = []
    while len(header) < 2:
        key = ("Frames", "Frame Time")[len(header)]
        if pos >= len(raw):
            raise IngestError(
                f"{p}, line {line}: the file ends before the '{key}:' line of the MOTION "
                "section (truncated file?)",
                path=p,
                field=f"line {line}",
            )
        end = raw.find(b"\n", pos)
        end = len(raw) if end < 0 else end
        ln = raw[pos:end].decode("latin-1")
        if ln.strip():
            header.append((line, _header_value(p, line, ln, key)))
        pos, line = end + 1, line + 1
    (f_line, f_val), (t_line, t_val) = header
    if not f_val.isdigit():
        raise IngestError(
            f"{p}, line {f_line}: 'Frames: {f_val}' is not a whole number of frames",
            path=p,
            field=f"line {f_line}",
            value=f_val,
        )
    try:
        frame_time = float(t_val)
    except ValueError:
        frame_time = float("nan")
    if not (np.isfinite(frame_time) and frame_time > 0):
        raise IngestError(
            f"{p}, line {t_line}: 'Frame Time: {t_val}' must be a positive number of seconds",
            path=p,
            field=f"line {t_line}",
            value=t_val,
        )
    n_frames = int(f_val)
    motion = _motion(p, raw, min(pos, len(raw)), line, hier.n_channels)
    if motion.shape[0] != n_frames:
        first_data = line
        data_lines = [
            first_data + i
            for i, ln in enumerate(raw[min(pos, len(raw)) :].decode("latin-1").splitlines())
            if ln.strip()
        ]
        if motion.shape[0] < n_frames:
            last = data_lines[-1] if data_lines else first_data - 1
            raise IngestError(
                f"{p}, line {f_line}: 'Frames: {n_frames}' but the motion block has only "
                f"{motion.shape[0]} rows (it ends at line {last}); the file is truncated or the "
                "count is wrong",
                path=p,
                field=f"line {f_line}",
                value=n_frames,
            )
        extra = data_lines[n_frames]
        raise IngestError(
            f"{p}, line {extra}: row {n_frames + 1} of the motion block is beyond "
            f"'Frames: {n_frames}' (line {f_line}), which has {motion.shape[0]} rows; fix the "
            "count or remove the extra rows",
            path=p,
            field=f"line {extra}",
            value=n_frames,
        )
    if n_frames == 0:
        raise IngestError(f"{p}, line {f_line}: 'Frames: 0': the file has no motion", path=p)
    return BvhFile(p, hier, frame_time, motion)
