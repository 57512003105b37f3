"""Helpers every stage shares, below the stages: atomic files and hashes (:mod:`.files`), thread
limits for array work (:mod:`.threads`), rounding and numpy values for JSON output
(:mod:`.json_round`), typestore messages into a ROS 2 MCAP file (:mod:`.ros2_mcap`, for the demo
recordings and the ROS export), the operations on the core
:class:`~gesturedata.types.JointTrajectory` that several stages apply (:mod:`.trajectory`:
``resample_trajectory``, ``select_joints``), the format-version check of a saved file
(:mod:`.versioned`: ``check_format_version``) and the lazily loaded names of a package's
``__init__`` (:mod:`.lazy`: ``lazy_attributes``).

Layer 1 of the package map (docs/architecture.md): imports only ``errors``, ``types`` and
``layouts``. Import the modules themselves (``from gesturedata.util.files import atomic_file``);
this ``__init__`` loads nothing.
"""

from __future__ import annotations

__all__: list[str] = []
