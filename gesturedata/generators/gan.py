"""Zabala et al.'s GAN: a generator from 100-dimensional uniform noise to one unit of movement.

The generator G maps noise z ~ U[-1, 1]^100 to one unit (L poses × J joints, flattened: 4 × 14 = 56
values for Pepper); the discriminator D judges 56-value units as real (from the dataset) or fake.
Units are scaled to [-1, 1] per joint with the training data's minimum and maximum (kept in the
model), so G ends in ``tanh`` and its samples map back inside the range the data covered.

Reading of the seed: section 3.3 gives the input sizes (noise 100, uniform in [-1, 1]; D input 56)
and the training set (2018 units); the layer sizes, activations and optimiser are in Fig. 6, an
image that did not survive the text extraction. We therefore use a standard fully connected GAN of
that shape — G: 100 → 128 → 256 → 56 (LeakyReLU 0.2, tanh out); D: 56 → 256 → 128 → 1 (LeakyReLU
0.2, sigmoid out via the logit loss) — trained with Adam (lr 2e-4, β1 0.5) on the non-saturating
binary cross-entropy losses. Widths, epochs and optimiser settings are parameters.

torch is imported inside the methods only: listing or loading this module does not need it.

References
----------
Zabala U., Rodriguez I., Martínez-Otzeta J. M., Lazkano E. "Modeling and evaluating beat gestures
for social robots", section 3.3 and Fig. 6.
"""

from __future__ import annotations

import contextlib
import pickle
import time
from collections.abc import Iterator
from pathlib import Path
from typing import Any, ClassVar, Self

import numpy as np
import numpy.typing as npt

from gesturedata.errors import ModelError
from gesturedata.generators.base import (
    GeneratorBase,
    ProgressCallback,
    check_units,
    read_versioned_json,
    unit_shape,
    write_unit_meta,
)
from gesturedata.types import UnitSet

__all__ = ["GANGenerator"]

_FORMAT = 1
_WEIGHTS = "weights.pt"
_META = "gan.json"


def _torch() -> Any:
    try:
        import torch
    except ModuleNotFoundError as err:
        raise ModelError(
            f"the gan generator needs torch, which is not installed; "
            f"install it with: {GANGenerator.install_hint}",
            field="generator",
            value="gan",
        ) from err
    return torch


@contextlib.contextmanager
def _threads(torch: Any, n: int) -> Iterator[None]:
    before = torch.get_num_threads()
    torch.set_num_threads(n)
    try:
        yield
    finally:
        torch.set_num_threads(before)


def _networks(torch: Any, noise_dim: int, width: int, out_dim: int) -> tuple[Any, Any]:
    nn = torch.nn
    gen = nn.Sequential(
        nn.Linear(noise_dim, width),
        nn.LeakyReLU(0.2),
        nn.Linear(width, 2 * width),
        nn.LeakyReLU(0.2),
        nn.Linear(2 * width, out_dim),
        nn.Tanh(),
    )
    disc = nn.Sequential(
        nn.Linear(out_dim, 2 * width),
        nn.LeakyReLU(0.2),
        nn.Linear(2 * width, width),
        nn.LeakyReLU(0.2),
        nn.Linear(width, 1),
    )
    return gen, disc


class GANGenerator(GeneratorBase):
    """Generative adversarial network over flattened units (Zabala et al., section 3.3).

    Parameters
    ----------
    epochs
        Passes over the training units.
    batch_size
        Units per optimisation step.
    noise_dim
        Size of the uniform noise vector fed to G (the seed: 100).
    width
        Hidden width: G has layers ``width`` and ``2·width``, D ``2·width`` and ``width``.
    lr
        Adam learning rate of both networks.
    beta1
        Adam β1 of both networks.
    threads
        CPU threads torch uses while training and sampling (restored afterwards). These networks
        are small: one thread is fastest on a busy machine, and a fixed count keeps runs
        bit-identical.
    """

    name: ClassVar[str] = "gan"
    requires: ClassVar[tuple[str, ...]] = ("torch",)
    install_hint: ClassVar[str] = "pip install 'gesturedata[gan]'"
    defaults: ClassVar[dict[str, Any]] = {
        "epochs": 200,
        "batch_size": 64,
        "noise_dim": 100,
        "width": 128,
        "lr": 2e-4,
        "beta1": 0.5,
        "threads": 1,
    }

    def __init__(self, **params: Any) -> None:
        super().__init__(**params)
        for key in ("epochs", "batch_size", "noise_dim", "width", "threads"):
            if self.params[key] < 1:
                raise ModelError(
                    f"gan parameter {key} must be at least 1, got {self.params[key]}",
                    field=key,
                    value=self.params[key],
                )
        if not (self.params["lr"] > 0 and 0 <= self.params["beta1"] < 1):
            raise ModelError(
                f"gan needs lr > 0 and 0 <= beta1 < 1, got lr={self.params['lr']}, "
                f"beta1={self.params['beta1']}",
                field="lr",
            )
        self._gen: Any = None
        self._disc: Any = None
        self._shape: tuple[int, int] | None = None
        self._mid: npt.NDArray[np.float32] | None = None
        self._half: npt.NDArray[np.float32] | None = None

    # scaling: x_norm = (x - mid) / half per joint; a constant joint maps back to its value

    def _normalise(self, x: npt.NDArray[np.float32]) -> npt.NDArray[np.float32]:
        assert self._mid is not None and self._half is not None
        safe = np.where(self._half > 0, self._half, 1.0).astype(np.float32)
        out: npt.NDArray[np.float32] = ((x - self._mid) / safe).astype(np.float32)
        return out

    def _denormalise(self, y: npt.NDArray[np.float32]) -> npt.NDArray[np.float32]:
        assert self._mid is not None and self._half is not None
        out: npt.NDArray[np.float32] = (self._mid + y * self._half).astype(np.float32)
        return out

    def fit(
        self, units: UnitSet, rng: np.random.Generator, progress: ProgressCallback | None = None
    ) -> dict[str, Any]:
        """Train G and D on ``units`` ((N, L, J) float32).

        Every random choice (weight initialisation, batch order, noise) comes from a torch seed
        drawn from ``rng``; the global torch random state is left as it was.

        Returns
        -------
        dict
            ``{"epochs", "steps", "seconds", "seed", "curves": {"d_loss", "g_loss", "d_real",
            "d_fake"}, "curve_groups"}``: per-epoch mean losses (nats) and mean D outputs
            (probabilities) on real and generated units; ``curve_groups`` tells ``train`` which
            curves share a plot panel.
        """
        torch = _torch()
        arr = check_units(self.name, units)
        n, length, n_joints = arr.shape
        self._shape = (length, n_joints)
        lo = arr.min(axis=(0, 1))
        hi = arr.max(axis=(0, 1))
        self._mid = ((lo + hi) / 2).astype(np.float32)
        self._half = ((hi - lo) / 2).astype(np.float32)
        data = self._normalise(arr).reshape(n, length * n_joints)
        p = self.params
        seed = int(rng.integers(0, 2**63 - 1))
        curves: dict[str, list[float]] = {"d_loss": [], "g_loss": [], "d_real": [], "d_fake": []}
        t0 = time.perf_counter()
        steps = 0
        with torch.random.fork_rng(devices=[]), _threads(torch, p["threads"]):
            torch.manual_seed(seed)
            gen, disc = _networks(torch, p["noise_dim"], p["width"], length * n_joints)
            g_opt = torch.optim.Adam(gen.parameters(), lr=p["lr"], betas=(p["beta1"], 0.999))
            d_opt = torch.optim.Adam(disc.parameters(), lr=p["lr"], betas=(p["beta1"], 0.999))
            bce = torch.nn.BCEWithLogitsLoss()
            real_all = torch.from_numpy(data)
            batch = min(p["batch_size"], n)
            for epoch in range(p["epochs"]):
                order = torch.randperm(n)
                sums = np.zeros(4)
                n_batches = 0
                for start in range(0, n - batch + 1, batch):
                    real = real_all[order[start : start + batch]]
                    ones = torch.ones(batch, 1)
                    zeros = torch.zeros(batch, 1)
                    noise = torch.rand(batch, p["noise_dim"]) * 2 - 1
                    fake = gen(noise)
                    d_opt.zero_grad()
                    real_logit = disc(real)
                    fake_logit = disc(fake.detach())
                    d_loss = bce(real_logit, ones) + bce(fake_logit, zeros)
                    d_loss.backward()
                    d_opt.step()
                    g_opt.zero_grad()
                    g_loss = bce(disc(fake), ones)
                    g_loss.backward()
                    g_opt.step()
                    with torch.no_grad():
                        sums += [
                            float(d_loss),
                            float(g_loss),
                            float(torch.sigmoid(real_logit).mean()),
                            float(torch.sigmoid(fake_logit).mean()),
                        ]
                    n_batches += 1
                    steps += 1
                for key, value in zip(curves, sums / max(n_batches, 1), strict=True):
                    curves[key].append(float(value))
                if not np.isfinite(curves["d_loss"][-1] + curves["g_loss"][-1]):
                    raise ModelError(
                        f"gan training diverged at epoch {epoch + 1} (non-finite loss); "
                        "lower lr (e.g. --set lr=1e-4)",
                        field="lr",
                        value=p["lr"],
                    )
                if progress is not None:
                    progress(epoch + 1, p["epochs"])
        self._gen, self._disc = gen.eval(), disc.eval()
        return {
            "epochs": p["epochs"],
            "steps": steps,
            "seconds": round(time.perf_counter() - t0, 3),
            "seed": seed,
            "curves": curves,
            "curve_groups": {
                "BCE loss (nats)": ["d_loss", "g_loss"],
                "mean D output (probability real)": ["d_real", "d_fake"],
            },
        }

    def sample(self, n: int, rng: np.random.Generator) -> npt.NDArray[np.float32]:
        """``n`` units, (n, L, J) float32: G fed uniform noise in [-1, 1] drawn from ``rng``."""
        if self._gen is None or self._shape is None:
            raise ModelError("the gan generator is not trained; call fit or load first")
        if n < 0:
            raise ModelError(f"cannot sample {n} units", field="n", value=n)
        torch = _torch()
        noise = rng.uniform(-1.0, 1.0, size=(n, self.params["noise_dim"])).astype(np.float32)
        with torch.no_grad(), _threads(torch, self.params["threads"]):
            y = self._gen(torch.from_numpy(noise)).numpy().astype(np.float32)
        return self._denormalise(y.reshape(n, *self._shape))

    def save(self, folder: Path) -> None:
        """Write ``weights.pt`` (torch state dicts, tensors only) and ``gan.json`` (parameters,
        unit shape, per-joint scaling)."""
        if self._gen is None or self._shape is None:
            raise ModelError("the gan generator is not trained; nothing to save")
        assert self._mid is not None and self._half is not None
        torch = _torch()
        folder = Path(folder)
        state = {"generator": self._gen.state_dict(), "discriminator": self._disc.state_dict()}
        torch.save(state, folder / _WEIGHTS)
        mid, half = self._mid.tolist(), self._half.tolist()
        write_unit_meta(folder / _META, _FORMAT, self.params, self._shape, mid=mid, half=half)

    @classmethod
    def load(cls, folder: Path) -> Self:
        """Read what :meth:`save` wrote; weights load with ``torch.load(weights_only=True)``."""
        torch = _torch()
        folder = Path(folder)
        meta = read_versioned_json(folder / _META, "the gan model", _FORMAT)
        model = cls(**meta["params"])
        length, n_joints = unit_shape(meta)
        model._shape = (length, n_joints)
        model._mid = np.asarray(meta["mid"], dtype=np.float32)
        model._half = np.asarray(meta["half"], dtype=np.float32)
        gen, disc = _networks(
            torch, model.params["noise_dim"], model.params["width"], length * n_joints
        )
        path = folder / _WEIGHTS
        try:
            state = torch.load(path, map_location="cpu", weights_only=True)
            gen.load_state_dict(state["generator"])
            disc.load_state_dict(state["discriminator"])
        except FileNotFoundError as err:
            raise ModelError(f"{path} is missing; train the model again", path=path) from err
        except pickle.UnpicklingError as err:
            raise ModelError(
                f"{path} holds more than tensors and is refused (weights_only=True); "
                "only load models you trained",
                path=path,
            ) from err
        except (RuntimeError, KeyError, EOFError, OSError, TypeError) as err:
            raise ModelError(
                f"{path} is not a gan state dict of the expected shapes ({err}); train again",
                path=path,
            ) from err
        model._gen, model._disc = gen.eval(), disc.eval()
        return model
