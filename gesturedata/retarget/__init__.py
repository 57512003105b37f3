"""Retarget: one speaker's body-frame keypoints → a joint trajectory of Pepper or NAO.

:func:`retarget` maps the arms with a closed-form inverse of the robot's arm chain
(:mod:`~gesturedata.retarget.arms`; the Yan et al. (2012) pan-tilt inverse as
``method="pantilt"``), the
head and hands as Zabala et al. (2022) section 3.2 does (:mod:`~gesturedata.retarget.head`,
:mod:`~gesturedata.retarget.hands`), fills missing frames without NaN, then keeps the arms in the
position limits (coupled ones included) with the limit-aware solver
(:mod:`~gesturedata.retarget.limit_aware`, the in-limit pose of least shape error; or
``solver="closed_form"``: each joint clipped on its own) and applies the velocity limits,
counting clipped frames per joint and measuring the shape error per arm
(:mod:`~gesturedata.retarget.shape`).

Public names: ``retarget``, ``RetargetParams`` (the tunable parameters, typed;
:mod:`~gesturedata.retarget.retarget_params`), ``arm_angles``, ``DEFAULTS``, ``KNOWN_METHODS``,
``KNOWN_HEADS``, ``KNOWN_SOLVERS``, ``SUPPORTED_LAYOUTS``.
"""

from __future__ import annotations

from gesturedata.retarget.arms import arm_angles
from gesturedata.retarget.core import *  # noqa: F403  (the names of core's __all__)
from gesturedata.retarget.core import __all__

# core's names (listed once, in core.__all__) and arm_angles. Type checkers read the exports of
# ``from ... import __all__``; a computed ``[*core.__all__]`` mypy would not follow.
__all__ = [*__all__, "arm_angles"]
