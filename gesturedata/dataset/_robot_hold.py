"""Robot recordings kept out of a human dataset: :func:`~.conversion.convert`'s
``include_robot``.

``convert recordings/*`` of the demo folder reads the three speakers and the recorded robot's
``/joint_states``; a dataset holding both would count the robot as a fourth speaker, which
``evaluate`` then holds out or trains on without a word. A conversion that mixes human keypoint
recordings with robot ones therefore leaves the robot ones out, with a note, unless asked; a
conversion of robot recordings only (or of robot recordings and animations) keeps them.
"""

from __future__ import annotations

from typing import Any

from gesturedata.executors import Outcome

__all__ = ["RobotHold", "robot_note"]


def robot_note() -> str:
    """The note of a robot recording left out, the same for the CLI and the API (it goes into
    the manifest, whose bytes do not depend on how a conversion was started)."""
    return (
        "a robot /joint_states recording, left out of this dataset of human keypoint "
        "recordings (it would count as one more speaker); convert it into a dataset of its "
        "own, or pass --include-robot (include_robot=True) to keep it"
    )


class RobotHold:
    """Keeps robot ``/joint_states`` recordings out of a dataset of human keypoint recordings,
    while the recordings arrive in input order (:func:`~.conversion.convert`'s
    ``include_robot``).

    A robot recording that arrives before any human one is held back, with every recording
    after it (so that the dataset keeps the input order); the first human recording decides:
    the held robot recordings are left out and the others added. When no human recording
    comes, :meth:`release` gives back everything held, in order."""

    def __init__(self, include_robot: bool) -> None:
        self.include_robot = include_robot
        self.human = False
        self.held: list[tuple[int, Outcome[Any]]] = []

    @staticmethod
    def _kind(out: Outcome[Any]) -> str:
        assert out.value is not None
        return str(out.value[2].get("kind", ""))

    def offer(self, i: int, out: Outcome[Any]) -> tuple[list[tuple[int, Outcome[Any]]], list[int]]:
        """``(recordings to add now, in order; indices left out)`` for converted file ``i``."""
        if self.include_robot:
            return [(i, out)], []
        kind = self._kind(out)
        if kind == "keypoints" and not self.human:
            self.human = True
            ready = [(j, o) for j, o in self.held if self._kind(o) != "joint_states"]
            left = [j for j, o in self.held if self._kind(o) == "joint_states"]
            self.held = []
            return [*ready, (i, out)], left
        if kind == "joint_states" and self.human:
            return [], [i]
        if kind == "joint_states" or self.held:
            self.held.append((i, out))
            return [], []
        return [(i, out)], []

    def release(self) -> list[tuple[int, Outcome[Any]]]:
        """Everything still held (no human recording came), in input order."""
        out, self.held = self.held, []
        return out
