"""Eq. (1) of Costa e Silva et al.: a minimum-jerk movement plus a bounce, per joint.

With ``tau = t / T`` in [0, 1] and ``v = -ln 2 / ln tb``::

    theta(t) = theta0 + (thetaf - theta0)(10 tau^3 - 15 tau^4 + 6 tau^5)
             + v0 T (tau - 6 tau^3 + 8 tau^4 - 3 tau^5)
             + 1/2 a0 T^2 (tau^2 - 3 tau^3 + 3 tau^4 - tau^5)
             + (thetab - theta0) sin^2(pi tau^v)

The bounce term ``sin^2(pi tau^v)`` is 0 at both ends and 1 at ``t = tb T`` (``tau^v = 1/2``).
``thetab = None`` (or ``thetab = theta0``) is the direct movement.

Units: ``t`` and ``T`` in seconds (the paper uses normalised time, ``T = 1``), angles in rad,
``v0`` in rad/s, ``a0`` in rad/s^2. Velocities and accelerations are with respect to real time.

As printed, the bounce term has a non-zero acceleration at both ends for ``tb = 0.5``
(``2 pi^2 (thetab - theta0) / T^2``), and an unbounded one at ``t = 0`` for ``tb > 0.5``.
This module reproduces the equation exactly; it does not alter it.

The same formula serves numpy arrays (:func:`evaluate`, vectorised over ``t``) and CasADi
expressions (:func:`evaluate_casadi`, used inside the NLPs).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import casadi as ca
import numpy as np

from planners.errors import InvalidInputError

#: Smallest normalised time used in the bounce derivatives, to avoid 0 ** negative.
_TAU_MIN = 1e-12


def minjerk(s: Any) -> Any:
    """The minimum-jerk profile 10 s^3 - 15 s^4 + 6 s^5 of ``s`` clipped to [0, 1] (a number
    or each element of an array): 0 at 0, 1 at 1, zero rate and acceleration at both ends."""
    s = np.clip(s, 0.0, 1.0)
    return s**3 * (10 - 15 * s + 6 * s * s)


def bounce_exponent(tb: float) -> float:
    """The exponent ``v = -ln 2 / ln tb`` that puts the bounce peak at ``tau = tb``.

    Args:
        tb: Normalised time of the bounce peak, in (0, 1) (dimensionless).
    """
    if not (0.0 < tb < 1.0) or math.isnan(tb):
        raise InvalidInputError(f"tb = {tb!r} is outside the allowed open interval (0, 1)")
    return -math.log(2.0) / math.log(tb)


def _terms(tau: Any, lib: Any, v: float) -> tuple[Any, ...]:
    """Basis functions of Eq. (1) in normalised time and their first two tau-derivatives."""
    t2, t3, t4, t5 = tau**2, tau**3, tau**4, tau**5
    pos = (10 * t3 - 15 * t4 + 6 * t5, 30 * t2 - 60 * t3 + 30 * t4, 60 * tau - 180 * t2 + 120 * t3)
    vel = (tau - 6 * t3 + 8 * t4 - 3 * t5, 1 - 18 * t2 + 32 * t3 - 15 * t4,
           -36 * tau + 96 * t2 - 60 * t3)
    acc = (t2 - 3 * t3 + 3 * t4 - t5, 2 * tau - 9 * t2 + 12 * t3 - 5 * t4,
           2 - 18 * tau + 36 * t2 - 20 * t3)
    s = tau**v
    bounce = lib.sin(math.pi * s) ** 2
    ts = lib.fmax(tau, _TAU_MIN) if lib is ca else np.maximum(tau, _TAU_MIN)
    d_bounce = math.pi * v * ts ** (v - 1) * lib.sin(2 * math.pi * s)
    dd_bounce = math.pi * v * ((v - 1) * ts ** (v - 2) * lib.sin(2 * math.pi * s)
                               + 2 * math.pi * v * ts ** (2 * v - 2) * lib.cos(2 * math.pi * s))
    return pos, vel, acc, (bounce, d_bounce, dd_bounce)


def _combine(tau, theta0, thetaf, thetab, v0, a0, T, tb, lib):  # noqa: ANN001, ANN202
    v = bounce_exponent(tb)
    pos, vel, acc, bnc = _terms(tau, lib, v)
    df = thetaf - theta0
    db = thetab - theta0
    out = []
    for k in range(3):  # k-th tau-derivative, scaled to real time by T^-k
        val = df * pos[k] + v0 * T * vel[k] + 0.5 * a0 * T**2 * acc[k] + db * bnc[k]
        out.append(val / T**k)
    out[0] = out[0] + theta0
    return tuple(out)


@dataclass(frozen=True)
class JointSamples:
    """Joint positions [rad], velocities [rad/s] and accelerations [rad/s^2], shape (m, n)."""

    q: np.ndarray
    qd: np.ndarray
    qdd: np.ndarray


def _as_vector(name: str, value: Any, n: int | None) -> np.ndarray:
    arr = np.atleast_1d(np.asarray(value, dtype=float))
    if arr.ndim != 1 or (n is not None and arr.shape[0] not in (1, n)):
        raise InvalidInputError(f"{name} has shape {arr.shape}; expected ({n},)")
    if not np.all(np.isfinite(arr)):
        raise InvalidInputError(f"{name} = {arr.tolist()} contains NaN or inf")
    return arr if n is None or arr.shape[0] == n else np.full(n, arr[0])


def evaluate(
    t: Any,
    theta0: Any,
    thetaf: Any,
    thetab: Any | None = None,
    v0: Any = 0.0,
    a0: Any = 0.0,
    T: float = 1.0,
    tb: float = 0.5,
) -> JointSamples:
    """Eq. (1) in numpy, vectorised over time.

    Args:
        t: Times [s], scalar or shape (m,). Values outside [0, T] hold the end points
            (position theta0 / thetaf, zero velocity and acceleration after T).
        theta0: Initial joint positions [rad], shape (n,).
        thetaf: Final joint positions [rad], shape (n,).
        thetab: Bounce posture [rad], shape (n,); None for the direct movement.
        v0: Initial velocities [rad/s], scalar or (n,).
        a0: Initial accelerations [rad/s^2], scalar or (n,).
        T: Movement duration [s], > 0.
        tb: Normalised time of the bounce peak, in (0, 1).

    Returns:
        Samples of shape (m, n) (m = 1 for a scalar ``t``).
    """
    if not (T > 0.0 and math.isfinite(T)):
        raise InvalidInputError(f"T = {T!r} s must be a positive finite duration")
    theta0 = _as_vector("theta0", theta0, None)
    n = theta0.shape[0]
    thetaf = _as_vector("thetaf", thetaf, n)
    thetab = theta0 if thetab is None else _as_vector("thetab", thetab, n)
    v0 = _as_vector("v0", v0, n)
    a0 = _as_vector("a0", a0, n)
    t = _as_vector("t", t, None)
    tau = np.clip(t / T, 0.0, 1.0)[:, None]
    q, qd, qdd = _combine(tau, theta0, thetaf, thetab, v0, a0, T, tb, np)
    after = (t > T)[:, None]
    return JointSamples(q=q, qd=np.where(after, 0.0, qd), qdd=np.where(after, 0.0, qdd))


def evaluate_casadi(
    tau: Any,
    theta0: Any,
    thetaf: Any,
    thetab: Any,
    v0: Any = 0.0,
    a0: Any = 0.0,
    T: Any = 1.0,
    tb: float = 0.5,
) -> tuple[Any, Any, Any]:
    """Eq. (1) as CasADi expressions at one normalised time ``tau`` in [0, 1].

    Any argument but ``tb`` may be symbolic (SX/MX) or numeric; vectors are column vectors.

    Returns:
        ``(q, qd, qdd)`` [rad, rad/s, rad/s^2], with derivatives taken in real time.
    """
    return _combine(tau, theta0, thetaf, thetab, v0, a0, T, tb, ca)


@dataclass(frozen=True)
class Eq1Trajectory:
    """One Eq. (1) movement of n joints; ``thetab = None`` is the direct movement.

    Attributes:
        theta0: Initial positions [rad], shape (n,).
        thetaf: Final positions [rad], shape (n,).
        thetab: Bounce posture [rad], shape (n,), or None.
        v0: Initial velocities [rad/s], shape (n,).
        a0: Initial accelerations [rad/s^2], shape (n,).
        T: Duration [s].
        tb: Normalised bounce time, in (0, 1).
    """

    theta0: np.ndarray
    thetaf: np.ndarray
    thetab: np.ndarray | None
    v0: np.ndarray
    a0: np.ndarray
    T: float = 1.0
    tb: float = 0.5

    def sample(self, t: Any) -> JointSamples:
        """Positions, velocities and accelerations at times ``t`` [s] (see :func:`evaluate`)."""
        return evaluate(t, self.theta0, self.thetaf, self.thetab, self.v0, self.a0, self.T,
                        self.tb)

    def with_duration(self, T: float) -> Eq1Trajectory:
        """The same path executed in ``T`` seconds (v0, a0 kept in real time)."""
        return Eq1Trajectory(self.theta0, self.thetaf, self.thetab, self.v0, self.a0, T, self.tb)
