"""The report's figures (matplotlib, Agg backend), each written as a PNG.

- elbow path clouds per system (Zabala et al., Fig. 8): the elbows' positions over the generated
  motion, seen from the front (y lateral, z up) in the torso frame, on shared axes;
- joint curves of a sample per system;
- hand speed histograms per system;
- training curves (e.g. the GAN's losses and its discriminator's mean output, in separate
  panels with their own units).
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

__all__ = [
    "elbow_clouds",
    "elbow_clouds_figure",
    "joint_curves",
    "joint_curves_figure",
    "loss_curves",
    "loss_curves_figure",
    "speed_histograms",
    "speed_histograms_figure",
]

_DPI = 110


def _save(fig: Any, path: Path) -> Path:
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=_DPI, bbox_inches="tight", metadata={"Software": None})
    plt.close(fig)
    return path


def _shared_limits(arrays: Sequence[np.ndarray], margin: float = 0.05) -> tuple[float, float]:
    """One (low, high) range over every array (finite values), widened by ``margin`` of it."""
    finite = [a[np.isfinite(a)] for a in arrays]
    values = np.concatenate([f for f in finite if f.size] or [np.zeros(1)])
    lo, hi = float(values.min()), float(values.max())
    pad = margin * (hi - lo) if hi > lo else 0.05
    return lo - pad, hi + pad


def elbow_clouds(
    positions: Mapping[str, Mapping[str, np.ndarray]], path: Path, *, max_points: int = 6000
) -> Path:
    """:func:`elbow_clouds_figure` written to the PNG ``path``."""
    return _save(elbow_clouds_figure(positions, max_points=max_points), path)


def elbow_clouds_figure(
    positions: Mapping[str, Mapping[str, np.ndarray]], *, max_points: int = 6000
) -> Any:
    """Elbow path clouds, one panel per system, every panel on the same axes (metres, equal
    scale), so that clouds compare in size and place; the legend sits outside the panels.

    Parameters
    ----------
    positions
        System → {"LElbow": (T, 3), "RElbow": (T, 3)} positions in the torso frame, metres.
    max_points
        Points drawn per elbow (evenly thinned).
    """
    names = list(positions)
    cols = min(len(names), 4)
    rows = int(np.ceil(len(names) / cols))
    ys = [positions[n][k][:, 1] for n in names for k in ("LElbow", "RElbow")]
    zs = [positions[n][k][:, 2] for n in names for k in ("LElbow", "RElbow")]
    ylim, zlim = _shared_limits(ys), _shared_limits(zs)
    # panels as tall as the data are (equal scale), so that rows do not leave gaps
    ratio = (zlim[1] - zlim[0]) / (ylim[1] - ylim[0])
    fig, axes = plt.subplots(
        rows, cols, figsize=(3.2 * cols, rows * (2.8 * ratio + 0.45) + 1.0), squeeze=False,
        sharex=True, sharey=True, layout="constrained",
    )  # fmt: skip
    for ax, name in zip(axes.flat, names, strict=False):
        for key, colour in (("LElbow", "tab:blue"), ("RElbow", "tab:red")):
            p = positions[name][key]
            step = max(1, len(p) // max_points)
            ax.plot(p[::step, 1], p[::step, 2], ".", ms=1.5, alpha=0.35, color=colour, label=key)
        ax.set_title(name, fontsize=10)
        ax.set_xlim(*ylim)
        ax.set_ylim(*zlim)
        ax.set_aspect("equal", adjustable="box")
        ax.grid(alpha=0.3)
    for ax in axes[-1, :]:
        ax.set_xlabel("y (m, left +)")
    for ax in axes[:, 0]:
        ax.set_ylabel("z (m, up +)")
    for ax in list(axes.flat)[len(names) :]:
        ax.axis("off")
    handles, labels = axes.flat[0].get_legend_handles_labels()
    fig.legend(handles, labels, loc="outside lower center", ncol=2, fontsize=8, markerscale=6)
    fig.suptitle("Elbows' motion paths (front view, torso frame; same axes in every panel)",
                 fontsize=11)  # fmt: skip
    return fig


def joint_curves(
    trajectories: Mapping[str, JointTrajectory],
    path: Path,
    *,
    joints: Sequence[str] = ("HeadYaw", "LShoulderPitch", "LElbowRoll", "RShoulderPitch"),
    seconds: float = 20.0,
) -> Path:
    """:func:`joint_curves_figure` written to the PNG ``path``."""
    return _save(joint_curves_figure(trajectories, joints=joints, seconds=seconds), path)


def joint_curves_figure(
    trajectories: Mapping[str, JointTrajectory],
    *,
    joints: Sequence[str] = ("HeadYaw", "LShoulderPitch", "LElbowRoll", "RShoulderPitch"),
    seconds: float = 20.0,
) -> Any:
    """Joint curves of the first ``seconds`` of each system, one row per system, every row on
    the same time and angle axes; the legend sits above the panels.

    Parameters
    ----------
    trajectories
        System → trajectory (radians).
    joints
        Joints drawn.
    seconds
        Length of the sample, s.
    """
    names = list(trajectories)
    fig, axes = plt.subplots(
        len(names), 1, figsize=(9, 1.5 * len(names) + 0.8), squeeze=False, sharex=True,
        sharey=True, layout="constrained",
    )  # fmt: skip
    for ax, name in zip(axes[:, 0], names, strict=True):
        tr = trajectories[name]
        t = tr.times - tr.times[0]
        keep = t < seconds
        for j in joints:
            if j in tr.joints:
                ax.plot(t[keep], tr.column(j)[keep], lw=1, label=j)
        ax.set_title(name, fontsize=9, loc="left")
        ax.set_ylabel("rad")
        ax.grid(alpha=0.3)
    handles, labels = axes[0, 0].get_legend_handles_labels()
    fig.legend(handles, labels, loc="outside lower center", ncol=len(joints), fontsize=8)
    axes[-1, 0].set_xlabel("time (s)")
    fig.suptitle(f"Joint curves (rad), first {seconds:g} s of each system", fontsize=11)
    return fig


def speed_histograms(
    speeds: Mapping[str, np.ndarray], path: Path, *, bins: np.ndarray | None = None
) -> Path:
    """:func:`speed_histograms_figure` written to the PNG ``path``."""
    return _save(speed_histograms_figure(speeds, bins=bins), path)


def speed_histograms_figure(
    speeds: Mapping[str, np.ndarray], *, bins: np.ndarray | None = None
) -> Any:
    """Histograms of hand speed per system (both hands pooled), density-normalised; the legend
    sits to the right of the plot.

    Parameters
    ----------
    speeds
        System → (N,) hand speeds, m/s.
    bins
        Bin edges, m/s (default 0 … 1.5 m/s in 30 bins; faster values go in the last bin).
    """
    edges = np.linspace(0.0, 1.5, 31) if bins is None else np.asarray(bins, dtype=np.float64)
    edge_list = [float(e) for e in edges]
    fig, ax = plt.subplots(figsize=(8.5, 3.4), layout="constrained")
    for name, v in speeds.items():
        ax.hist(np.clip(v, edges[0], edges[-1]), bins=edge_list, histtype="step", density=True,
                lw=1.3, label=name)  # fmt: skip
    ax.set_xlabel("hand speed (m/s; the last bin holds all faster values)")
    ax.set_ylabel("density (1/(m/s))")
    fig.legend(loc="outside right upper", fontsize=8)
    ax.grid(alpha=0.3)
    fig.suptitle("Hand speed histograms (both hands)", fontsize=11)
    return fig


def loss_curves(
    logs: Mapping[str, Mapping[str, Sequence[float]]],
    path: Path,
    *,
    groups: Mapping[str, Mapping[str, Sequence[str]]] | None = None,
) -> Path:
    """:func:`loss_curves_figure` written to the PNG ``path``."""
    return _save(loss_curves_figure(logs, groups=groups), path)


def loss_curves_figure(
    logs: Mapping[str, Mapping[str, Sequence[float]]],
    *,
    groups: Mapping[str, Mapping[str, Sequence[str]]] | None = None,
) -> Any:
    """Training curves: system → {curve name → values per epoch}, one panel per curve group.

    Parameters
    ----------
    logs
        System → {curve name → one value per epoch}.
    groups
        System → {panel's y label → curve names} (a generator's ``curve_groups``: the GAN's
        losses in nats in one panel, D's mean output, a probability, in another). Curves of no
        group, or of a system without groups, go in a panel labelled "value".
    """
    panels: dict[str, list[tuple[str, str]]] = {}
    for system, curves in logs.items():
        placed: set[str] = set()
        for ylabel, names in ((groups or {}).get(system) or {}).items():
            for c in names:
                if c in curves:
                    panels.setdefault(str(ylabel), []).append((system, c))
                    placed.add(c)
        for c in curves:
            if c not in placed:
                panels.setdefault("value", []).append((system, c))
    fig, axes = plt.subplots(
        1, max(len(panels), 1), figsize=(4.6 * max(len(panels), 1), 3.4), squeeze=False,
        layout="constrained",
    )  # fmt: skip
    for ax, (ylabel, members) in zip(axes[0], panels.items(), strict=False):
        for system, curve in members:
            values = logs[system][curve]
            ax.plot(np.arange(1, len(values) + 1), values, lw=1.2, label=f"{system}: {curve}")
        ax.set_xlabel("epoch")
        ax.set_ylabel(ylabel)
        ax.set_title(ylabel, fontsize=10)
        ax.legend(fontsize=8, loc="upper left", bbox_to_anchor=(0.0, -0.22), ncol=2,
                  frameon=False)  # fmt: skip
        ax.grid(alpha=0.3)
    fig.suptitle("Training curves per epoch", fontsize=11)
    return fig
