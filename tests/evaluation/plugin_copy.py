"""A third-party ``copy`` generator (entry point in a temporary ``*.dist-info``): it saves the
units it was trained on and samples them back in the order
``numpy.random.default_rng(SEED).permutation(N)`` — shuffled training units."""

from __future__ import annotations

from pathlib import Path

SOURCE = """
from pathlib import Path
import numpy as np

SEED = 0


class CopyGenerator:
    name = "copy"
    requires = ()
    install_hint = "pip install gd-copy-test"

    @classmethod
    def parameters(cls):
        return {}

    def __init__(self, **params):
        self.units = None

    def fit(self, units, rng):
        self.units = np.asarray(units.units, dtype=np.float32).copy()
        return {"n_units": int(self.units.shape[0])}

    def sample(self, n, rng):
        order = np.random.default_rng(SEED).permutation(self.units.shape[0])
        reps = int(np.ceil(n / order.size))
        return self.units[np.tile(order, reps)[:n]]

    def save(self, folder):
        np.save(Path(folder) / "units.npy", self.units, allow_pickle=False)

    @classmethod
    def load(cls, folder):
        model = cls()
        model.units = np.load(Path(folder) / "units.npy", allow_pickle=False)
        return model

    def describe(self):
        return {"name": self.name, "params": {}}
"""


def build_copy_plugin(site: Path) -> Path:
    """Write the package and its dist-info into ``site``."""
    pkg = site / "gd_copy_test"
    pkg.mkdir(parents=True)
    (pkg / "__init__.py").write_text(SOURCE)
    info = site / "gd_copy_test-0.1.0.dist-info"
    info.mkdir()
    (info / "METADATA").write_text("Metadata-Version: 2.1\nName: gd-copy-test\nVersion: 0.1.0\n")
    (info / "entry_points.txt").write_text(
        "[gesturedata.generators]\ncopy = gd_copy_test:CopyGenerator\n"
        "[gesturedata.feature_spaces]\nposvel_plugin = gd_copy_test:PosVel\n"
    )
    (info / "RECORD").write_text("")
    with (pkg / "__init__.py").open("a") as fh:
        fh.write(
            "\n\ndef PosVel(*, rate_hz, unit_length, **params):\n"
            "    from gesturedata.metrics.feature_spaces import PosVelSpace\n"
            "    return PosVelSpace(window=3 * unit_length, rate_hz=rate_hz, **params)\n"
        )
    return site
