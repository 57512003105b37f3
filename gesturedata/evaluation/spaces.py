"""Feature-space registry: built-in spaces plus plug-ins of the entry-point group
``gesturedata.feature_spaces``.

An entry point names a factory ``factory(*, rate_hz, unit_length, **params)`` returning a
:class:`~gesturedata.metrics.FeatureSpace` recipe (``fit(reference, rng)``, ``describe()``); a
recipe with an integer ``window`` attribute reads windows of that many frames of the played motion,
one without reads units. Built-in names work without installing anything; :func:`register_space`
adds one at run time (e.g. from a test or a notebook).

Built-in spaces
---------------
``gmm_posterior``
    The seed's space: posteriors of a Gaussian mixture fitted on the reference units.
``kinematic``
    The default: log-scaled per-joint motion statistics and stroke asymmetry over windows set in
    seconds (docs/metrics.md says why, and what the sanity battery finds in it).
``posvel``
    Joint positions + velocities over windows spanning unit boundaries (the previous default: on
    a log-free scale a still robot sits closer to a person than another person does).
``autoencoder``
    A torch autoencoder trained on reference windows only (when torch is installed).
"""

from __future__ import annotations

from collections.abc import Callable, Mapping
from importlib.metadata import EntryPoint, entry_points
from typing import Any, Final

from gesturedata.errors import MetricsError

__all__ = [
    "DEFAULT_SPACE",
    "DEFAULT_SPACES",
    "GROUP",
    "SpaceFactory",
    "available_spaces",
    "make_space",
    "register_space",
    "runtime_registered",
    "space_window",
]

GROUP: Final = "gesturedata.feature_spaces"
DEFAULT_SPACE: Final = "kinematic"
#: Spaces scored when none are named.
DEFAULT_SPACES: Final = ("kinematic", "posvel", "gmm_posterior", "autoencoder")
#: Default window of the windowed spaces, frames: three 4-pose units at 15 Hz (0.8 s).
DEFAULT_WINDOW_UNITS: Final = 3

#: Window of the ``kinematic`` space, s, and its time step, s (set in seconds, not frames, so
#: that 15 and 30 Hz of the same motion give the same features).
DEFAULT_WINDOW_S: Final = 0.8
DEFAULT_STEP_S: Final = 1.0 / 15.0

SpaceFactory = Callable[..., Any]


def _gmm(*, rate_hz: float, unit_length: int, **params: Any) -> Any:
    from gesturedata.metrics.feature_spaces import GMMPosteriorSpace

    return GMMPosteriorSpace(**params)


def _posvel(*, rate_hz: float, unit_length: int, **params: Any) -> Any:
    from gesturedata.metrics.feature_spaces import PosVelSpace

    params.setdefault("window", DEFAULT_WINDOW_UNITS * unit_length)
    return PosVelSpace(rate_hz=float(rate_hz), **params)


def _kinematic(*, rate_hz: float, unit_length: int, **params: Any) -> Any:
    from gesturedata.metrics.feature_spaces import KinematicSpace

    params.setdefault("window_s", DEFAULT_WINDOW_S)
    params.setdefault("step_s", DEFAULT_STEP_S)
    return KinematicSpace(rate_hz=float(rate_hz), **params)


def _autoencoder(*, rate_hz: float, unit_length: int, **params: Any) -> Any:
    from gesturedata.metrics.learned import AutoencoderSpace, torch_available

    if not torch_available():
        raise MetricsError(
            "feature space 'autoencoder' needs torch (pip install torch); it was left out",
            field="space",
            value="autoencoder",
        )
    params.setdefault("window", DEFAULT_WINDOW_UNITS * unit_length)
    return AutoencoderSpace(**params)


_BUILTIN: dict[str, SpaceFactory] = {
    "gmm_posterior": _gmm,
    "posvel": _posvel,
    "kinematic": _kinematic,
    "autoencoder": _autoencoder,
}
_REGISTERED: dict[str, SpaceFactory] = {}


def register_space(name: str, factory: SpaceFactory) -> None:
    """Add (or replace) a feature space by name for this process."""
    _REGISTERED[name] = factory


def runtime_registered() -> list[str]:
    """Names added with :func:`register_space` in this process (a spawned worker does not see
    them)."""
    return sorted(_REGISTERED)


def _plugins() -> dict[str, EntryPoint]:
    return {ep.name: ep for ep in entry_points(group=GROUP)}


def available_spaces() -> list[str]:
    """Names of the built-in, registered and installed (entry point) spaces."""
    return sorted({*_BUILTIN, *_REGISTERED, *_plugins()})


def make_space(
    name: str, *, rate_hz: float, unit_length: int, params: Mapping[str, Any] | None = None
) -> Any:
    """The recipe of space ``name`` built with ``params``.

    Raises
    ------
    MetricsError
        Unknown name, a plug-in that cannot be loaded or whose factory fails, or a factory that
        returns something without ``fit`` and ``describe``.
    """
    factory: SpaceFactory | None = _REGISTERED.get(name) or _BUILTIN.get(name)
    if factory is None:
        ep = _plugins().get(name)
        if ep is None:
            raise MetricsError(
                f"feature space {name!r} is unknown; available: {', '.join(available_spaces())}",
                field="space",
                value=name,
            )
        try:
            factory = ep.load()
        except Exception as err:
            raise MetricsError(
                f"feature space plug-in {name!r} ({ep.value}) cannot be loaded: {err}",
                field="space",
                value=name,
            ) from err
    try:
        recipe = factory(rate_hz=rate_hz, unit_length=unit_length, **dict(params or {}))
    except MetricsError:
        raise
    except Exception as err:
        raise MetricsError(
            f"feature space {name!r} could not be built with {dict(params or {})}: "
            f"{type(err).__name__}: {err}",
            field="space",
            value=name,
        ) from err
    if not (hasattr(recipe, "fit") and hasattr(recipe, "describe")):
        raise MetricsError(
            f"feature space {name!r} returned {type(recipe).__name__}, which has no fit() and "
            "describe()",
            field="space",
            value=name,
        )
    return recipe


def space_window(recipe: Any) -> int | None:
    """Frames per window of a windowed recipe, None for a recipe that reads units."""
    w = getattr(recipe, "window", None)
    return int(w) if isinstance(w, int) and not isinstance(w, bool) and w > 0 else None
