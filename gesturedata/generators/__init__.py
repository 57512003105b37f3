"""Gesture generators: the plug-in protocol, the registry, built-in generators and playback.

A generator learns units of movement (L poses × J joints) from a dataset and samples new ones;
:func:`train` fits one on a dataset folder and saves a model folder, :func:`generate` samples
units from a model, plays them one after another as continuous motion within the robot's limits
and writes them as a dataset folder that ``evaluate`` reads like any other.

Generators are found through the entry-point group ``gesturedata.generators``
(:func:`available_generators`, :func:`load_generator`); the built-in ``gmm`` (numpy Gaussian
mixture) and ``gan`` (Zabala et al.'s GAN, needs torch) are registered there like any third-party
one.

Public names: ``Generator``, ``GeneratorBase``, ``GeneratorInfo``, ``available_generators``,
``load_generator``, ``coerce_params``, ``parse_assignments``, ``units_to_trajectory``, ``train``,
``generate``, ``read_model``.
"""

from __future__ import annotations

# Imported eagerly (all light: torch loads only when the GAN trains or samples). This also keeps
# the functions ``train`` and ``generate`` bound here rather than the submodule ``train``.
from gesturedata.generators.base import (
    Generator,
    GeneratorBase,
    coerce_params,
    parse_assignments,
)
from gesturedata.generators.playback import units_to_trajectory
from gesturedata.generators.registry import GeneratorInfo, available_generators, load_generator
from gesturedata.generators.train import generate, read_model, train

__all__ = [
    "Generator",
    "GeneratorBase",
    "GeneratorInfo",
    "available_generators",
    "coerce_params",
    "generate",
    "load_generator",
    "parse_assignments",
    "read_model",
    "train",
    "units_to_trajectory",
]
