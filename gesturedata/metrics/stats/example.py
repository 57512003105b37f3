"""A deterministic, SIMULATED example questionnaire shaped like the study of Zabala et al.
(2022), Table 3.

The ratings are drawn at random (seeded), not collected from people: they exist to exercise the
readers, the tests and ``gesturedata stats``. Each simulated participant rates two systems on the
six items of Zabala et al. (2022), section 4.2, on a five-point Likert scale; per-item means are
set near the paper's Table 3 so the example prints a table of the same shape.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import polars as pl

from gesturedata.util.files import atomic_file

__all__ = ["EXAMPLE_ITEMS", "EXAMPLE_SYSTEMS", "write_example_questionnaire"]

EXAMPLE_SYSTEMS = ("OpenPose_GAN", "OpenNI_GAN")
"""The two systems of Zabala et al. (2022), Table 3."""

EXAMPLE_ITEMS: dict[str, tuple[float, float]] = {
    "naturalness": (3.72, 3.36),
    "fluency": (3.98, 3.47),
    "appropriateness": (3.52, 3.27),
    "variability": (3.83, 3.19),
    "synchronization": (3.56, 3.49),
    "liking": (3.78, 3.44),
}
"""Item -> target means (system A, system B), from Zabala et al. (2022), Table 3."""


def write_example_questionnaire(
    path: str | Path, seed: int = 0, *, n_participants: int = 30
) -> Path:
    """Write a simulated wide-form questionnaire CSV (``{item}_{system}`` columns).

    Parameters
    ----------
    path
        Output CSV file.
    seed
        Seed of the ``numpy.random.Generator`` drawing the ratings (recorded in the file's
        ``note`` column).
    n_participants
        Number of simulated participants (rows).

    Returns
    -------
    pathlib.Path
        The file written. Columns: ``participant``, one ``{item}_{system}`` column per item and
        system (integers 1–5), and ``note`` saying the ratings are simulated.
    """
    rng = np.random.default_rng(seed)
    cols: dict[str, list[object]] = {
        "participant": [f"P{i + 1:02d}" for i in range(n_participants)]
    }
    # a per-participant leniency shared by both systems makes the ratings paired, like real ones
    leniency = rng.normal(0.0, 0.5, n_participants)
    for item, means in EXAMPLE_ITEMS.items():
        for system, mean in zip(EXAMPLE_SYSTEMS, means, strict=True):
            latent = mean + leniency + rng.normal(0.0, 0.6, n_participants)
            cols[f"{item}_{system}"] = np.clip(np.rint(latent), 1, 5).astype(int).tolist()
    cols["note"] = [f"simulated ratings (gesturedata example, seed {seed})"] * n_participants
    out = Path(path)
    with atomic_file(out) as tmp:
        pl.DataFrame(cols).write_csv(tmp)
    return out
