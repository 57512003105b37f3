"""A learned feature space: a small autoencoder over windows of joint positions (torch).

GENEA's FGD embeds motion with an autoencoder trained on motion data; here the autoencoder is
trained on the reference set only (independent robot animations), never on the data it scores,
so it plays the role of Inception in FID. Its encoder's output (``latent`` numbers) is the feature.
Trained for a fixed number of steps on one CPU thread, seeded: the same reference and seed give
the same weights. Needs torch (``pip install torch``); without it, the space is reported as
unavailable, not silently dropped.

References
----------
Yoon et al., "Speech gesture generation from the trimodal context of text, audio, and speaker
identity", ACM TOG 2020 (FGD with an autoencoder's features); Kucherenko et al., GENEA 2022/2023.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np

from gesturedata.errors import MetricsError
from gesturedata.metrics.feature_spaces import _Fitted
from gesturedata.types import F64

__all__ = ["AutoencoderSpace", "torch_available"]


def torch_available() -> bool:
    """Whether torch is installed (found without importing it: the import takes seconds)."""
    import importlib.util

    return importlib.util.find_spec("torch") is not None


@dataclass(frozen=True)
class _FittedAE(_Fitted):
    encoder: Any
    mean: F64
    scale: F64

    def transform(self, X: F64) -> F64:
        import torch

        z = ((X - self.mean) / self.scale).astype(np.float32)
        with torch.no_grad():
            out = self.encoder(torch.from_numpy(z)).numpy().astype(np.float64)
        return np.asarray(out, dtype=np.float64)


@dataclass(frozen=True)
class AutoencoderSpace:
    """Encoder of an MLP autoencoder trained on reference windows (module docstring).

    Parameters
    ----------
    window
        Frames per window (the windows span unit boundaries).
    latent
        Feature dimension.
    hidden
        Width of the hidden layer.
    steps, batch, lr
        Adam steps, batch size and learning rate of the training.
    """

    window: int = 12
    latent: int = 16
    hidden: int = 128
    steps: int = 300
    batch: int = 128
    lr: float = 2e-3

    def describe(self) -> dict[str, Any]:
        return {
            "kind": "autoencoder_windows",
            "window": self.window,
            "latent": self.latent,
            "hidden": self.hidden,
            "steps": self.steps,
            "batch": self.batch,
            "lr": self.lr,
            "trained_on": "reference windows only",
            "feature_dim": self.latent,
        }

    def fit(self, reference: F64, rng: np.random.Generator) -> _FittedAE:
        if not torch_available():
            raise MetricsError(
                "the autoencoder feature space needs torch; pip install torch, or leave the "
                "space out",
                field="space",
            )
        import torch
        from torch import nn

        if len(reference) < 2 * self.latent:
            raise MetricsError(
                f"the reference set has {len(reference)} windows, too few to train a "
                f"{self.latent}-dimensional autoencoder; use a larger reference set",
                field="reference",
                value=len(reference),
            )
        seed = int(rng.integers(2**31 - 1))
        mean = reference.mean(axis=0)
        scale = reference.std(axis=0)
        scale = np.where(scale > 1e-9, scale, 1.0)
        data = torch.from_numpy(((reference - mean) / scale).astype(np.float32))
        threads = torch.get_num_threads()
        torch.set_num_threads(1)
        try:
            gen = torch.Generator().manual_seed(seed)
            torch.manual_seed(seed)
            d = data.shape[1]
            encoder = nn.Sequential(
                nn.Linear(d, self.hidden), nn.Tanh(), nn.Linear(self.hidden, self.latent)
            )
            decoder = nn.Sequential(
                nn.Linear(self.latent, self.hidden), nn.Tanh(), nn.Linear(self.hidden, d)
            )
            params = list(encoder.parameters()) + list(decoder.parameters())
            # Adam written out (Kingma & Ba 2015, default betas): torch.optim imports
            # torch._dynamo, which alone takes seconds
            m1 = [torch.zeros_like(q) for q in params]
            m2 = [torch.zeros_like(q) for q in params]
            loss_value = float("nan")
            for step in range(self.steps):
                idx = torch.randint(
                    0, data.shape[0], (min(self.batch, data.shape[0]),), generator=gen
                )
                x = data[idx]
                loss = ((decoder(encoder(x)) - x) ** 2).mean()
                grads = torch.autograd.grad(loss, params)
                with torch.no_grad():
                    for q, g, a, v in zip(params, grads, m1, m2, strict=True):
                        a.mul_(0.9).add_(g, alpha=0.1)
                        v.mul_(0.999).addcmul_(g, g, value=0.001)
                        a_hat = a / (1 - 0.9 ** (step + 1))
                        v_hat = v / (1 - 0.999 ** (step + 1))
                        q.sub_(self.lr * a_hat / (v_hat.sqrt() + 1e-8))
                loss_value = float(loss.detach())
            encoder.eval()
            with torch.no_grad():
                full = float(((decoder(encoder(data)) - data) ** 2).mean())
        finally:
            torch.set_num_threads(threads)
        info = self.describe() | {
            "ae_seed": seed,
            "ae_last_batch_loss": loss_value,
            "ae_reconstruction_mse": full,
        }
        return _FittedAE(encoder, mean, scale, info=info)
