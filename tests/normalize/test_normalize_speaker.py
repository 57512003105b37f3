"""Speaker picking with identity tracking, a second person crossing, and overrides."""

from __future__ import annotations

import numpy as np
import pytest
from normalize_synth import body_motion, camera_from_body, make_people

from gesturedata.errors import NormalizeError
from gesturedata.normalize import pick_speaker, track_people

K = np.array([[600.0, 0.0, 320.0], [0.0, 600.0, 240.0], [0.0, 0.0, 1.0]])
FS = 30.0


def _pixels(cam: np.ndarray) -> np.ndarray:
    uvw = cam @ K.T
    return uvw[..., :2] / uvw[..., 2:3]


def _crossing(occlude: bool, passer_depth_m: float, seed: int = 0):
    """A speaker in the centre for 10 s, a person walking across the image in front (or at the
    behind) from 3 s to 7 s; slots shuffled each frame as OpenPose does."""
    rng = np.random.default_rng(seed)
    t = np.arange(int(10 * FS)) / FS
    speaker = _pixels(camera_from_body(body_motion(t), translation=(0.0, -0.3, 2.5)))
    walking = (t >= 3.0) & (t < 7.0)
    x = np.where(walking, -1.6 + 0.8 * (t - 3.0), np.nan)  # 0.8 m/s, crosses x = 0 at 5 s
    passer_cam = camera_from_body(body_motion(t + 0.37, freq_hz=0.5), translation=(0.0, -0.3, 0.0))
    passer_cam = (
        passer_cam + np.stack([x, np.zeros_like(x), np.full_like(x, passer_depth_m)], 1)[:, None]
    )
    passer = _pixels(passer_cam)
    passer[~walking] = np.nan
    speaker = speaker.copy()
    if occlude:
        # the speaker is hidden while the passer's torso covers theirs
        hidden = walking & (np.abs(x) < 0.35)
        speaker[hidden] = np.nan
    slots = np.stack([speaker, passer], axis=1)
    swap = rng.random(t.size) < 0.5
    slots[swap] = slots[swap][:, ::-1]
    return t, slots, speaker, passer


@pytest.mark.parametrize(("occlude", "depth_m"), [(True, 1.4), (False, 3.5)])
def test_crossing_person_does_not_steal_the_speaker(occlude: bool, depth_m: float) -> None:
    t, slots, speaker, _ = _crossing(occlude, depth_m)
    people = make_people(slots, t)
    out = pick_speaker(people)
    seen = ~np.isnan(out.points).all(axis=(1, 2))
    speaker_seen = ~np.isnan(speaker).all(axis=(1, 2))
    np.testing.assert_array_equal(seen, speaker_seen)  # every speaker frame, nothing else
    np.testing.assert_allclose(out.points[seen], speaker[seen], atol=1e-3, equal_nan=True)
    assert out.person is not None
    # the identity is stable: the speaker is one track, the passer another
    ids = track_people(people)
    speaker_slot = ~np.isnan(slots).all(axis=(2, 3)) & np.isclose(
        np.nan_to_num(slots), np.nan_to_num(speaker[:, None])
    ).all(axis=(2, 3))
    assert len(np.unique(ids[speaker_slot])) == 1
    passer_slot = (ids >= 0) & ~speaker_slot
    assert len(np.unique(ids[passer_slot])) == 1
    step = out.provenance.steps[-1]
    assert step["step"] == "pick_speaker" and step["tracks"] == 2


def test_person_override_and_out_of_range() -> None:
    t, slots, _, passer = _crossing(False, 3.5)
    people = make_people(slots, t)
    auto = pick_speaker(people)
    other = 1 - int(auto.person)  # type: ignore[arg-type]
    out = pick_speaker(people, person=other)
    seen = ~np.isnan(out.points).all(axis=(1, 2))
    np.testing.assert_allclose(out.points[seen], passer[seen], atol=1e-3, equal_nan=True)
    with pytest.raises(NormalizeError, match=r"person 5 is out of range; 2 people were tracked"):
        pick_speaker(people, person=5)


def test_central_person_wins_over_an_equally_present_one() -> None:
    t = np.arange(90) / FS
    centre = _pixels(camera_from_body(body_motion(t), translation=(0.0, -0.3, 2.5)))
    side = _pixels(camera_from_body(body_motion(t), translation=(1.5, -0.3, 2.5)))
    people = make_people(np.stack([side, centre], axis=1), t)
    out = pick_speaker(people)
    np.testing.assert_allclose(out.points, centre, atol=1e-3, equal_nan=True)


def test_single_slot_and_empty_input() -> None:
    t = np.arange(10) / FS
    pts = _pixels(camera_from_body(body_motion(t)))[:, None]
    out = pick_speaker(make_people(pts, t))
    assert out.person is None
    np.testing.assert_array_equal(out.points, pts[:, 0].astype(np.float32))
    with pytest.raises(NormalizeError, match="one person"):
        pick_speaker(make_people(pts, t), person=1)
    with pytest.raises(NormalizeError, match="no keypoint frames"):
        pick_speaker(make_people(pts[:0], t[:0]))


@pytest.mark.parametrize("n_people", [3, 7])  # 7 slots: the per-frame Hungarian fallback
def test_many_people_shuffled_with_misses_keep_their_identity(n_people: int) -> None:
    rng = np.random.default_rng(n_people)
    t = np.arange(150) / FS
    people = [
        _pixels(
            camera_from_body(
                body_motion(t + i), translation=(1.2 * (i - n_people // 2), -0.3, 4.0 + 0.3 * i)
            )
        )
        for i in range(n_people)
    ]
    slots = np.stack(people, axis=1)  # (T, P, K, 2)
    truth = np.broadcast_to(np.arange(n_people), (t.size, n_people)).copy()
    missed = rng.random((t.size, n_people)) < 0.05  # short misses: tracks continue
    slots[missed] = np.nan
    truth[missed] = -1
    order = np.argsort(rng.random((t.size, n_people)), axis=1)  # OpenPose re-orders people
    slots = np.take_along_axis(slots, order[:, :, None, None], axis=1)
    truth = np.take_along_axis(truth, order, axis=1)
    ids = track_people(make_people(slots, t, image_size=(4000, 480)))
    np.testing.assert_array_equal(ids < 0, truth < 0)
    for person in range(n_people):
        assert len(np.unique(ids[truth == person])) == 1
    assert int(ids.max()) + 1 == n_people
