"""Small dense linear algebra written out in CasADi SX."""

from __future__ import annotations

import casadi as ca


def ldl_solve(m: ca.SX, b: ca.SX) -> tuple[ca.SX, ca.SX]:
    """``(m^-1 b, smallest pivot)`` by an LDL^T factorisation of the symmetric ``m`` without
    pivoting, written out: a few hundred operations for 7 x 7, against thousands for
    CasADi's symbolic QR. The pivots are all positive iff ``m`` is positive definite."""
    n = m.shape[0]
    low = [[None] * n for _ in range(n)]
    d = []
    for j in range(n):
        dj = m[j, j] - sum((low[j][k] ** 2 * d[k] for k in range(j)), ca.SX(0))
        d.append(dj)
        for i in range(j + 1, n):
            low[i][j] = (m[i, j] - sum((low[i][k] * low[j][k] * d[k] for k in range(j)),
                                       ca.SX(0))) / dj
    cols = []
    for c in range(b.shape[1]):
        y = []
        for i in range(n):  # L y = b
            y.append(b[i, c] - sum((low[i][k] * y[k] for k in range(i)), ca.SX(0)))
        z = [y[i] / d[i] for i in range(n)]
        x = [None] * n
        for i in reversed(range(n)):  # L^T x = z
            x[i] = z[i] - sum((low[k][i] * x[k] for k in range(i + 1, n)), ca.SX(0))
        cols.append(ca.vertcat(*x))
    return ca.horzcat(*cols), ca.mmin(ca.vertcat(*d))
