"""Eq. (1): boundary values, bounce peak, velocity profile, numpy == CasADi."""

import math

import casadi as ca
import numpy as np
import pytest

from planners import trajectory
from planners.errors import InvalidInputError

RNG = np.random.default_rng(3)
TH0 = RNG.uniform(-1, 1, 7)
THF = RNG.uniform(-1, 1, 7)
THB = RNG.uniform(-1, 1, 7)
V0 = RNG.uniform(-0.5, 0.5, 7)
A0 = RNG.uniform(-0.5, 0.5, 7)


@pytest.mark.parametrize("T", [1.0, 2.5])
def test_direct_boundary_values(T):
    s = trajectory.evaluate([0.0, T], TH0, THF, None, V0, A0, T=T)
    # Tolerance: the polynomial is exact; 1e-12 covers rounding.
    np.testing.assert_allclose(s.q[0], TH0, atol=1e-12)
    np.testing.assert_allclose(s.qd[0], V0, atol=1e-12)
    np.testing.assert_allclose(s.qdd[0], A0, atol=1e-12)
    np.testing.assert_allclose(s.q[1], THF, atol=1e-12)
    np.testing.assert_allclose(s.qd[1], 0.0, atol=1e-12)
    np.testing.assert_allclose(s.qdd[1], 0.0, atol=1e-12)


@pytest.mark.parametrize("tb", [0.3, 0.5])
def test_bounce_boundary_values_and_peak(tb):
    T = 2.0
    s = trajectory.evaluate([0.0, T], TH0, THF, THB, T=T, tb=tb)
    np.testing.assert_allclose(s.q[0], TH0, atol=1e-12)
    np.testing.assert_allclose(s.q[1], THF, atol=1e-12)
    np.testing.assert_allclose(s.qd, 0.0, atol=1e-9)
    # Bounce component alone reaches thetab - theta0 at t = tb T.
    v = trajectory.bounce_exponent(tb)
    _, _, _, (b, _, _) = trajectory._terms(np.array(tb), np, v)
    assert b == pytest.approx(1.0, abs=1e-12)
    both = trajectory.evaluate(tb * T, TH0, THF, THB, T=T, tb=tb).q[0]
    direct = trajectory.evaluate(tb * T, TH0, THF, None, T=T, tb=tb).q[0]
    np.testing.assert_allclose(both - direct, THB - TH0, atol=1e-12)


def test_bounce_end_acceleration_as_printed():
    # For tb = 0.5 (v = 1) the printed bounce term has qdd = 2 pi^2 (thetab - theta0) / T^2
    # at both ends; we reproduce the equation, not a corrected one.
    T = 1.5
    s = trajectory.evaluate([0.0, T], TH0, TH0, THB, T=T)
    np.testing.assert_allclose(s.qdd[0], 2 * math.pi**2 * (THB - TH0) / T**2, rtol=1e-9)


def test_derivatives_match_finite_differences():
    T, h = 1.7, 1e-6
    t = np.linspace(0.05, T - 0.05, 23)
    f = lambda tt: trajectory.evaluate(tt, TH0, THF, THB, V0, A0, T=T, tb=0.4)  # noqa: E731
    s = f(t)
    # Central differences: error O(h^2) ~ 1e-10, rounding ~ 1e-10 / h; 1e-5 is safe.
    np.testing.assert_allclose(s.qd, (f(t + h).q - f(t - h).q) / (2 * h), atol=1e-5)
    np.testing.assert_allclose(s.qdd, (f(t + h).qd - f(t - h).qd) / (2 * h), atol=1e-4)


def test_direct_velocity_single_peaked():
    t = np.linspace(0, 1, 201)
    qd = trajectory.evaluate(t, [0.0], [1.0]).qd[:, 0]
    k = int(np.argmax(qd))
    assert k == 100  # the peak is at the middle for a rest-to-rest movement
    assert np.all(np.diff(qd[: k + 1]) > 0) and np.all(np.diff(qd[k:]) < 0)


def test_after_T_holds_final_posture():
    s = trajectory.evaluate([3.0], TH0, THF, THB, T=2.0)
    np.testing.assert_allclose(s.q[0], THF, atol=1e-12)
    assert np.all(s.qd == 0) and np.all(s.qdd == 0)


def test_casadi_equals_numpy():
    x = ca.SX.sym("x", 7)
    T = 1.3
    for tau in (0.0, 0.21, 0.5, 0.9, 1.0):
        q, qd, qdd = trajectory.evaluate_casadi(tau, ca.DM(TH0), ca.DM(THF), x, ca.DM(V0),
                                                ca.DM(A0), T, 0.35)
        f = ca.Function("f", [x], [q, qd, qdd])
        s = trajectory.evaluate(tau * T, TH0, THF, THB, V0, A0, T=T, tb=0.35)
        for got, want in zip(f(THB), (s.q, s.qd, s.qdd), strict=True):
            np.testing.assert_allclose(np.array(got).ravel(), want[0], atol=1e-9)


@pytest.mark.parametrize("kw", [{"tb": 1.0}, {"tb": 0.0}, {"T": 0.0}, {"T": float("nan")}])
def test_invalid_inputs_raise(kw):
    with pytest.raises(InvalidInputError):
        trajectory.evaluate(0.5, TH0, THF, **kw)


def test_nan_pose_raises_naming_value():
    with pytest.raises(InvalidInputError, match="thetaf"):
        trajectory.evaluate(0.5, TH0, [np.nan] * 7)
