"""The metric battery: motion measures, a numpy Gaussian mixture, the Fréchet Gesture Distance and
questionnaire statistics.

- :mod:`~gesturedata.metrics.motion`: ``mean_jerk``, ``mean_acceleration``, ``mean_speed``,
  ``path_length``, speed histograms and their Hellinger distance; ``motion_battery`` (Table 1)
  from :mod:`~gesturedata.metrics.battery`.
- :mod:`~gesturedata.metrics.mixture`: ``GaussianMixture`` (EM in numpy, sklearn estimator shape).
- :mod:`~gesturedata.metrics.gesture_distance`: ``frechet_distance``, feature spaces and ``fgd``
  with repeats.
- :mod:`~gesturedata.metrics.stats`: ``paired_wilcoxon``, multiple-comparison corrections,
  questionnaire CSV readers.

Names load lazily from their submodule on first use, so importing one measure does not import the
others' dependencies.
"""

from __future__ import annotations

from typing import TYPE_CHECKING

from gesturedata.util.lazy import lazy_attributes

if TYPE_CHECKING:  # what the lazy names are, for type checkers (py.typed): never run
    from gesturedata.metrics.battery import motion_battery
    from gesturedata.metrics.gesture_distance import (
        FGDResult,
        GMMPosteriorSpace,
        RawSpace,
        fgd,
        frechet_distance,
    )
    from gesturedata.metrics.mixture import GaussianMixture
    from gesturedata.metrics.motion import (
        hellinger_distance,
        mean_acceleration,
        mean_jerk,
        mean_speed,
        path_length,
        speed_histogram,
    )
    from gesturedata.metrics.stats import adjust_p_values, paired_wilcoxon

_LAZY: dict[str, str] = {
    "mean_jerk": "motion",
    "mean_acceleration": "motion",
    "mean_speed": "motion",
    "path_length": "motion",
    "speed_histogram": "motion",
    "hellinger_distance": "motion",
    "motion_battery": "battery",
    "GaussianMixture": "mixture",
    "frechet_distance": "gesture_distance",
    "fgd": "gesture_distance",
    "FGDResult": "gesture_distance",
    "GMMPosteriorSpace": "gesture_distance",
    "RawSpace": "gesture_distance",
    "paired_wilcoxon": "stats",
    "adjust_p_values": "stats",
}

__all__ = [
    "FGDResult",
    "GMMPosteriorSpace",
    "GaussianMixture",
    "RawSpace",
    "adjust_p_values",
    "fgd",
    "frechet_distance",
    "hellinger_distance",
    "mean_acceleration",
    "mean_jerk",
    "mean_speed",
    "motion_battery",
    "paired_wilcoxon",
    "path_length",
    "speed_histogram",
]


__getattr__, __dir__ = lazy_attributes(__name__, _LAZY, __all__)
