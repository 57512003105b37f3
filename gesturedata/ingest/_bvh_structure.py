"""Which BVH joints are the hips, spine, neck, head, shoulders, elbows and wrists, found from the
kinematic tree and the motion, whatever the joints are called.

A human rig is a tree in which two *mirror pairs* of sibling subtrees stand out: the legs (two
subtrees of the same shape and about the same length hanging off the pelvis) and the arms (a pair
hanging off the upper spine, inside the pelvis's third subtree, the spine). From there:

- **pelvis** — the parent of the leg pair (the parent of the arm pair in a rig without legs);
- **chest** — the parent of the arm pair; the **neck chain** is the chest's longest other
  subtree, followed while it does not branch: its last joint is the **head** (a joint that
  branches into eyes or a jaw stops the chain), its first the **neck**; a chain of one joint is
  the head, and the neck is then placed (:func:`gesturedata.ingest._bvh.read_bvh`);
- each **arm** is followed to the joint where it branches into fingers (or ends): that is the
  **wrist**; the shoulder and elbow are the two joints before it that split the rest of the arm
  into two long, nearly equal bones (upper arm and forearm), which skips collar joints in front
  and twist joints in the bones;
- each **leg**: the hip, knee and ankle are the three joints with the two longest, nearly equal
  bones between them (thigh and shin), which skips hip-joint helpers and the toes.

Left and right come from the joint names where they say (``Left``/``L``/``_l``...; name lists
break ties), else from the motion: knees bend forward, elbows backward, toes point forward, and
the left side is up × forward. Bone lengths are straight-line distances between the joints,
median over the clip, so neither the rest pose nor twist joints matter.
"""

from __future__ import annotations

import itertools
import re
from dataclasses import dataclass

import numpy as np
import numpy.typing as npt

from gesturedata.ingest._bvh_parse import BvhHierarchy
from gesturedata.types import F64

__all__ = ["Structure", "find_structure", "side_of_name", "standing_stature", "up_from_motion"]


_PAIR_REACH = 0.2
"""A mirror pair counts when each subtree reaches at least this fraction of the tree's longest
root-to-leaf path (fingers, eyes and toes stay below it)."""
_PAIR_RATIO = 1.25
"""Largest ratio between the reaches of the two subtrees of a mirror pair."""
_MAX_PAIRS = 128
"""Mirror pairs kept, the longest first: arms and legs are among the first few on every rig of
``shared/data/bvh``; the legs search tries pairs against pairs, and a hand of 120 equal
fingers (7,140 pairs) took 3 s of CPU, 240 fingers most of a minute."""
_MAX_FRAMES = 2000
"""Frames (evenly spaced) the search looks at: enough for medians, bounded work for long clips."""
_STRAIGHT = 1.005
"""A span of a chain is one bone when its path is at most this much longer than its chord."""
_END_WORDS = ("end", "nub", "top", "tip", "site")
"""A chain's last joint with one of these words is an end marker, not the head or the wrist."""


@dataclass(frozen=True)
class Structure:
    """Roles found in a rig (indices into the FK point list: joints, then End Sites).

    Attributes
    ----------
    pelvis
        The joint the legs hang off (the arms' chest's root-most ancestor without legs).
    chest
        The joint the arms hang off.
    neck
        The first joint of the neck chain, or None when the chain is one joint (placed later).
    head
        The head joint (last joint of the neck chain).
    arms
        ``{"L": (shoulder, elbow, wrist), "R": ...}``.
    legs
        ``{"L": (hip, knee, ankle), "R": ...}``, empty when the rig has no legs.
    toes
        ``{"L": toe point, ...}``: the leaf the leg chain ends in, where it is below the ankle.
    sides_from
        ``"names"`` or ``"motion"``: what told left from right.
    """

    pelvis: int
    chest: int
    neck: int | None
    head: int
    arms: dict[str, tuple[int, int, int]]
    legs: dict[str, tuple[int, int, int]]
    toes: dict[str, int]
    sides_from: str


def _tokens(name: str) -> list[str]:
    base = name.rsplit(":", 1)[-1]
    parts = re.findall(r"[A-Z]+(?=[A-Z][a-z])|[A-Z]?[a-z]+|[A-Z]+|\d+", base)
    return [p.lower() for p in parts]


def side_of_name(name: str) -> str | None:
    """``"L"``, ``"R"`` or None: the side a joint name states (``LeftArm``, ``lShldr``,
    ``UpperArm_L``, ``upperarm01.l``, ``Bip01 L UpperArm``, ``b_r_arm``)."""
    toks = _tokens(name)
    left = any(t in ("l", "left", "lft") for t in toks)
    right = any(t in ("r", "right", "rt", "rgt") for t in toks)
    if left == right:
        return None
    return "L" if left else "R"


class _Tree:
    """Children, bone lengths and reaches of the FK points (joints, then End Sites)."""

    def __init__(self, hier: BvhHierarchy, pos: F64) -> None:
        n_j = len(hier.names)
        n_e = len(hier.end_parents)
        self.n_joints = n_j
        self.names = list(hier.names) + list(hier.end_site_names())
        self.parent = np.concatenate([hier.parents, hier.end_parents]).astype(int)
        self.children: list[list[int]] = [[] for _ in range(n_j + n_e)]
        for k, p in enumerate(self.parent.tolist()):
            if p >= 0:
                self.children[p].append(k)
        self.pos = pos
        self.bone = np.zeros(n_j + n_e)
        for k, p in enumerate(self.parent.tolist()):
            if p >= 0:
                self.bone[k] = self.dist(p, k)
        # reach: the longest path down to a leaf; shape: the subtree's shape as a string
        self.reach = np.zeros(n_j + n_e)
        self.shape = [""] * (n_j + n_e)
        self.size = np.ones(n_j + n_e, dtype=int)
        for k in reversed(range(n_j + n_e)):
            kids = self.children[k]
            if kids:
                self.reach[k] = max(self.bone[c] + self.reach[c] for c in kids)
                self.size[k] = 1 + sum(int(self.size[c]) for c in kids)
            self.shape[k] = "(" + ",".join(sorted(self.shape[c] for c in kids)) + ")"

    def dist(self, a: int, b: int) -> float:
        """Median straight-line distance between two points over the clip, file units."""
        d = np.linalg.norm(self.pos[:, a] - self.pos[:, b], axis=-1)
        return float(np.median(d))

    def is_joint(self, k: int) -> bool:
        return k < self.n_joints

    def joint_children(self, k: int) -> list[int]:
        return [c for c in self.children[k] if self.is_joint(c)]

    def ancestors(self, k: int) -> list[int]:
        out = []
        p = int(self.parent[k])
        while p >= 0:
            out.append(p)
            p = int(self.parent[p])
        return out

    def within(self, k: int, top: int) -> bool:
        return k == top or top in self.ancestors(k)

    def descend(self, k: int) -> list[int]:
        """From ``k`` down through single joint children (the longest when several would tie)
        to the first joint that branches or ends; an end-marker joint at the end is dropped."""
        chain = [k]
        while True:
            kids = self.joint_children(chain[-1])
            if len(kids) != 1:
                break
            chain.append(kids[0])
        if len(chain) > 1 and not self.joint_children(chain[-1]):
            last = _tokens(self.names[chain[-1]])
            if any(w in last for w in _END_WORDS):
                chain.pop()
        return chain

    def longest_path(self, k: int) -> list[int]:
        """From ``k`` down the child of longest reach at every step, to a leaf."""
        path = [k]
        while self.children[path[-1]]:
            kids = self.children[path[-1]]
            path.append(max(kids, key=lambda c: self.bone[c] + self.reach[c]))
        return path


def _pairs(tree: _Tree) -> list[tuple[int, int, int]]:
    """Mirror pairs (parent, a, b) of sibling subtrees, longest reach first; at most
    :data:`_MAX_PAIRS` (the longest), so that the search for legs and arms stays bounded."""
    top = float(max(tree.reach[k] for k in range(tree.n_joints) if tree.parent[k] < 0))
    out: list[tuple[float, int, int, int]] = []
    for p in range(tree.n_joints):
        kids = tree.joint_children(p)
        if len(kids) < 2:
            continue
        # every pair (a, b) of siblings at once, a before b: same subtree shape, the shorter
        # reach at least _PAIR_REACH of the rig's, the longer within _PAIR_RATIO of it
        # (min/max as Python's min(ra, rb)/max(ra, rb): ra unless rb is smaller/larger)
        r = tree.bone[kids] + tree.reach[kids]
        ra, rb = r[:, None], r[None, :]
        lo = np.where(rb < ra, rb, ra)
        hi = np.where(rb > ra, rb, ra)
        _, shape = np.unique([tree.shape[c] for c in kids], return_inverse=True)
        keep = (shape[:, None] == shape[None, :]) & ~(lo < _PAIR_REACH * top)
        keep &= ~(hi > _PAIR_RATIO * lo)
        ia, ib = np.nonzero(np.triu(keep, 1))
        if len(ia) > _MAX_PAIRS:  # the longest of this parent (ties in file order)
            order = np.argsort(-lo[ia, ib], kind="stable")[:_MAX_PAIRS]
            ia, ib = ia[np.sort(order)], ib[np.sort(order)]
        out.extend(
            (float(lo[i, j]), p, kids[i], kids[j])
            for i, j in zip(ia.tolist(), ib.tolist(), strict=True)
        )
    out.sort(key=lambda t: -t[0])
    return [(p, a, b) for _, p, a, b in out[:_MAX_PAIRS]]


def _balanced(a: float, b: float) -> float:
    """Score of two bones meant to be about equal and long (upper arm / forearm)."""
    return min(a, b) - 0.5 * abs(a - b)


def _straight(tree: _Tree, chain: list[int], i: int, k: int) -> bool:
    """Whether the chain from ``chain[i]`` to ``chain[k]`` is one straight bone over the clip
    (twist joints inside it, nothing that bends): path length within ``_STRAIGHT`` of the
    straight-line distance at the median frame."""
    if k - i == 1:
        return True
    p = tree.pos[:, chain[i : k + 1]]
    path = np.linalg.norm(np.diff(p, axis=1), axis=-1).sum(axis=1)
    direct = np.linalg.norm(p[:, -1] - p[:, 0], axis=-1)
    with np.errstate(invalid="ignore", divide="ignore"):
        ratio = np.where(direct > 0, path / direct, np.inf)
    return bool(np.median(ratio) <= _STRAIGHT)


def _two_bones(tree: _Tree, chain: list[int], ends: list[int]) -> tuple[int, int, int] | None:
    """(top, middle, end) along ``chain`` with ``end`` one of ``ends`` (chain positions): two
    straight spans, long and about equal (upper arm and forearm, thigh and shin)."""
    best: tuple[float, int, int, int] | None = None
    for k in ends:
        for j in range(1, k):
            if not _straight(tree, chain, j, k):
                continue
            for i in range(j):
                if not _straight(tree, chain, i, j):
                    continue
                score = _balanced(tree.dist(chain[i], chain[j]), tree.dist(chain[j], chain[k]))
                if best is None or score > best[0]:
                    best = (score, i, j, k)
    if best is None:
        return None
    return chain[best[1]], chain[best[2]], chain[best[3]]


def _arm(tree: _Tree, top: int) -> tuple[int, int, int] | None:
    chain = tree.descend(top)
    if len(chain) < 3:
        return None
    return _two_bones(tree, chain, [len(chain) - 1])


def _leg(tree: _Tree, top: int) -> tuple[tuple[int, int, int], int] | None:
    path = tree.longest_path(top)
    ends = [k for k in range(2, len(path)) if tree.is_joint(path[k])]
    found = _two_bones(tree, path, ends) if ends else None
    if found is None:
        return None
    return found, path[-1]


def _neck_chain(tree: _Tree, chest: int, arm_tops: tuple[int, int]) -> list[int] | None:
    others = [c for c in tree.joint_children(chest) if c not in arm_tops]
    if not others:
        return None
    start = max(others, key=lambda c: tree.bone[c] + tree.reach[c])
    return tree.descend(start)


def _name_sides(tree: _Tree, a: int, b: int) -> tuple[int, int] | None:
    """(left, right) of a mirror pair by the names in each subtree's top joints."""
    votes = 0
    for k, sign in ((a, 1), (b, -1)):
        for j in tree.descend(k)[:4]:
            s = side_of_name(tree.names[j])
            if s is not None:
                votes += sign if s == "L" else -sign
    if votes > 0:
        return a, b
    if votes < 0:
        return b, a
    return None


def _unit(v: F64) -> F64:
    n = np.linalg.norm(v, axis=-1, keepdims=True)
    with np.errstate(invalid="ignore", divide="ignore"):
        out: F64 = np.where(n > 0, v / n, 0.0)
    return out


def up_from_motion(pos: F64, head: int, low: list[int]) -> tuple[str, F64]:
    """The signed axis along which the head stays above ``low`` (the ankles, else the pelvis)
    over the clip, ``("y", (0, 1, 0))``..., from (T, N, 3) positions: the axis of the largest
    component of the median head − low vector, with its sign."""
    d = np.median(pos[:, head] - pos[:, low].mean(axis=1), axis=0)
    k = int(np.argmax(np.abs(d)))
    v = np.zeros(3)
    v[k] = 1.0 if d[k] >= 0 else -1.0
    return ("-" if d[k] < 0 else "") + "xyz"[k], v


def _forward_cue(
    tree: _Tree,
    arms: tuple[tuple[int, int, int], ...],
    legs: tuple[tuple[int, int, int], ...],
    toes: tuple[int, ...],
) -> F64:
    """(T, 3) a vector pointing roughly forward: knees bend forward, elbows backward, toes point
    forward (each normalised per frame, so no one cue dominates by its length)."""
    p = tree.pos
    cue = np.zeros((p.shape[0], 3))
    for h, k, a in legs:
        cue += _unit(p[:, k] - 0.5 * (p[:, h] + p[:, a]))
    for s, e, w in arms:
        cue -= _unit(p[:, e] - 0.5 * (p[:, s] + p[:, w]))
    for (_, _, a), t in zip(legs, toes, strict=False):
        cue += _unit(p[:, t] - p[:, a])
    return cue


def find_structure(hier: BvhHierarchy, pos: F64, up: str | None = None) -> Structure | None:
    """The roles of a rig's joints from its tree and motion, or None when the tree is not a
    human one (no mirror pair of arms, an arm or neck chain too short, sides undecidable).

    Parameters
    ----------
    hier
        The skeleton.
    pos
        (T, J + E, 3) FK positions of joints and End Sites over the clip, file units.
    up
        The up axis when the user gave it (``"y"``, ``"-z"``...), else found from the motion.
    """
    step = max(1, pos.shape[0] // _MAX_FRAMES)
    pos = pos[::step]
    tree = _Tree(hier, pos)
    pairs = _pairs(tree)
    if not pairs:
        return None
    legs_pair: tuple[int, int, int] | None = None
    arms_pair: tuple[int, int, int] | None = None
    for p, a, b in pairs:  # legs: a pair with another pair inside the parent's other subtrees
        inner = [
            q
            for q in pairs
            if q[0] != p
            and tree.within(q[0], p)
            and not (tree.within(q[0], a) or tree.within(q[0], b))
        ]
        if inner:
            legs_pair = (p, a, b)
            arms_pair = inner[0]
            break
    if arms_pair is None:
        arms_pair = pairs[0]
    chest = arms_pair[0]
    arm_a, arm_b = _arm(tree, arms_pair[1]), _arm(tree, arms_pair[2])
    chain = _neck_chain(tree, chest, (arms_pair[1], arms_pair[2]))
    if arm_a is None or arm_b is None or chain is None:
        return None
    head = chain[-1]
    neck: int | None = chain[0] if len(chain) >= 2 else None
    if neck is None and "neck" in _tokens(tree.names[chest]):
        neck = chest
    leg_a = leg_b = None
    if legs_pair is not None:
        leg_a, leg_b = _leg(tree, legs_pair[1]), _leg(tree, legs_pair[2])
        if leg_a is None or leg_b is None:
            leg_a = leg_b = None
    pelvis = legs_pair[0] if legs_pair is not None and leg_a is not None else chest
    if pelvis == chest:
        ups = [k for k in tree.ancestors(chest) if tree.parent[k] < 0]
        pelvis = ups[0] if ups else chest
    sides = _name_sides(tree, arms_pair[1], arms_pair[2])
    leg_sides = _name_sides(tree, legs_pair[1], legs_pair[2]) if legs_pair is not None else None
    arm_of = {arms_pair[1]: arm_a, arms_pair[2]: arm_b}
    leg_of = {}
    if legs_pair is not None and leg_a is not None and leg_b is not None:
        leg_of = {legs_pair[1]: leg_a, legs_pair[2]: leg_b}
    sides_from = "names"
    if sides is None or (leg_of and leg_sides is None):
        low = [v[0][2] for v in leg_of.values()] or [pelvis]
        if up is None:
            _, up_v = up_from_motion(tree.pos, head, low)
        else:
            up_v = np.zeros(3)
            up_v["xyz".index(up[-1])] = -1.0 if up.startswith("-") else 1.0
        legs3 = tuple(v[0] for v in leg_of.values())
        toes = tuple(v[1] for v in leg_of.values())
        fwd = _forward_cue(tree, (arm_a, arm_b), legs3, toes)
        fwd = fwd - (fwd @ up_v)[:, None] * up_v
        left = np.cross(up_v, fwd)  # (T, 3)
        sa, sb = arm_a[0], arm_b[0]
        vote = float(np.median(np.einsum("ti,ti->t", pos[:, sa] - pos[:, sb], left)))
        if not abs(vote) > 0:
            return None
        if sides is None:
            sides = (arms_pair[1], arms_pair[2]) if vote > 0 else (arms_pair[2], arms_pair[1])
            sides_from = "motion"
        if leg_of and leg_sides is None:
            la, lb = legs_pair[1], legs_pair[2]  # type: ignore[index]
            ha, hb = leg_of[la][0][0], leg_of[lb][0][0]
            lv = float(np.median(np.einsum("ti,ti->t", pos[:, ha] - pos[:, hb], left)))
            leg_sides = (la, lb) if lv > 0 else (lb, la)
            sides_from = "motion"
    arms = {"L": arm_of[sides[0]], "R": arm_of[sides[1]]}
    legs: dict[str, tuple[int, int, int]] = {}
    toes_of: dict[str, int] = {}
    if leg_of and leg_sides is not None:
        for s, top in zip("LR", leg_sides, strict=True):
            legs[s] = leg_of[top][0]
            toes_of[s] = leg_of[top][1]
    return Structure(pelvis, chest, neck, head, arms, legs, toes_of, sides_from)


_STATURE_PER_LEG_AND_SPINE = 1.13
"""Standing stature over (thigh + shin + the spine's bones from the pelvis to the head joint):
1.06–1.24 (median 1.13) on the eight human rigs in ``shared/data/bvh`` standing in their rest
pose (feet to head top)."""
_STATURE_PER_ARM = 3.2
"""Standing stature over (upper arm + forearm), for rigs without legs: 2.85–3.47 (median 3.2) on
the same rigs."""


def _median_dist(pos: F64, a: int, b: int) -> float:
    return float(np.median(np.linalg.norm(pos[:, a] - pos[:, b], axis=-1)))


def standing_stature(hier: BvhHierarchy, pos: F64, joints: dict[str, int]) -> tuple[float, str]:
    """The stature of the person standing, file units, from bone lengths (which no pose changes:
    a crouching rest pose or a clip spent sitting gives the same), and how it was estimated.

    With legs: ``1.13 × (thigh + shin + the spine's bones from the pelvis to the head joint)``;
    without: ``3.2 × (upper arm + forearm)`` (factors measured on the shared rigs). Bones are
    straight-line distances between the mapped joints, median over the clip.

    Parameters
    ----------
    hier
        The skeleton.
    pos
        (T, J + E, 3) forward-kinematics positions, file units.
    joints
        Point name -> joint index (``LHip``, ``LKnee``... as mapped).
    """
    j = joints
    arm = float(
        np.mean(
            [
                _median_dist(pos, j[f"{s}Shoulder"], j[f"{s}Elbow"])
                + _median_dist(pos, j[f"{s}Elbow"], j[f"{s}Wrist"])
                for s in "LR"
            ]
        )
    )
    legs = all(f"{s}{p}" in j for s in "LR" for p in ("Hip", "Knee", "Ankle"))
    if not legs:
        return _STATURE_PER_ARM * arm, "3.2 x (upper arm + forearm)"
    leg = float(
        np.mean(
            [
                _median_dist(pos, j[f"{s}Hip"], j[f"{s}Knee"])
                + _median_dist(pos, j[f"{s}Knee"], j[f"{s}Ankle"])
                for s in "LR"
            ]
        )
    )
    parents = hier.parents
    head = j["Head"]
    chain = [head]
    while parents[chain[-1]] >= 0:
        chain.append(int(parents[chain[-1]]))
    hips = {j["LHip"], j["RHip"]}
    pelvis = j.get("MidHip")
    if pelvis is None or pelvis not in chain:
        # the lowest common ancestor of the two hips on the head's chain
        up_l = {j["LHip"], *_ancestors(parents, j["LHip"])}
        up_r = {j["RHip"], *_ancestors(parents, j["RHip"])}
        common = [k for k in chain if k in up_l and k in up_r and k not in hips]
        pelvis = common[0] if common else chain[-1]
    spine = 0.0
    for child, parent in itertools.pairwise(chain):
        spine += _median_dist(pos, parent, child)
        if parent == pelvis:
            break
    return (
        _STATURE_PER_LEG_AND_SPINE * (leg + spine),
        "1.13 x (thigh + shin + spine from the pelvis to the head joint)",
    )


def _ancestors(parents: npt.NDArray[np.int64], k: int) -> list[int]:
    out = []
    p = int(parents[k])
    while p >= 0:
        out.append(p)
        p = int(parents[p])
    return out
