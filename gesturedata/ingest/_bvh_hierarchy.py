"""The BVH ``HIERARCHY`` section: joints, offsets, channels and End Sites, with file lines.

Read token by token (it is small). Every error is an :class:`IngestError` naming the file and
the line.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np

from gesturedata.errors import IngestError
from gesturedata.types import F64, I64

__all__ = ["CHANNEL_NAMES", "MAX_BVH_JOINTS", "BvhHierarchy", "parse_hierarchy"]


CHANNEL_NAMES = ("Xposition", "Yposition", "Zposition", "Xrotation", "Yrotation", "Zrotation")

MAX_BVH_JOINTS = 1024
"""Most joints, and most End Sites, in one BVH hierarchy. Motion-capture rigs have 18-60 joints,
with fingers and face bones up to a few hundred (173 in MakeHuman's, the largest rig of
``shared/data/bvh``); the rig recognition and the forward kinematics cost grows with the joints
(a 250 KB hierarchy of 5,000 sibling joints took 40 s of CPU), so more are refused as a
damaged or hostile file."""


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
    if me >= MAX_BVH_JOINTS:
        raise tk.error(
            f"more than {MAX_BVH_JOINTS} joints (MAX_BVH_JOINTS); motion-capture rigs have "
            "tens to a few hundred: the file is damaged or not a skeleton",
            line,
        )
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
            if len(acc.end_parents) >= MAX_BVH_JOINTS:
                raise tk.error(
                    f"more than {MAX_BVH_JOINTS} End Sites (MAX_BVH_JOINTS); motion-capture "
                    "rigs have one per chain: the file is damaged or not a skeleton",
                    tline,
                )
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
