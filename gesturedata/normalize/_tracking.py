"""Identity tracking of person slots: vectorised frame-to-frame links, then tracklet merging."""

from __future__ import annotations

from itertools import permutations

import numpy as np
import numpy.typing as npt

from gesturedata.types import F64, I64

_MAX_PERM_SLOTS = 5  # up to 5 slots the best permutation is found by enumeration (120)
_CHUNK = 16384  # frame pairs whose cost tensors are built at once


def torso_distance(a: F64, b: F64) -> F64:
    """Mean distance over the torso points valid in both, NaN where none is.

    ``a`` (..., M, D) and ``b`` (..., M, D) broadcast; returns (...)."""
    d = np.linalg.norm(a - b, axis=-1)
    ok = ~np.isnan(d)
    n = ok.sum(axis=-1)
    s = np.where(ok, d, 0.0).sum(axis=-1)
    with np.errstate(invalid="ignore", divide="ignore"):
        return np.where(n > 0, s / n, np.nan)


def frame_links(torso: F64, present: npt.NDArray[np.bool_], gate: float) -> I64:
    """(T, P) slot of the previous frame each slot continues, -1 for none.

    Between consecutive frames, the assignment minimising the summed torso distance (each
    distance capped at ``gate``, a capped pair counting as "no link") is found by enumerating
    slot permutations for all frame pairs at once; beyond ``_MAX_PERM_SLOTS`` slots per-frame
    Hungarian assignment is used.
    """
    t, p = present.shape
    links = np.full((t, p), -1, dtype=np.int64)
    if t < 2:
        return links
    perms = np.array(list(permutations(range(p))), dtype=np.int64) if p <= _MAX_PERM_SLOTS else None
    for lo in range(1, t, _CHUNK):
        hi = min(lo + _CHUNK, t)
        cur = torso[lo:hi, :, None]  # (n, P, 1, M, D)
        prev = torso[lo - 1 : hi - 1, None, :]  # (n, 1, P, M, D)
        dist = torso_distance(cur, prev)  # (n, P, P)
        both = present[lo:hi, :, None] & present[lo - 1 : hi - 1, None, :]
        usable = both & np.isfinite(dist) & (dist < gate)
        cost = np.where(usable, dist, gate)
        if perms is not None:
            total = cost[:, np.arange(p), perms].sum(axis=-1)  # (n, P!)
            best = perms[np.argmin(total, axis=1)]  # (n, P)
        else:
            from scipy.optimize import linear_sum_assignment  # ~0.5 s to import: when needed

            best = np.empty((hi - lo, p), dtype=np.int64)
            for i in range(hi - lo):  # many slots: rare, one small assignment per frame
                _, best[i] = linear_sum_assignment(cost[i])
        ok = np.take_along_axis(usable, best[:, :, None], axis=2)[:, :, 0]
        links[lo:hi] = np.where(ok, best, -1)
    return links


def tracklet_labels(links: I64, present: npt.NDArray[np.bool_]) -> I64:
    """(T, P) tracklet id per present slot (chains of links), -1 for empty slots."""
    t, p = links.shape
    node = np.arange(t * p, dtype=np.int64).reshape(t, p)
    pred = np.where(links >= 0, node - p + np.maximum(links, 0) - np.arange(p), -1).ravel()
    root = np.where(pred < 0, np.arange(t * p), pred)
    while True:  # pointer jumping: about log2(T) vectorised rounds
        nxt = root[root]
        if np.array_equal(nxt, root):
            break
        root = nxt
    root = root.reshape(t, p)
    out = np.full((t, p), -1, dtype=np.int64)
    roots = root[present]
    _, compact = np.unique(roots, return_inverse=True)
    out[present] = compact
    return out


def merge_tracklets(
    labels: I64, torso: F64, times: F64, gate: float, max_lost_s: float
) -> npt.NDArray[np.int32]:
    """Join tracklets separated by missed frames into tracks (one loop over tracklets).

    A tracklet continues the track whose end, predicted at that track's last velocity, is
    nearest its first torso (below ``gate``) among the tracks that ended before it started and
    at most ``max_lost_s`` earlier; tracklets starting in the same frame are assigned jointly.
    """
    n = int(labels.max()) + 1 if labels.size and labels.max() >= 0 else 0
    ids = np.full(labels.shape, -1, dtype=np.int32)
    if n == 0:
        return ids
    f_idx, s_idx = np.nonzero(labels >= 0)
    lab = labels[f_idx, s_idx]
    order = np.lexsort((f_idx, lab))
    lab, f_idx, s_idx = lab[order], f_idx[order], s_idx[order]
    first = np.searchsorted(lab, np.arange(n), side="left")
    last = np.searchsorted(lab, np.arange(n), side="right") - 1
    start_f, end_f = f_idx[first], f_idx[last]
    start_pos = torso[start_f, s_idx[first]]
    end_pos = torso[end_f, s_idx[last]]
    before = np.maximum(last - 1, first)
    dt = times[end_f] - times[f_idx[before]]
    with np.errstate(invalid="ignore", divide="ignore"):
        vel = np.where(
            (dt > 0)[:, None, None],
            (end_pos - torso[f_idx[before], s_idx[before]]) / dt[:, None, None],
            0.0,
        )
    vel = np.nan_to_num(vel)
    track_of = np.full(n, -1, dtype=np.int64)
    # per track: the tracklet it ended with
    track_end: list[int] = []
    by_start = np.argsort(start_f, kind="stable")
    i = 0
    while i < n:
        j = i
        while j < n and start_f[by_start[j]] == start_f[by_start[i]]:
            j += 1
        group = by_start[i:j]
        t0 = times[start_f[group[0]]]
        cand = [
            k
            for k, e in enumerate(track_end)
            if end_f[e] < start_f[group[0]] and t0 - times[end_f[e]] <= max_lost_s
        ]
        if cand:
            ends = np.array([track_end[k] for k in cand])
            gap = (t0 - times[end_f[ends]])[:, None, None]
            pred = end_pos[ends] + vel[ends] * gap  # (C, M, D)
            cost = torso_distance(start_pos[group][:, None], pred[None])  # (G, C)
            cost = np.where(np.isfinite(cost), cost, np.inf)
            finite = np.where(np.isfinite(cost), cost, 1e12)
            from scipy.optimize import linear_sum_assignment  # ~0.5 s to import: when needed

            rows, cols = linear_sum_assignment(finite)
            for r, c in zip(rows, cols, strict=True):
                if cost[r, c] < gate:
                    track_of[group[r]] = cand[c]
        for g in group:
            if track_of[g] < 0:
                track_of[g] = len(track_end)
                track_end.append(int(g))
            else:
                track_end[int(track_of[g])] = int(g)
        i = j
    ids[labels >= 0] = track_of[labels[labels >= 0]].astype(np.int32)
    return ids
