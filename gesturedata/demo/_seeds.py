"""Independent, reproducible random streams of the demo, derived from the one user seed."""

from __future__ import annotations

import zlib

import numpy as np

__all__ = ["stream_rng", "stream_seed"]


def stream_seed(seed: int, name: str, purpose: str) -> int:
    """A 32-bit seed for the stream ``name/purpose`` (e.g. ``speaker_a/motion``) of ``seed``.

    Each file and each purpose gets its own stream, so changing one never shifts another.
    """
    key = zlib.crc32(f"{name}/{purpose}".encode())
    return int(np.random.SeedSequence([int(seed), key]).generate_state(1)[0])


def stream_rng(seed: int, name: str, purpose: str) -> np.random.Generator:
    """A generator for the stream ``name/purpose`` of ``seed``."""
    return np.random.default_rng(stream_seed(seed, name, purpose))
