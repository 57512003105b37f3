"""Gesture generators: the plug-in protocol, the registry, built-in generators and playback.

A generator learns units of movement (L poses × J joints) from a dataset and samples new ones;
:func:`train` fits one on a dataset folder and saves a model folder, :func:`generate` samples
units from a model, plays them one after another as continuous motion within the robot's limits
and writes them as a dataset folder that ``evaluate`` reads like any other.

Generators are found through the entry-point group ``gesturedata.generators``
(:func:`available_generators`, :func:`load_generator`); the built-in ``gmm`` (numpy Gaussian
mixture) and ``gan`` (seed 000's GAN, needs torch) are registered there like any third-party one.

Public names: ``Generator``, ``GeneratorBase``, ``GeneratorInfo``, ``available_generators``,
``load_generator``, ``coerce_params``, ``parse_assignments``, ``units_to_trajectory``, ``train``,
``generate``, ``read_model``. Names load lazily from their submodule.
"""

from __future__ import annotations

import importlib
from typing import Any

_LAZY: dict[str, str] = {
    "Generator": "base",
    "GeneratorBase": "base",
    "coerce_params": "base",
    "parse_assignments": "base",
    "GeneratorInfo": "registry",
    "available_generators": "registry",
    "load_generator": "registry",
    "units_to_trajectory": "playback",
    "train": "train",
    "generate": "train",
    "read_model": "train",
}

__all__ = sorted(_LAZY)


def __getattr__(name: str) -> Any:
    if name in _LAZY:
        module = importlib.import_module(f"gesturedata.generators.{_LAZY[name]}")
        return getattr(module, name)
    raise AttributeError(f"module 'gesturedata.generators' has no attribute {name!r}")


def __dir__() -> list[str]:
    return __all__
