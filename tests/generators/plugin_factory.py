"""Build a third-party generator distribution in a folder, as ``pip install -t`` would lay it out.

The package ``gd_plugin_test`` holds ``BootstrapGenerator`` (training units resampled with
Gaussian jitter; arrays saved with ``numpy.save(allow_pickle=False)``), and the distribution
``gd-plugin-test`` 0.3.1 declares it under the entry-point group ``gesturedata.generators`` in its
``*.dist-info/entry_points.txt``. Nothing in gesturedata names it.
"""

from __future__ import annotations

from pathlib import Path

PLUGIN_SOURCE = '''
"""A third-party gesture generator: bootstrap resampling of training units with jitter."""

import json
from pathlib import Path

import numpy as np


class BootstrapGenerator:
    name = "bootstrap"
    requires = ()
    install_hint = "pip install gd-plugin-test"

    @classmethod
    def parameters(cls):
        return {"jitter": 0.01}

    def __init__(self, **params):
        unknown = set(params) - {"jitter"}
        if unknown:
            raise TypeError(f"unknown {unknown}")
        self.jitter = float(params.get("jitter", 0.01))
        self.units = None

    def fit(self, units, rng):
        self.units = np.asarray(units.units, dtype=np.float32).copy()
        return {"n_units": int(self.units.shape[0]), "jitter": self.jitter}

    def sample(self, n, rng):
        pick = rng.integers(0, self.units.shape[0], size=n)
        noise = rng.normal(0.0, self.jitter, size=(n, *self.units.shape[1:]))
        return (self.units[pick] + noise).astype(np.float32)

    def save(self, folder):
        np.save(Path(folder) / "units.npy", self.units, allow_pickle=False)
        (Path(folder) / "bootstrap.json").write_text(json.dumps({"jitter": self.jitter}))

    @classmethod
    def load(cls, folder):
        meta = json.loads((Path(folder) / "bootstrap.json").read_text())
        model = cls(**meta)
        model.units = np.load(Path(folder) / "units.npy", allow_pickle=False)
        return model

    def describe(self):
        return {"name": self.name, "params": {"jitter": self.jitter}}


from gesturedata.generators import GeneratorBase


class MeanPose(GeneratorBase):
    """The docs' example: subclasses gesturedata's optional base class."""

    name = "meanpose"
    requires = ()
    install_hint = "pip install gd-plugin-test"
    defaults = {"noise_rad": 0.05}

    def fit(self, units, rng):
        self.mean = units.units.mean(axis=0)
        return {"n_units": units.n_units}

    def sample(self, n, rng):
        noise = rng.normal(0, self.params["noise_rad"], (n, *self.mean.shape))
        return (self.mean + noise).astype(np.float32)

    def save(self, folder):
        np.save(Path(folder) / "mean.npy", self.mean, allow_pickle=False)
        (Path(folder) / "params.json").write_text(json.dumps(self.params))

    @classmethod
    def load(cls, folder):
        model = cls(**json.loads((Path(folder) / "params.json").read_text()))
        model.mean = np.load(Path(folder) / "mean.npy", allow_pickle=False)
        return model


class NeedsMissing(BootstrapGenerator):
    name = "needs_missing"
    requires = ("gd_surely_absent_module",)
    install_hint = "pip install 'gd-plugin-test[extra]'"
'''


def build_plugin(site: Path, *, broken_entry: bool = False) -> Path:
    """Write the package and its ``dist-info`` into ``site`` (a folder for ``sys.path``).

    Parameters
    ----------
    site
        Target folder (created).
    broken_entry
        Also declare ``broken = gd_plugin_test.nowhere:Gen`` (a module that does not exist).
    """
    pkg = site / "gd_plugin_test"
    pkg.mkdir(parents=True)
    (pkg / "__init__.py").write_text(PLUGIN_SOURCE)
    info = site / "gd_plugin_test-0.3.1.dist-info"
    info.mkdir()
    (info / "METADATA").write_text(
        "Metadata-Version: 2.1\nName: gd-plugin-test\nVersion: 0.3.1\n"
        "Summary: a third-party gesturedata generator for tests\n"
    )
    entries = [
        "[gesturedata.generators]",
        "bootstrap = gd_plugin_test:BootstrapGenerator",
        "needs_missing = gd_plugin_test:NeedsMissing",
        "meanpose = gd_plugin_test:MeanPose",
    ]
    if broken_entry:
        entries.append("broken = gd_plugin_test.nowhere:Gen")
    (info / "entry_points.txt").write_text("\n".join(entries) + "\n")
    (info / "RECORD").write_text("")
    return site
