"""The report's figures (issue 29): panels that are compared share their axes, legends sit
outside the data, and the GAN's curves are plotted with what they are (D's output is a
probability, not a loss)."""

from __future__ import annotations

from pathlib import Path

import matplotlib.pyplot as plt
import numpy as np
import pytest

from gesturedata.report import figures
from gesturedata.types import JointTrajectory


def _elbows(centre_y: float, spread: float, seed: int) -> dict[str, np.ndarray]:
    rng = np.random.default_rng(seed)
    out = {}
    for key, side in (("LElbow", 1.0), ("RElbow", -1.0)):
        p = np.zeros((400, 3))
        p[:, 1] = side * centre_y + spread * rng.standard_normal(400)
        p[:, 2] = -0.07 + spread * rng.standard_normal(400)
        out[key] = p
    return out


def _inside_an_axes(fig: plt.Figure, legend: object) -> bool:
    fig.canvas.draw()
    box = legend.get_window_extent()  # type: ignore[attr-defined]
    return any(box.overlaps(ax.get_window_extent()) for ax in fig.axes if ax.get_visible())


def test_elbow_clouds_share_their_axes_and_keep_the_legend_off_the_data() -> None:
    # a still system and a wide one: per-panel axes would draw both the same size
    positions = {"still": _elbows(0.2, 0.005, 0), "wide": _elbows(0.25, 0.08, 1),
                 "third": _elbows(0.2, 0.02, 2)}  # fmt: skip
    fig = figures.elbow_clouds_figure(positions)
    try:
        shown = [ax for ax in fig.axes if ax.axison]
        assert len(shown) == 3
        limits = {(ax.get_xlim(), ax.get_ylim()) for ax in shown}
        assert len(limits) == 1  # the same y and z range in every panel
        xlim = next(iter(limits))[0]
        wide = positions["wide"]["LElbow"]
        assert xlim[0] <= positions["wide"]["RElbow"][:, 1].min() and xlim[1] >= wide[:, 1].max()
        assert all(ax.get_aspect() == 1.0 for ax in shown)
        assert not [ax for ax in fig.axes if ax.get_legend() is not None]
        assert len(fig.legends) == 1 and not _inside_an_axes(fig, fig.legends[0])
    finally:
        plt.close(fig)


def test_joint_curves_share_time_and_angle_axes() -> None:
    times = np.arange(300) / 15.0
    joints = ("HeadYaw", "LShoulderPitch", "LElbowRoll", "RShoulderPitch")
    small = JointTrajectory(times=times, q=0.1 * np.sin(np.outer(times, np.ones(4))),
                            joints=joints, robot="pepper")  # fmt: skip
    big = JointTrajectory(times=times, q=1.5 * np.cos(np.outer(times, np.ones(4))),
                          joints=joints, robot="pepper")  # fmt: skip
    fig = figures.joint_curves_figure({"small": small, "big": big})
    try:
        assert len({ax.get_ylim() for ax in fig.axes}) == 1
        assert len({ax.get_xlim() for ax in fig.axes}) == 1
        assert len(fig.legends) == 1 and not _inside_an_axes(fig, fig.legends[0])
    finally:
        plt.close(fig)


def test_speed_histogram_legend_is_outside_the_plot() -> None:
    rng = np.random.default_rng(0)
    fig = figures.speed_histograms_figure({n: np.abs(rng.standard_normal(500)) for n in "abc"})
    try:
        assert fig.axes[0].get_legend() is None
        assert len(fig.legends) == 1 and not _inside_an_axes(fig, fig.legends[0])
    finally:
        plt.close(fig)


def test_gan_curves_are_plotted_with_what_they_are(tmp_path: Path) -> None:
    curves = {"d_loss": [1.3, 1.0, 0.9], "g_loss": [0.7, 1.2, 1.4], "d_real": [0.6, 0.7, 0.7],
              "d_fake": [0.5, 0.4, 0.3]}  # fmt: skip
    groups = {"gan": {"BCE loss (nats)": ["d_loss", "g_loss"],
                      "mean D output (probability real)": ["d_real", "d_fake"]}}  # fmt: skip
    fig = figures.loss_curves_figure({"gan": curves}, groups=groups)
    try:
        labels = {ax.get_ylabel(): {line.get_label() for line in ax.get_lines()} for ax in fig.axes}
        assert labels == {
            "BCE loss (nats)": {"gan: d_loss", "gan: g_loss"},
            "mean D output (probability real)": {"gan: d_real", "gan: d_fake"},
        }
        assert "loss" not in next(k for k in labels if "D output" in k)
    finally:
        plt.close(fig)
    # curves without groups go in one panel that claims no unit
    fig = figures.loss_curves_figure({"x": {"a": [1.0, 2.0]}})
    try:
        assert [ax.get_ylabel() for ax in fig.axes] == ["value"]
    finally:
        plt.close(fig)
    assert figures.loss_curves({"gan": curves}, tmp_path / "loss.png", groups=groups).exists()


@pytest.mark.parametrize("n", [1, 5, 8])
def test_elbow_clouds_write_any_number_of_panels(tmp_path: Path, n: int) -> None:
    positions = {f"s{i}": _elbows(0.2, 0.01 * (i + 1), i) for i in range(n)}
    path = figures.elbow_clouds(positions, tmp_path / "clouds.png")
    assert path.stat().st_size > 5_000
