#!/usr/bin/env python3
"""Side-by-side baseline for the simulator benchmark: scipy's solve_ivp with events on the
Example 1 pair (x0 = (1,4), y0 = (2,5), t in [0, 3]), with the switching handled the usual
way (integrate F+ until the event x2 = 2, then restart with F- = f).

It reports the wall time per pair and the error at t = 3 against the closed form, for the
same tolerances that `cargo bench --bench perf` uses, so the two can be compared at equal
accuracy. Needs numpy and scipy (pip install numpy scipy); not part of CI.
"""
import math
import time

import numpy as np
from scipy.integrate import solve_ivp


def f_plus(t, x):
    u = -10.0 * x[1]
    return [-4.0 * x[0] + u, x[1] ** 2 - 6.0 * x[1] + 2.0 * u]


def f_minus(t, x):
    return [-4.0 * x[0], x[1] ** 2 - 6.0 * x[1]]


def sigma(t, x):
    return x[1] - 2.0


sigma.terminal = True
sigma.direction = -1


def pair(method, rtol, atol):
    finals = []
    for x0 in ([1.0, 4.0], [2.0, 5.0]):
        a = solve_ivp(f_plus, (0.0, 3.0), x0, method=method, rtol=rtol, atol=atol, events=sigma)
        tc = a.t_events[0][0]
        xc = a.y_events[0][0]
        b = solve_ivp(f_minus, (tc, 3.0), xc, method=method, rtol=rtol, atol=atol)
        finals.append((tc, b.y[:, -1]))
    return finals


def exact_final(x0):
    """Closed form at t = 3 (see tests/it/reference.rs)."""
    x20 = x0[1]
    a = 26.0
    tc = math.log((0.5 - 1 / a) / (1 / x20 - 1 / a)) / a

    def x2p(t):
        return 1.0 / (1 / a + (1 / x20 - 1 / a) * math.exp(a * t))

    # x1(tc) by Gauss-Legendre quadrature of e^{4s} u(s)
    xs, ws = np.polynomial.legendre.leggauss(64)
    s = 0.5 * tc * (xs + 1)
    integral = 0.5 * tc * np.sum(ws * np.exp(4 * s) * (-10.0) * np.array([x2p(v) for v in s]))
    x1c = math.exp(-4 * tc) * (x0[0] + integral)
    dt = 3.0 - tc
    x2 = 1.0 / (1 / 6 + (1 / 2 - 1 / 6) * math.exp(6 * dt))
    return tc, np.array([x1c * math.exp(-4 * dt), x2])


def main():
    exact = [exact_final([1.0, 4.0]), exact_final([2.0, 5.0])]
    print("| solver | rtol | atol | time per pair | max rel. error at t=3 | event time error |")
    print("|---|---|---|---|---|---|")
    for method in ("RK45", "DOP853"):
        for rtol, atol in ((1e-9, 1e-6), (1e-9, 1e-12)):
            reps = 20
            best = float("inf")
            for _ in range(reps):
                t0 = time.perf_counter()
                res = pair(method, rtol, atol)
                best = min(best, time.perf_counter() - t0)
            err = max(float(np.max(np.abs(r[1] - e[1]) / np.abs(e[1]))) for r, e in zip(res, exact))
            terr = max(abs(r[0] - e[0]) for r, e in zip(res, exact))
            print(f"| scipy {method} | {rtol:g} | {atol:g} | {best * 1e3:.2f} ms | {err:.2e} | {terr:.1e} |")


if __name__ == "__main__":
    main()
