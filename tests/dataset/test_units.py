"""Cutting trajectories into units of movement and playing them back."""

from __future__ import annotations

import numpy as np
import pytest
from _factories import JOINTS, make_trajectory

from gesturedata.dataset.units import cut_units, play_units, unit_starts
from gesturedata.errors import DatasetError


@pytest.mark.parametrize(
    ("segs", "length", "stride", "n_units", "dropped"),
    [
        ([20], 4, 4, 5, 0),
        ([22], 4, 4, 5, 2),
        ([10, 3, 9], 4, 4, 2 + 0 + 2, 2 + 3 + 1),
        ([10, 7], 4, 2, 4 + 2, 0 + 1),
        ([12], 3, 5, 2, 4),  # starts 0, 5: frames 3, 4 skipped between units, 8..11 tail
        ([4, 4, 4], 4, 4, 3, 0),
        ([3], 4, 4, 0, 3),
    ],
)
def test_unit_counts_with_gaps(segs, length, stride, n_units, dropped):
    traj = make_trajectory(segs)
    units, n_dropped = cut_units(traj, length=length, stride=stride)
    # the counts worked out by hand: per segment floor((n - L) / s) + 1 units when n >= L
    expect = sum((n - length) // stride + 1 for n in segs if n >= length)
    assert units.n_units == n_units == expect
    # frames past the last unit's end in each segment
    tails = sum(
        n - (((n - length) // stride) * stride + length) if n >= length else n for n in segs
    )
    assert n_dropped == dropped == tails
    assert units.units.shape == (n_units, length, len(JOINTS))
    assert units.units.dtype == np.float32


def test_no_unit_spans_a_gap_and_values_match():
    traj = make_trajectory([9, 13, 6, 2, 17], seed=3)
    units, _ = cut_units(traj, length=4, stride=3, recording="rec", speaker="spk")
    seg = traj.segment_ids()
    starts, _ = unit_starts(seg, length=4, stride=3)
    for n, start in enumerate(starts):
        window = slice(start, start + 4)
        assert np.unique(seg[window]).size == 1
        np.testing.assert_array_equal(units.units[n], traj.q[window].astype(np.float32))
    idx = units.index
    assert idx["unit_id"].to_list() == list(range(units.n_units))
    assert set(idx["recording"]) == {"rec"} and set(idx["speaker"]) == {"spk"}
    np.testing.assert_allclose(idx["start_s"].to_numpy(), traj.times[starts])
    np.testing.assert_array_equal(idx["segment"].to_numpy(), seg[starts])
    assert units.rate_hz == pytest.approx(15.0)


def test_playback_reproduces_the_trajectory():
    traj = make_trajectory([40], seed=5)
    units, dropped = cut_units(traj)
    assert dropped == 0
    played = play_units(units.units, rate_hz=15.0, joints=JOINTS, robot="pepper")
    assert played.n_frames == traj.n_frames
    np.testing.assert_allclose(played.q, traj.q, atol=1e-6)  # float32 storage
    np.testing.assert_allclose(played.times, traj.times, atol=1e-12)
    assert np.all(played.segment_ids() == 0)
    again, _ = cut_units(played)
    np.testing.assert_array_equal(again.units, units.units)


def test_joint_selection_and_bad_arguments():
    traj = make_trajectory([12])
    units, _ = cut_units(traj, joints=("RHand", "HeadYaw"))
    assert units.joints == ("RHand", "HeadYaw")
    np.testing.assert_array_equal(
        units.units[1, :, 0], traj.column("RHand")[4:8].astype(np.float32)
    )
    with pytest.raises(DatasetError, match="stride"):
        cut_units(traj, stride=0)
    with pytest.raises(DatasetError, match="unit length"):
        cut_units(traj, length=2.5)  # type: ignore[arg-type]
    bad_q = traj.q.copy()
    bad_q[3, 2] = np.nan
    from dataclasses import replace

    with pytest.raises(DatasetError, match="LShoulderPitch"):
        cut_units(replace(traj, q=bad_q))
    with pytest.raises(DatasetError, match=r"\(N, L, 14\)"):
        play_units(np.zeros((2, 4, 3)), rate_hz=15.0, joints=JOINTS, robot="pepper")
