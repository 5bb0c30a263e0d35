"""One Matsuoka unit of the compiled CPG against scipy's ODE solver."""

import numpy as np
from numba import njit
from scipy.integrate import solve_ivp

from cpgwalk.core.step import cpg_step

TAU, TAU_P, BETA, U0, W = 0.285, 0.302, 3.078, 0.805, -2.0


@njit(cache=True)
def _euler_unit(dt, n_steps):
    u = np.zeros(8)
    u[0] = 0.1
    v = np.zeros(8)
    y = np.zeros(8)
    y[0] = 0.1
    act = np.zeros(8)
    feedback = np.zeros(8)
    dt_tau = np.full(8, dt / TAU)
    dt_tau_p = np.full(8, dt / TAU_P)
    conn_to = np.array([0, 1])
    conn_from = np.array([1, 0])
    conn_w = np.array([W, W])
    out = np.empty(n_steps)
    for s in range(n_steps):
        cpg_step(u, v, y, act, feedback, dt_tau, dt_tau_p, BETA, U0, conn_to, conn_from, conn_w)
        out[s] = y[0] - y[1]
    return out


def _period(t, signal):
    up = np.nonzero((signal[1:] > 0) & (signal[:-1] <= 0))[0]
    crossings = t[up] - signal[up] * (t[up + 1] - t[up]) / (signal[up + 1] - signal[up])
    return np.diff(crossings[-6:]).mean()


def test_matsuoka_unit_period_matches_solve_ivp():
    def rhs(_, s):
        u1, u2, v1, v2 = s
        y1, y2 = max(u1, 0.0), max(u2, 0.0)
        return [(U0 - u1 + W * y2 - BETA * v1) / TAU, (U0 - u2 + W * y1 - BETA * v2) / TAU,
                (y1 - v1) / TAU_P, (y2 - v2) / TAU_P]

    T = 20.0
    sol = solve_ivp(rhs, (0, T), [0.1, 0, 0, 0], method="LSODA", rtol=1e-10, atol=1e-12, max_step=1e-3,
                    dense_output=True)
    t = np.linspace(10, T, 400001)
    u1, u2 = sol.sol(t)[:2]
    reference = _period(t, np.maximum(u1, 0) - np.maximum(u2, 0))
    dt = 1e-5
    out = _euler_unit(dt, int(T / dt))
    tt = (np.arange(out.size) + 1) * dt
    keep = tt >= 10
    period = _period(tt[keep], out[keep])
    assert 0.5 < reference < 3.0
    assert abs(period - reference) / reference < 1e-3
