"""A small BVH seed and structural mutations of BVH text.

:func:`seed_bvh` writes a human rig (hips, spine, neck, head, two arms ending in hands, two
legs) with a few frames of motion, read by the BVH reader's kinematic-tree detection. The
mutators edit the text the way broken exporters and hand edits do, each leaving the rest of the
file intact: ``CHANNELS`` counts that do not match their names or the motion rows, channel
names unknown or repeated, braces missing or extra, joint names repeated, emptied or huge,
``Frames:`` not the number of rows (0, -1, 2^63, text), ``Frame Time`` 0 / 1e300 / -1 / nan /
inf / 1e-300 / text, rows too short or too long or with non-finite values, ``OFFSET`` lines of
the wrong width, chains of thousands of joints and thousands of sibling joints (the motion
widened to match), a second ``ROOT``, and keywords missing or repeated.
"""

from __future__ import annotations

import contextlib
import functools
import math
import random
import re
from collections.abc import Callable

from fuzz_mutate import pick_mutators

_ARM = ("Shoulder", "Arm", "ForeArm", "Hand")
_LEG = ("UpLeg", "Leg", "Foot")
_ROT = "Zrotation Xrotation Yrotation"


def seed_bvh(frames: int = 12) -> str:
    """A BVH file of a 19-joint human rig (MotionBuilder names, centimetres, Y up) and
    ``frames`` frames of motion."""
    lines = ["HIERARCHY", "ROOT Hips", "{", "  OFFSET 0.00 90.00 0.00"]
    lines.append(f"  CHANNELS 6 Xposition Yposition Zposition {_ROT}")
    joints = 1

    def chain(names: list[tuple[str, tuple[float, float, float]]], depth: int) -> None:
        nonlocal joints
        pad = "  " * depth
        name, off = names[0]
        lines.extend([f"{pad}JOINT {name}", f"{pad}{{"])
        lines.append(f"{pad}  OFFSET {off[0]:.2f} {off[1]:.2f} {off[2]:.2f}")
        lines.append(f"{pad}  CHANNELS 3 {_ROT}")
        joints += 1
        if len(names) > 1:
            chain(names[1:], depth + 1)
        else:
            lines.extend([f"{pad}  End Site", f"{pad}  {{", f"{pad}    OFFSET 0.00 5.00 0.00"])
            lines.append(f"{pad}  }}")
        lines.append(f"{pad}}}")

    # the spine, the head and both arms hang off Chest; the legs off Hips
    lines.extend(["  JOINT Spine", "  {", "    OFFSET 0.00 10.00 0.00", f"    CHANNELS 3 {_ROT}"])
    lines.extend(["    JOINT Chest", "    {", "      OFFSET 0.00 15.00 0.00"])
    lines.append(f"      CHANNELS 3 {_ROT}")
    joints += 2
    chain([("Neck", (0.0, 15.0, 0.0)), ("Head", (0.0, 8.0, 0.0))], 3)
    for side, sx in (("Left", 1.0), ("Right", -1.0)):
        offs = [(sx * 4, 12.0, 0.0), (sx * 12, 0.0, 0.0), (sx * 28, 0.0, 0.0), (sx * 25, 0.0, 0.0)]
        chain([(side + n, o) for n, o in zip(_ARM, offs, strict=True)], 3)
    lines.extend(["    }", "  }"])
    for side, sx in (("Left", 1.0), ("Right", -1.0)):
        offs = [(sx * 9, 0.0, 0.0), (0.0, -42.0, 0.0), (0.0, -40.0, 0.0)]
        chain([(side + n, o) for n, o in zip(_LEG, offs, strict=True)], 1)
    lines.append("}")
    lines.extend(["MOTION", f"Frames: {frames}", "Frame Time: 0.033333"])
    n_values = 6 + 3 * (joints - 1)
    for f in range(frames):
        row = [0.0, 90.0 + math.sin(f / 3.0), 0.0]
        row += [round(10.0 * math.sin(0.2 * f + i), 4) for i in range(n_values - 3)]
        lines.append(" ".join(f"{v:g}" for v in row))
    return "\n".join(lines) + "\n"


def _split(text: str) -> tuple[list[str], list[str]]:
    """(hierarchy lines up to and including MOTION, Frames and Frame Time; motion rows)."""
    lines = text.splitlines()
    m = next((i for i, ln in enumerate(lines) if ln.strip().upper() == "MOTION"), len(lines))
    head = lines[: m + 3]
    return head, lines[m + 3 :]


def _join(head: list[str], rows: list[str]) -> str:
    return "\n".join(head + rows) + "\n"


def _where(lines: list[str], pattern: str) -> list[int]:
    rx = re.compile(pattern)
    return [i for i, ln in enumerate(lines) if rx.search(ln)]


Mutator = Callable[[str, random.Random], str]
LineEdit = Callable[[list[str], int, list[int], list[str], random.Random], str]


def _line_mutator(pattern: str, *, first: bool = False) -> Callable[[LineEdit], Mutator]:
    """A mutator that rewrites one hierarchy line matching ``pattern`` (a random one, or the
    first): the decorated ``edit(head, i, idx, rows, rng)`` returns the new ``head[i]`` (``idx``:
    all the matching lines); text without such a line is returned unchanged."""

    def wrap(edit: LineEdit) -> Mutator:
        @functools.wraps(edit)
        def mutator(text: str, rng: random.Random) -> str:
            head, rows = _split(text)
            idx = _where(head, pattern)
            if not idx:
                return text
            i = idx[0] if first else rng.choice(idx)
            head[i] = edit(head, i, idx, rows, rng)
            return _join(head, rows)

        return mutator

    return wrap


@_line_mutator(r"^\s*CHANNELS\b")
def mut_channels(
    head: list[str], i: int, idx: list[int], rows: list[str], rng: random.Random
) -> str:
    """A CHANNELS count that does not match its names (or the rows), a name unknown or twice."""
    parts = head[i].split()
    n, names = parts[1], parts[2:]
    how = rng.choice(("count", "count", "drop_name", "add_name", "unknown", "repeat"))
    if how == "count":
        n = rng.choice(("0", "-1", "1", "2", "7", "9", "100", "2147483648", "x", "3.5", ""))
    elif how == "drop_name" and names:
        names = names[:-1]
        n = str(len(names)) if rng.random() < 0.5 else n
    elif how == "add_name":
        names = [*names, rng.choice(("Xrotation", "Wrotation", "Xposition", "Zscale"))]
        n = str(len(names)) if rng.random() < 0.5 else n
    elif how == "unknown" and names:
        names[rng.randrange(len(names))] = rng.choice(("Wrotation", "xrotation", "X", "", "Xpos"))
    elif names:
        names[rng.randrange(len(names))] = names[0]
    return " ".join(["  CHANNELS", n, *names])


def mut_braces(text: str, rng: random.Random) -> str:
    """A brace line dropped or doubled, or one added at the end of the hierarchy."""
    head, rows = _split(text)
    idx = _where(head, r"^\s*[{}]\s*$")
    how = rng.choice(("drop", "drop", "dup", "extra_close", "extra_open"))
    if how in ("drop", "dup") and idx:
        i = rng.choice(idx)
        if how == "drop":
            del head[i]
        else:
            head.insert(i, head[i])
    else:
        m = next((i for i, ln in enumerate(head) if ln.strip().upper() == "MOTION"), len(head))
        head.insert(m, "}" if how == "extra_close" else "{")
    return _join(head, rows)


@_line_mutator(r"^\s*(JOINT|ROOT)\b")
def mut_joint_names(
    head: list[str], i: int, idx: list[int], rows: list[str], rng: random.Random
) -> str:
    """A joint renamed to another joint's name, emptied, made huge, or given spaces."""
    kw = head[i].split()[0]
    others = [head[j].split()[-1] for j in idx if j != i and len(head[j].split()) > 1]
    name = rng.choice((*others, *others, "", "A B", "x" * 10_000, "End", "Site", "{"))
    return f"{kw} {name}".rstrip()


@_line_mutator(r"^\s*Frames\s*:", first=True)
def mut_frames(head: list[str], i: int, idx: list[int], rows: list[str], rng: random.Random) -> str:
    """``Frames:`` not the number of rows, or not a number."""
    n = len(rows)
    value = rng.choice(
        (n - 1, n + 1, 0, -1, 2 * n, 10**9, 2**31, 2**63, 2**64, "", "x", "1e3", "2.5", "0x10")
    )
    return f"Frames: {value}"


@_line_mutator(r"^\s*Frame\s+Time\s*:", first=True)
def mut_frame_time(
    head: list[str], i: int, idx: list[int], rows: list[str], rng: random.Random
) -> str:
    """``Frame Time:`` zero, negative, non-finite, tiny, huge or not a number."""
    value = rng.choice(
        (
            "0",
            "1e300",
            "-1",
            "nan",
            "inf",
            "-inf",
            "1e-300",
            "1e-5",
            "0.0001",
            "10",
            "10.5",
            "",
            "x",
            "1,5",
            "0x10",
            "-0",
            "1e400",
        )
    )
    return f"Frame Time: {value}"


def mut_rows(text: str, rng: random.Random) -> str:
    """Motion rows dropped, repeated (thousands, the frame count kept or updated), too short,
    too long, with non-finite, huge or non-numeric values, or blank lines between them."""
    head, rows = _split(text)
    if not rows:
        return text
    how = rng.choice(("drop", "repeat", "short", "long", "value", "value", "blank", "tabs"))
    i = rng.randrange(len(rows))
    if how == "drop":
        del rows[i]
    elif how == "repeat":
        k = min(rng.choice((10, 1000, 20_000)), max(1, (4 << 20) // (len(rows[i]) + 1)))
        rows[i:i] = [rows[i]] * k
        if rng.random() < 0.5:
            head = [f"Frames: {len(rows)}" if re.match(r"\s*Frames\s*:", h) else h for h in head]
    elif how == "short":
        vals = rows[i].split()
        rows[i] = " ".join(vals[: rng.randrange(len(vals))])
    elif how == "long":
        rows[i] = rows[i] + " 0" * rng.choice((1, 3, 1000))
    elif how == "value":
        vals = rows[i].split()
        j = rng.randrange(len(vals))
        vals[j] = rng.choice(("nan", "inf", "-inf", "1e308", "-1e308", "1e400", "x", "1,5", "--1"))
        rows[i] = " ".join(vals)
    elif how == "blank":
        rows.insert(i, rng.choice(("", "   ", "\t")))
    else:
        rows[i] = rows[i].replace(" ", "\t")
    return _join(head, rows)


@_line_mutator(r"^\s*OFFSET\b")
def mut_offsets(
    head: list[str], i: int, idx: list[int], rows: list[str], rng: random.Random
) -> str:
    """An OFFSET with too few or too many values, non-finite, huge or not numbers."""
    value = rng.choice(("0 0", "0 0 0 0", "nan 0 0", "1e308 1e308 1e308", "inf 0 0", "", "a b c"))
    return f"  OFFSET {value}"


def mut_big_tree(text: str, rng: random.Random) -> str:
    """A chain of joints thousands deep, or thousands of sibling joints, under the root; the
    motion rows widened by three zeros per new joint (so counts still match) or not."""
    head, rows = _split(text)
    idx = _where(head, r"^\s*CHANNELS 6\b")
    if not idx:
        return text
    at = idx[0] + 1
    n = rng.choice((10, 200, 1000, 5000))
    n = max(10, min(n, (8 << 20) // (6 * len(rows) + 1)))  # the widened rows: 8 MB at most
    new: list[str] = []
    if rng.random() < 0.5:  # a chain: JOINT c0 { ... JOINT c1 { ... } }
        for k in range(n):
            new += [f"JOINT c{k}", "{", "OFFSET 0 1 0", f"CHANNELS 3 {_ROT}"]
        new += ["End Site", "{", "OFFSET 0 1 0", "}"] + ["}"] * n
    else:
        for k in range(n):
            new += [f"JOINT s{k}", "{", "OFFSET 0 1 0", f"CHANNELS 3 {_ROT}"]
            new += ["End Site", "{", "OFFSET 0 1 0", "}", "}"]
    head[at:at] = new
    if rng.random() < 0.8:
        extra = " 0" * (3 * n)
        rows = [r + extra for r in rows]
    return _join(head, rows)


def mut_keywords(text: str, rng: random.Random) -> str:
    """A second ROOT, MOTION or HIERARCHY missing or twice, keywords in lower case, an End
    Site with channels or children."""
    head, rows = _split(text)
    how = rng.choice(("root2", "no_motion", "motion2", "no_hierarchy", "lower", "endsite"))
    if how == "root2":
        m = next((i for i, ln in enumerate(head) if ln.strip().upper() == "MOTION"), len(head))
        block = head[1:m]
        head[m:m] = block
        rows = [r + " " + r for r in rows] if rng.random() < 0.5 else rows
    elif how == "no_motion":
        head = [h for h in head if h.strip().upper() != "MOTION"]
    elif how == "motion2":
        head = [*head, "MOTION", "Frames: 1", "Frame Time: 0.03"]
    elif how == "no_hierarchy":
        head = head[1:]
    elif how == "lower":
        i = rng.randrange(len(head))
        head[i] = head[i].lower()
    else:
        idx = _where(head, r"^\s*End Site")
        if idx:
            i = rng.choice(idx)
            add = rng.choice((f"CHANNELS 3 {_ROT}", "JOINT Extra\n{\nOFFSET 0 1 0\n}"))
            head.insert(i + 2, add)
    return _join(head, rows)


MUTATORS: dict[str, Mutator] = {
    "channels": mut_channels,
    "braces": mut_braces,
    "joint_names": mut_joint_names,
    "frames": mut_frames,
    "frame_time": mut_frame_time,
    "rows": mut_rows,
    "offsets": mut_offsets,
    "big_tree": mut_big_tree,
    "keywords": mut_keywords,
}
"""Name -> mutator of BVH text."""

_WEIGHTS = {"channels": 2, "frames": 2, "frame_time": 2, "rows": 2}


def mutate(text: str, rng: random.Random) -> tuple[bytes, list[str]]:
    """One to three mutators applied to ``text``; the file's bytes and the mutators' names."""
    picked = pick_mutators(MUTATORS, _WEIGHTS, rng)
    for name in picked:
        # a mutator with nothing to change here (an empty row, no such line) is skipped
        with contextlib.suppress(ValueError, IndexError):
            text = MUTATORS[name](text, rng)
    return text.encode("utf-8", "surrogatepass"), picked
