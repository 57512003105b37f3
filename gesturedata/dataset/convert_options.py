"""``convert``'s options: what the dataset holds (:class:`ConvertOptions`, recorded in the
manifest's ``params``) and how the run goes (:class:`RunOptions`: strictness, inputs on remote
nodes, callbacks), each a frozen value. A :class:`ConvertOptions` is also what every task of
one conversion receives (it pickles to a worker process or a Ray node)."""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path
from typing import Literal

from gesturedata.dataset.file_report import FileReport
from gesturedata.ingest import ReadOptions
from gesturedata.retarget import RetargetParams
from gesturedata.types import DEFAULT_RATE_HZ

__all__ = ["ConvertOptions", "Progress", "RunOptions"]

Progress = Callable[[int, int, str], None]
"""``progress(done, total, path)`` called after each file (in input order)."""


@dataclass(frozen=True)
class ConvertOptions:
    """What a conversion makes of every file (:func:`~gesturedata.dataset.conversion.convert`).

    Attributes
    ----------
    topic
        Keypoint topic to read; None: found by type.
    robot
        Robot model name (``"pepper"`` or ``"nao"``); the dataset holds its ``unit_joints``.
    rate_hz
        Dataset frame rate, Hz (also the sampling rate of Choregraphe ``.py`` exports).
    unit_length, stride
        Unit length L and the stride between unit starts, frames.
    fps
        Frame rate of files without timestamps (OpenPose JSON folders), Hz.
    mirror
        Mirror left and right (the robot mirrors the person).
    moving_only
        Keep only moving stretches (needs :mod:`gesturedata.recognition`).
    include_robot
        Keep robot ``/joint_states`` recordings in a dataset that also holds human keypoint
        recordings (left out, each noted in ``skipped``, by default: a recorded robot is no
        speaker of a human dataset). A conversion without keypoint recordings keeps them.
    speech
        A speech sidecar for the one recording converted, or a folder of sidecars named like
        the recordings (``talk.wav``, ``talk.envelope.csv``, ``talk.TextGrid``); None: found
        beside each recording (docs/dataset.md, "Speech beside motion").
    read
        Further reader options for every recording (:class:`~gesturedata.ingest.ReadOptions`:
        BVH ``units``, ``up``, ``mapping``, ``keep_tpose``; MediaPipe image landmarks).
    retarget
        Retarget parameters for every recording (:class:`~gesturedata.retarget.RetargetParams`;
        e.g. ``RetargetParams(velocity_plan=False)``: the frame-by-frame rate limiter instead
        of the planned velocity stage); those that differ from the defaults are recorded in
        the manifest's ``params.retarget``.
    """

    topic: str | None = None
    robot: str = "pepper"
    rate_hz: float = DEFAULT_RATE_HZ
    unit_length: int = 4
    stride: int = 4
    fps: float | None = None
    mirror: bool = False
    moving_only: bool = False
    include_robot: bool = False
    speech: str | Path | None = None
    read: ReadOptions = field(default_factory=ReadOptions)
    retarget: RetargetParams = field(default_factory=RetargetParams)


@dataclass(frozen=True)
class RunOptions:
    """How a conversion runs; none of it changes the dataset's bytes.

    Attributes
    ----------
    strict
        Stop at the first file that fails (raise) instead of converting the others.
    ship_inputs
        ``"auto"``: send the bytes of the inputs that some node of the executor cannot see
        (probed once per node) through its object store; ``"always"``: of every input;
        ``"never"``: none (every node must see the inputs at the same absolute paths).
    skip_unreachable
        List an input that a node cannot read as failed and convert the others, instead of
        failing the run with nothing written.
    progress
        Called as ``progress(done, total, path)`` after each file.
    on_file
        Called with each file's :class:`~gesturedata.dataset.file_report.FileReport` (in input
        order).
    hints
        Whom a failure's hint addresses: ``"api"`` (keywords, ``fps=...``) or ``"cli"``
        (flags, ``--fps``; what ``gesturedata convert`` sets).
    """

    strict: bool = False
    ship_inputs: str = "auto"
    skip_unreachable: bool = False
    progress: Progress | None = None
    on_file: Callable[[FileReport], None] | None = None
    hints: Literal["api", "cli"] = "api"
