"""The report's figures (matplotlib, Agg backend), each written as a PNG.

- elbow path clouds per system (Zabala et al., Fig. 8): the elbows' positions over the generated
motion,
  seen from the front (y lateral, z up) in the torso frame;
- joint curves of a sample per system;
- hand speed histograms per system;
- training loss curves (e.g. the GAN's).
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

import matplotlib

matplotlib.use("Agg")

import matplotlib.pyplot as plt
import numpy as np

from gesturedata.types import JointTrajectory

__all__ = ["elbow_clouds", "joint_curves", "loss_curves", "speed_histograms"]

_DPI = 110


def _save(fig: Any, path: Path) -> Path:
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=_DPI, bbox_inches="tight", metadata={"Software": None})
    plt.close(fig)
    return path


def elbow_clouds(
    positions: Mapping[str, Mapping[str, np.ndarray]], path: Path, *, max_points: int = 6000
) -> Path:
    """Elbow path clouds, one panel per system.

    Parameters
    ----------
    positions
        System → {"LElbow": (T, 3), "RElbow": (T, 3)} positions in the torso frame, metres.
    path
        PNG to write.
    max_points
        Points drawn per elbow (evenly thinned).
    """
    names = list(positions)
    cols = min(len(names), 4)
    rows = int(np.ceil(len(names) / cols))
    fig, axes = plt.subplots(
        rows, cols, figsize=(3.2 * cols, 3.2 * rows), squeeze=False, layout="constrained"
    )
    for ax, name in zip(axes.flat, names, strict=False):
        for key, colour in (("LElbow", "tab:blue"), ("RElbow", "tab:red")):
            p = positions[name][key]
            step = max(1, len(p) // max_points)
            ax.plot(p[::step, 1], p[::step, 2], ".", ms=1.5, alpha=0.35, color=colour, label=key)
        ax.set_title(name, fontsize=10)
        ax.set_xlabel("y (m, left +)")
        ax.set_ylabel("z (m, up +)")
        ax.set_aspect("equal", adjustable="datalim")
        ax.grid(alpha=0.3)
    for ax in list(axes.flat)[len(names) :]:
        ax.axis("off")
    axes.flat[0].legend(loc="upper right", fontsize=7, markerscale=6)
    fig.suptitle("Elbows' motion paths (front view, torso frame)", fontsize=11)
    return _save(fig, path)


def joint_curves(
    trajectories: Mapping[str, JointTrajectory],
    path: Path,
    *,
    joints: Sequence[str] = ("HeadYaw", "LShoulderPitch", "LElbowRoll", "RShoulderPitch"),
    seconds: float = 20.0,
) -> Path:
    """Joint curves of the first ``seconds`` of each system, one row per system.

    Parameters
    ----------
    trajectories
        System → trajectory (radians).
    path
        PNG to write.
    joints
        Joints drawn.
    seconds
        Length of the sample, s.
    """
    names = list(trajectories)
    fig, axes = plt.subplots(
        len(names), 1, figsize=(9, 1.7 * len(names)), squeeze=False, sharex=True
    )
    for ax, name in zip(axes[:, 0], names, strict=True):
        tr = trajectories[name]
        t = tr.times - tr.times[0]
        keep = t < seconds
        for j in joints:
            if j in tr.joints:
                ax.plot(t[keep], tr.column(j)[keep], lw=1, label=j)
        ax.set_ylabel(name, fontsize=9)
        ax.grid(alpha=0.3)
    axes[0, 0].legend(loc="upper right", fontsize=7, ncol=len(joints))
    axes[-1, 0].set_xlabel("time (s)")
    fig.suptitle(f"Joint curves (rad), first {seconds:g} s of each system", fontsize=11)
    return _save(fig, path)


def speed_histograms(
    speeds: Mapping[str, np.ndarray], path: Path, *, bins: np.ndarray | None = None
) -> Path:
    """Histograms of hand speed per system (both hands pooled), density-normalised.

    Parameters
    ----------
    speeds
        System → (N,) hand speeds, m/s.
    path
        PNG to write.
    bins
        Bin edges, m/s (default 0 … 1.5 m/s in 30 bins; faster values go in the last bin).
    """
    edges = np.linspace(0.0, 1.5, 31) if bins is None else np.asarray(bins, dtype=np.float64)
    edge_list = [float(e) for e in edges]
    fig, ax = plt.subplots(figsize=(7, 3.4))
    for name, v in speeds.items():
        ax.hist(np.clip(v, edges[0], edges[-1]), bins=edge_list, histtype="step", density=True,
                lw=1.3, label=name)  # fmt: skip
    ax.set_xlabel("hand speed (m/s; the last bin holds all faster values)")
    ax.set_ylabel("density")
    ax.legend(fontsize=8)
    ax.grid(alpha=0.3)
    fig.suptitle("Hand speed histograms", fontsize=11)
    return _save(fig, path)


def loss_curves(logs: Mapping[str, Mapping[str, Sequence[float]]], path: Path) -> Path:
    """Training loss curves: system → {curve name → values per epoch}."""
    fig, ax = plt.subplots(figsize=(7, 3.4))
    for system, curves in logs.items():
        for curve, values in curves.items():
            ax.plot(np.arange(1, len(values) + 1), values, lw=1.2, label=f"{system}: {curve}")
    ax.set_xlabel("epoch")
    ax.set_ylabel("loss")
    ax.legend(fontsize=8)
    ax.grid(alpha=0.3)
    fig.suptitle("Training losses", fontsize=11)
    return _save(fig, path)
