"""The study plan: which clips exist, which system each shows, and in which orders they play.

Windows: clip ``k`` of every system shows the same half-open time window
``[start_s + k * clip_s, start_s + (k + 1) * clip_s)`` of that system's timeline.

Orders (questionnaire versions) are counterbalanced with a balanced Latin square (Williams
design, :func:`williams_square`): with ``n`` conditions, each condition appears once at each
position and follows every other condition equally often (``n`` rows for even ``n``; for odd
``n`` the square and its mirror, ``2n`` rows). Two systems give Zabala et al.'s two orders
(A then B; B then A).

``single`` layout: the conditions are the systems; a version plays, for each window in turn,
one clip of every system in its row's order. ``pair`` layout (Ng-Thow-Hing et al.'s "Robot A" /
"Robot B" side by side): the conditions are the unordered pairs of systems; every pair is shown
in both left/right placements, and the versions are every Williams row over the pairs, once with
the first system of each pair on the left in even windows and once mirrored.

Clip names are neutral (``clip-01`` …), assigned in a seeded random order, so neither a name nor
its number says which system a clip shows; the key is the hidden manifest.
"""

from __future__ import annotations

from dataclasses import dataclass
from itertools import combinations

import numpy as np
import numpy.typing as npt

from gesturedata.errors import ConfigError

__all__ = ["LAYOUTS", "Clip", "StudyPlan", "make_plan", "order_of_systems", "williams_square"]

LAYOUTS: tuple[str, ...] = ("single", "pair")


def williams_square(n: int) -> npt.NDArray[np.int64]:
    """A balanced Latin square (Williams design) of ``n`` conditions.

    Parameters
    ----------
    n
        Number of conditions, ``n >= 1``.

    Returns
    -------
    ndarray
        (R, n) int: each row an order of the conditions 0 … n-1; ``R = n`` for even ``n`` and
        ``R = 2n`` for odd ``n > 1`` (the square and its rows reversed). Every condition stands
        at every position equally often, and every ordered pair of distinct conditions is
        adjacent (one right after the other) equally often.

    References
    ----------
    E. J. Williams (1949), "Experimental designs balanced for the estimation of residual effects
    of treatments", Australian Journal of Scientific Research A 2(2), 149–168.
    """
    if n < 1:
        raise ConfigError(f"a Latin square needs at least one condition, got {n}", value=n)
    # first row 0, 1, n-1, 2, n-2, ...; row r adds r modulo n
    first = [0]
    lo, hi = 1, n - 1
    take_lo = True
    while len(first) < n:
        first.append(lo if take_lo else hi)
        if take_lo:
            lo += 1
        else:
            hi -= 1
        take_lo = not take_lo
    base = (np.array(first)[None, :] + np.arange(n)[:, None]) % n
    if n % 2 == 1 and n > 1:
        base = np.concatenate([base, base[:, ::-1]])
    out: npt.NDArray[np.int64] = base.astype(np.int64)
    return out


@dataclass(frozen=True)
class Clip:
    """One stimulus video.

    Attributes
    ----------
    name
        Neutral name shown in the page and in the ratings (``clip-07``).
    systems
        The system shown (single) or the systems left ("Robot A") and right ("Robot B").
    window
        Index of the time window.
    start_s, stop_s
        The half-open window ``[start_s, stop_s)``, seconds on every system's timeline.
    """

    name: str
    systems: tuple[str, ...]
    window: int
    start_s: float
    stop_s: float

    def targets(self) -> tuple[str, ...]:
        """What a participant rates: the clip (single) or ``clip-07-A`` and ``clip-07-B``."""
        if len(self.systems) == 1:
            return (self.name,)
        return tuple(f"{self.name}-{side}" for side in "AB"[: len(self.systems)])


@dataclass(frozen=True)
class StudyPlan:
    """Clips and their counterbalanced orders.

    Attributes
    ----------
    layout
        ``"single"`` or ``"pair"``.
    systems
        System names, in the order given.
    clips
        Every clip, in name order.
    versions
        One tuple of clip names per questionnaire version (version ``i + 1``), in play order.
    clip_s, start_s
        Clip length and start of the first window, seconds.
    seed
        Seed of the neutral naming.
    """

    layout: str
    systems: tuple[str, ...]
    clips: tuple[Clip, ...]
    versions: tuple[tuple[str, ...], ...]
    clip_s: float
    start_s: float
    seed: int

    def clip(self, name: str) -> Clip:
        """The clip called ``name``."""
        return next(c for c in self.clips if c.name == name)


def _check_plan(
    durations_s: dict[str, float], n_clips: int, clip_s: float, start_s: float, layout: str
) -> None:
    if layout not in LAYOUTS:
        raise ConfigError(f"layout must be one of {LAYOUTS}, got {layout!r}", value=layout)
    if n_clips < 1 or not np.isfinite(clip_s) or clip_s <= 0 or start_s < 0:
        raise ConfigError(
            f"a plan needs at least one clip of a positive length from a start >= 0 s "
            f"(got {n_clips} clips of {clip_s} s from {start_s} s)",
            field="clips",
            value=n_clips,
        )
    if not durations_s:
        raise ConfigError("a plan needs at least one system", field="systems")
    if layout == "pair" and len(durations_s) < 2:
        raise ConfigError(
            "side-by-side pairs need at least two systems; use the single layout for one",
            field="layout",
            value=layout,
        )
    need = start_s + n_clips * clip_s
    for name, seconds in durations_s.items():
        if seconds + 1e-9 < need:
            fits = int(max(0.0, seconds - start_s) // clip_s)
            raise ConfigError(
                f"system {name!r} has {seconds:.2f} s of motion, but {n_clips} clips of "
                f"{clip_s:g} s from {start_s:g} s need {need:.2f} s; ask for at most {fits} clips, "
                "shorter clips, or generate more seconds for this system",
                field="clips",
                value={"system": name, "seconds": seconds, "clips": n_clips},
            )


def make_plan(
    durations_s: dict[str, float],
    *,
    n_clips: int = 1,
    clip_s: float = 60.0,
    start_s: float = 0.0,
    layout: str = "single",
    seed: int = 0,
) -> StudyPlan:
    """Plan the clips and the counterbalanced versions.

    Parameters
    ----------
    durations_s
        System name → seconds of motion (:attr:`SystemMotion.duration_s`), in display order.
    n_clips
        Clips (time windows) per system.
    clip_s
        Seconds per clip.
    start_s
        Start of the first window on every system's timeline, seconds.
    layout
        ``"single"`` (one system per clip) or ``"pair"`` (two side by side).
    seed
        Seed of the random assignment of neutral names.

    Raises
    ------
    ConfigError
        A plan that asks for more seconds than a system has (naming the system, its seconds and
        the clips), or a bad layout or count.
    """
    _check_plan(durations_s, n_clips, clip_s, start_s, layout)
    systems = tuple(durations_s)
    windows = [(start_s + k * clip_s, start_s + (k + 1) * clip_s) for k in range(n_clips)]
    # (systems shown, window) of every clip, then play orders as lists of those keys
    keys: list[tuple[tuple[str, ...], int]] = []
    orders: list[list[tuple[tuple[str, ...], int]]] = []
    if layout == "single":
        keys = [((s,), w) for w in range(n_clips) for s in systems]
        for row in williams_square(len(systems)):
            orders.append([((systems[i],), w) for w in range(n_clips) for i in row])
    else:
        pairs = list(combinations(range(len(systems)), 2))
        for row in williams_square(len(pairs)):
            for flip in (0, 1):
                order: list[tuple[tuple[str, ...], int]] = []
                for w in range(n_clips):
                    for p in row:
                        i, j = pairs[p]
                        left, right = (i, j) if (w + flip) % 2 == 0 else (j, i)
                        order.append(((systems[left], systems[right]), w))
                orders.append(order)
        keys = sorted({k for order in orders for k in order}, key=lambda k: (k[1], k[0]))
    rng = np.random.default_rng(seed)
    perm = rng.permutation(len(keys))
    width = max(2, len(str(len(keys))))
    names = {keys[int(i)]: f"clip-{n + 1:0{width}d}" for n, i in enumerate(perm)}
    clips = sorted((Clip(names[k], k[0], k[1], *windows[k[1]]) for k in keys), key=lambda c: c.name)
    versions = tuple(tuple(names[k] for k in order) for order in orders)
    return StudyPlan(layout, systems, tuple(clips), versions, float(clip_s), float(start_s), seed)


def order_of_systems(plan: StudyPlan, version: int) -> list[tuple[str, ...]]:
    """The systems of each clip of a version (1-based), in play order (for checks and tests)."""
    return [plan.clip(n).systems for n in plan.versions[version - 1]]
