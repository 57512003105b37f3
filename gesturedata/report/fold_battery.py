"""One fold's sanity battery of one feature space, as the report's tables and warnings read it
from the document's ``sanity`` section (written by :mod:`gesturedata.evaluation.sanity`; pooled
over folds, ``per_fold`` holds one per fold)."""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass

from gesturedata.evaluation.document import MetricsDocument

__all__ = ["FoldBattery", "fold_batteries"]


@dataclass(frozen=True)
class FoldBattery:
    """The numbers of one fold's battery in one space.

    Attributes
    ----------
    fold
        The fold's name (``""`` for a single split).
    ran
        Whether the battery has numbers (False: the space failed in this fold).
    noise_floor
        FGD of the human test part's first half in time against its second half (None when
        absent).
    noise_floor_hi
        The upper end of the noise floor's 95 % interval (0 when absent).
    fgd
        FGD against the second half of each degradation present and of ``human_train`` (the
        human train part; None or NaN when there is none, split ``none``).
    above_floor, worse_than_human_train
        Per degradation: whether its FGD lies above ``noise_floor_hi``, and above the human
        train part's.
    """

    fold: str
    ran: bool
    noise_floor: float | None
    noise_floor_hi: float
    fgd: Mapping[str, float | None]
    above_floor: Mapping[str, bool]
    worse_than_human_train: Mapping[str, bool]


def fold_batteries(doc: MetricsDocument, space: str) -> list[FoldBattery]:
    """The battery of ``space`` in every fold (one entry for a single split)."""
    from gesturedata.evaluation.sanity import DEGRADATIONS

    entry = (doc.get("sanity") or {}).get(space) or {}
    per_fold = entry["per_fold"].items() if "per_fold" in entry else [("", entry)]
    out: list[FoldBattery] = []
    for fold, raw in per_fold:
        b = raw or {}
        out.append(
            FoldBattery(
                fold=fold,
                ran="noise_floor" in b,
                noise_floor=b.get("noise_floor"),
                noise_floor_hi=b.get("noise_floor_ci95", [0, 0])[1],
                fgd={k: b[k] for k in (*DEGRADATIONS, "human_train") if k in b},
                above_floor=b.get("above_floor", {}),
                worse_than_human_train=b.get("worse_than_human_train", {}),
            )
        )
    return out
