"""Pure-Python (numpy + pin) reference of the kernel's fixed-step explicit RK shoot.

Same algorithm as the compiled kernel: f(x) = (v, aba(q, v, tau)) with Convention.WORLD
(bitwise equal to the ddq of computeABADerivatives), sensitivities Phi = dx/dv0 propagated
through the discrete RK map with the stage Jacobians [[0, I], [da/dq, da/dv]].
"""

from __future__ import annotations

import numpy as np
import pinocchio as pin


def rk4_tableau():
    A = np.zeros((4, 4))
    A[1, 0] = A[2, 1] = 0.5
    A[3, 2] = 1.0
    return A, np.array([1, 2, 2, 1]) / 6.0, np.array([0, 0.5, 0.5, 1.0])


def dop853_tableau():
    """scipy's DOP853 coefficients: the 12 stages that build the 8th-order solution."""
    from scipy.integrate._ivp import dop853_coefficients as dc
    return (np.array(dc.A[:12, :12], dtype=float), np.array(dc.B, dtype=float),
            np.array(dc.C[:12], dtype=float))


def shoot(model, q0, v0, tau, duration, n_steps, A, b, c, sensitivities=True, data=None):
    data = model.createData() if data is None else data
    n = model.nv
    s = len(b)
    h = duration / n_steps
    x = np.concatenate([q0, v0]).astype(float)
    K = np.zeros((s, 2 * n))
    Phi = np.vstack([np.zeros((n, n)), np.eye(n)]) if sensitivities else None
    dK = np.zeros((s, 2 * n, n))
    for _ in range(n_steps):
        for i in range(s):
            X = x.copy()
            dX = Phi.copy() if sensitivities else None
            for j in range(i):
                if A[i, j] != 0.0:
                    X += (h * A[i, j]) * K[j]
                    if sensitivities:
                        dX += (h * A[i, j]) * dK[j]
            q, v = X[:n], X[n:]
            if sensitivities:
                pin.computeABADerivatives(model, data, q, v, tau)
                a = data.ddq
                dK[i, :n] = dX[n:]
                dK[i, n:] = data.ddq_dq @ dX[:n] + data.ddq_dv @ dX[n:]
            else:
                a = pin.aba(model, data, q, v, tau, pin.Convention.WORLD)
            K[i, :n] = v
            K[i, n:] = a
        for i in range(s):
            if b[i] != 0.0:
                x += (h * b[i]) * K[i]
                if sensitivities:
                    Phi += (h * b[i]) * dK[i]
    if not sensitivities:
        return x[:n], x[n:], None, None
    return x[:n], x[n:], Phi[:n], Phi[n:]


def trajectory(model, q0, v0, tau, duration, n_steps, A, b, c):
    Q = [np.asarray(q0, float)]
    V = [np.asarray(v0, float)]
    data = model.createData()
    q, v = Q[0], V[0]
    for _ in range(n_steps):
        q, v, _, _ = shoot(model, q, v, tau, duration / n_steps, 1, A, b, c, False, data)
        Q.append(q)
        V.append(v)
    t = duration * np.arange(n_steps + 1) / n_steps
    return t, np.array(Q), np.array(V)
