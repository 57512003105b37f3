"""The localist attractor network: eqs. 1–4 by hand, convergence, spurious responses."""

from __future__ import annotations

import numpy as np
import pytest

from gesturedata.errors import RecognitionError
from gesturedata.recognition import lan_step, run_lan


def test_update_equations_on_a_hand_worked_two_attractor_example() -> None:
    # n = 1, attractors w1 = 0, w2 = 1, sigma = 0.25, pi = 1, sigma_z = 0.5, e = y(0) = 0.2.
    # eq. 1: log g1 = -0.2²/(2·0.0625) = -0.32, log g2 = -0.8²/0.125 = -5.12,
    #        q1 = 1/(1 + e^-4.8) = 0.9918374, q2 = 0.0081626
    # eq. 4: σy² = (q1·0.04 + q2·0.64)/1 = 0.04 + 0.6·q2 = 0.0448975
    # eq. 3: α = 0.0448975 / (0.0448975 + 0.25) = 0.1522479
    # eq. 2: y(1) = α·0.2 + (1 − α)·(q1·0 + q2·1) = 0.0304496 + 0.0069198 = 0.0373694
    w = np.array([[0.0], [1.0]])
    step = lan_step(
        np.array([[0.2]]), np.array([[0.2]]), w, np.array([0.25, 0.25]), np.array([1.0, 1.0]), 0.5
    )
    np.testing.assert_allclose(step.q[0], [0.9918374, 0.0081626], atol=1e-7)
    np.testing.assert_allclose(step.sigma_y2[0], 0.0448975, atol=1e-7)
    np.testing.assert_allclose(step.alpha[0], 0.1522479, atol=1e-7)
    np.testing.assert_allclose(step.y[0, 0], 0.0373694, atol=1e-7)
    # the whole run converges to w1; q2 ≈ e^-8 there leaves the state 6e-4 off w1, inside the
    # at_tol·σ = 0.0025 that counts as "at the attractor"
    res = run_lan(np.array([0.2]), w, 0.25, sigma_z=0.5)
    assert res.index.tolist() == [0]
    assert res.converged[0] and res.iterations[0] < 20
    assert res.distances[0, 0] < 0.01 * 0.25
    np.testing.assert_allclose(res.trace[0, 1, 0], 0.0373694, atol=1e-7)


def test_pulls_change_which_attractor_wins() -> None:
    w = np.array([[0.0], [1.0]])
    # halfway between: equal pulls tie, a stronger pull on w2 takes the state there
    step = lan_step(
        np.array([[0.5]]), np.array([[0.5]]), w, np.array([0.2, 0.2]), np.array([1.0, 4.0]), 0.1
    )
    np.testing.assert_allclose(step.q[0], [0.2, 0.8])


def test_clean_inputs_converge_to_the_nearest_attractor() -> None:
    rng = np.random.default_rng(3)
    n, m = 40, 6
    w = rng.normal(0.0, 1.0, (m, n))
    truth = rng.integers(0, m, 200)
    e = w[truth] + rng.normal(0.0, 0.01, (200, n))
    res = run_lan(e, w, 0.05, sigma_z=0.1)
    assert (res.index == truth).all()
    assert res.converged.all()
    assert res.iterations.max() <= 10
    assert (res.distances[np.arange(200), truth] < 1e-6).all()


def test_far_input_with_small_sigma_z_is_unknown() -> None:
    w = np.array([[0.0, 0.0], [1.0, 0.0]])
    far = np.array([[5.0, 5.0]])
    res = run_lan(far, w, 0.1, sigma_z=0.05)
    assert res.index.tolist() == [-1]  # spurious response: settles away from every attractor
    assert res.converged[0]
    assert res.distances.min() > 1.0
    # the same input with an unreliable observation (large sigma_z) is pulled in
    res = run_lan(far, w, 0.1, sigma_z=5.0)
    assert res.index.tolist() == [1]


def test_rejection_radius_is_two_sqrt_n_sigma_z() -> None:
    # one attractor at 0: the state converges for D < 2·sqrt(n)·sigma_z and stops short beyond
    n, sz = 4, 0.1
    w = np.zeros((1, n))
    radius = 2 * np.sqrt(n) * sz
    inside = np.full((1, n), 0.9 * radius / np.sqrt(n))
    outside = np.full((1, n), 1.1 * radius / np.sqrt(n))
    assert run_lan(inside, w, 1.0, sigma_z=sz, max_iter=2000).index.tolist() == [0]
    out = run_lan(outside, w, 1.0, sigma_z=sz, max_iter=2000)
    assert out.index.tolist() == [-1]
    d = 1.1 * radius
    expected = (d + np.sqrt(d * d - 4 * n * sz * sz)) / 2  # the spurious fixed point
    np.testing.assert_allclose(out.distances[0, 0], expected, rtol=1e-6)


def test_bad_parameters_are_clear_errors() -> None:
    w = np.zeros((2, 3))
    with pytest.raises(RecognitionError, match="features"):
        run_lan(np.zeros((1, 4)), w, 0.1)
    with pytest.raises(RecognitionError, match="sigma"):
        run_lan(np.zeros((1, 3)), w, -1.0)
    with pytest.raises(RecognitionError, match="finite"):
        run_lan(np.full((1, 3), np.nan), w, 0.1)
