"""The cross-validated evaluation (issue 24: `make report` within 3 minutes with the folds).

Four leave-one-speaker-out folds of the demo (60 s per speaker here, to keep the benchmark short)
with the human train part, the shuffled control and the random baseline as systems, every space,
the battery on. Baselines measured in the same run:

- every space scored with B draws large enough for Holm (what the protocol did before the battery
  gated it) against the gated protocol (the requested 200 draws, B only for the spaces that pass);
- every fold fitting its spaces anew against one fit cache shared by the folds (the reference is
  the same in every fold).

The numbers must not change with the cache (checked); the gated run differs only in the draws of
the spaces that fail the battery.
"""

from __future__ import annotations

import json
import tempfile
import warnings
from pathlib import Path
from typing import Any

from benchmarks._timing import timed


def _folds(tmp: Path) -> tuple[list[Any], Any, Any]:
    from gesturedata.dataset import ConvertOptions, convert, read_dataset
    from gesturedata.demo import write_demo
    from gesturedata.evaluation import SplitSpec, load_reference_trajectories, make_folds

    rec = tmp / "rec"
    write_demo(rec, duration_s=60.0)
    names = ("speaker_a.mcap", "speaker_b.bag", "speaker_c_openpose", "speaker_d_openpose")
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        convert([rec / n for n in names], tmp / "ds", ConvertOptions(fps=30.0))
    ds = read_dataset(tmp / "ds")
    ref, _ = load_reference_trajectories(
        "builtin", rate_hz=ds.units.rate_hz, joints=ds.units.joints, seed=0
    )
    return make_folds(ds, SplitSpec(method="leave-one-speaker-out")), ref, ds


def _systems(fold: Any) -> dict[str, Any]:
    from gesturedata.evaluation import continuous_system, played_system, random_units
    from gesturedata.evaluation.systems import shuffled_units

    u = fold.train_units
    kw = {
        "rate_hz": u.rate_hz,
        "joints": tuple(u.joints),
        "robot": u.robot,
        "transition": "minjerk",
    }
    return {
        "human": continuous_system("human", "train", fold.train, u),
        "shuffled": played_system("shuffled", "control", shuffled_units(fold, 0), **kw),
        "random": played_system("random", "baseline", random_units(u, u.n_units, 0), **kw),
    }


def _run(folds: list[Any], ref: Any, n_boot: int, cache: bool) -> list[Any]:
    from gesturedata.evaluation import Protocol, evaluate_systems

    shared: dict[tuple[str, ...], Any] | None = {} if cache else None
    protocol = Protocol(n_boot=n_boot, fits=3)
    return [evaluate_systems(f, _systems(f), ref, protocol, fit_cache=shared) for f in folds]


def main() -> bool:
    with tempfile.TemporaryDirectory() as d:
        folds, ref, _ = _folds(Path(d))
    full = timed(lambda: _run(folds, ref, 1700, cache=False))
    gated = timed(lambda: _run(folds, ref, 200, cache=False))
    cached = timed(lambda: _run(folds, ref, 200, cache=True))
    # compared as JSON text: NaN (the std over one fit of a deterministic space) equals itself
    same = all(
        json.dumps(a.systems["human"]["fgd_spaces"], sort_keys=True)
        == json.dumps(b.systems["human"]["fgd_spaces"], sort_keys=True)
        for a, b in zip(gated.value, cached.value, strict=True)
    )
    ranking = sorted({s for r in gated.value for s in r.pairwise_spaces})
    print(f"   4 folds x 3 systems x 4 spaces (3 fit seeds), battery on; ranking spaces: {ranking}")
    print(f"   every space with B = 1700 (before): {full.show()}")
    print(
        f"   B = 200, 1700 only where the battery passes: {gated.show()} -> "
        f"{full.wall_s / gated.wall_s:.1f}x"
    )
    print(
        f"   + one fit cache for the folds: {cached.show()} -> "
        f"{gated.wall_s / cached.wall_s:.1f}x; same numbers: {same}"
    )
    return same and cached.wall_s < full.wall_s
