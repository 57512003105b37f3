"""The sanity battery's subtle degradations, tested paired: does any test see them?

For each leave-one-speaker-out fold of a dataset (default: the demo dataset ``make report``
writes, ``reports/work/datasets/human``), in the default ``kinematic`` space: the excess of a
degraded copy of test half A over the noise floor, ``FD(degraded A, B) - FD(A, B)``, with A and B
resampled by the same 6-s blocks for both distances (a paired block bootstrap, 400 draws), and
its bias-shifted 2.5 % lower bound. A degradation that a paired test cannot tell from the floor
(lower bound <= 0) cannot pass the battery's unpaired check either. Printed per fold; used for
the numbers in docs/metrics.md ("Why, measured").

Run: ``.venv/bin/python scripts/paired_battery.py [DATASET]``.
"""

from __future__ import annotations

import sys

import numpy as np

from gesturedata.dataset import read_dataset
from gesturedata.evaluation.reference import load_reference_trajectories
from gesturedata.evaluation.sanity import SUBTLE, degrade
from gesturedata.evaluation.scoring import _boot_stats, block_counts, fd_of_features, frechet_batch
from gesturedata.evaluation.space_runs import windows_and_blocks, windows_of
from gesturedata.evaluation.split import SplitSpec, make_folds
from gesturedata.metrics.feature_spaces import KinematicSpace
from gesturedata.robots import get_robot

DRAWS = 400
BLOCK_S = 6.0


def main(path: str = "reports/work/datasets/human") -> None:
    folds = make_folds(read_dataset(path), SplitSpec(method="leave-one-speaker-out"))
    units = folds[0].test_units
    rate, joints = float(units.rate_hz), tuple(units.joints)
    lower, upper, _ = get_robot(units.robot).limits(joints)
    ref, _ = load_reference_trajectories("builtin", rate_hz=rate, joints=joints)
    space = KinematicSpace(rate_hz=rate)
    w = space.window
    fitted = space.fit(windows_of(ref, w, 1), np.random.default_rng(0))
    for fold in folds:
        items, blocks = windows_and_blocks(
            list(fold.test.values()), w, units.unit_length, block_frames=round(BLOCK_S * rate)
        )
        h = items.shape[0] // 2
        a, b = items[:h], items[h : 2 * h]
        fa, fb = fitted.transform(a), fitted.transform(b)
        ca = block_counts(blocks[:h], DRAWS, 11)
        cb = block_counts(blocks[h : 2 * h], DRAWS, 12)
        mb, sb = _boot_stats(fb, cb)
        floor = fd_of_features(fa, fb)
        floor_boot = frechet_batch(mb, sb, *_boot_stats(fa, ca))
        rng = np.random.default_rng(5)
        cells = []
        for kind in SUBTLE:
            bad = degrade(a.reshape(h, w, len(joints)), kind, lower=lower, upper=upper, rng=rng,
                          rate_hz=rate, joints=joints).reshape(h, -1)  # fmt: skip
            fd_bad = fitted.transform(bad)
            excess = fd_of_features(fd_bad, fb) - floor
            boot = frechet_batch(mb, sb, *_boot_stats(fd_bad, ca)) - floor_boot
            low = float(np.percentile(boot, 2.5) - (boot.mean() - excess))
            cells.append(f"{kind} {excess:+.2f} (lower bound {low:+.2f})")
        who = ", ".join(sorted(set(fold.test_speakers.values())))
        print(f"{who}: floor {floor:.2f}; " + "; ".join(cells))


if __name__ == "__main__":
    main(*sys.argv[1:2])
