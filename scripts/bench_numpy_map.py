#!/usr/bin/env python3
"""Peer of the vector-map benchmark (`cargo bench --bench perf`, the "sin, cos and tanh"
table): the 1024² μ1 and μ2 maps of the open loop of

    f = (-4*x1 + tanh(x2), x2^2 - 6*x2 + sin(x1)*x2 + cos(x2))

over x1 in [-10, 10], x2 in [-10, 7], the Jacobian by sympy and evaluated by numpy through
sympy.lambdify, one core. The time per map covers the grid, the Jacobian's entries and μ
(the same work as the Rust map); sympy's differentiation and lambdify are done once before
and reported apart. Prints one JSON object: ns per point, best of `--reps` runs, and the
largest |difference| of its μ1 map from a plain-math reference at a few points.

Needs numpy and sympy (pip install numpy sympy); not part of CI.
"""
import json
import math
import sys
import time

import numpy as np
import sympy as sp

N = 1024
F = ["-4*x1 + tanh(x2)", "x2**2 - 6*x2 + sin(x1)*x2 + cos(x2)"]


def main():
    reps = int(sys.argv[sys.argv.index("--reps") + 1]) if "--reps" in sys.argv else 5
    t0 = time.perf_counter()
    x1, x2 = sp.symbols("x1 x2")
    f = sp.Matrix([sp.sympify(e) for e in F])
    jac = f.jacobian([x1, x2])
    entries = sp.lambdify((x1, x2), list(jac), "numpy")
    t_lambdify = time.perf_counter() - t0

    def jacobian(a, b):
        j = entries(a, b)
        return [np.broadcast_to(np.asarray(e, dtype=float), a.shape) for e in j]

    def grid():
        xs = np.linspace(-10.0, 10.0, N)
        ys = np.linspace(-10.0, 7.0, N)
        return np.meshgrid(xs, ys)

    def mu1():
        a, b = grid()
        j11, j12, j21, j22 = jacobian(a, b)
        return np.maximum(j11 + np.abs(j21), j22 + np.abs(j12))

    def mu2():
        a, b = grid()
        j11, j12, j21, j22 = jacobian(a, b)
        m = 0.5 * (j11 + j22)
        d = 0.5 * (j11 - j22)
        o = 0.5 * (j12 + j21)
        return m + np.sqrt(d * d + o * o)

    out = {"lambdify_ms": t_lambdify * 1e3, "reps": reps}
    for name, fn in (("mu1", mu1), ("mu2", mu2)):
        best = float("inf")
        for _ in range(reps):
            t = time.perf_counter()
            m = fn()
            best = min(best, time.perf_counter() - t)
        out[name + "_ns_per_point"] = best / (N * N) * 1e9
        if name == "mu1":
            err = 0.0
            for iy, ix in ((0, 0), (511, 700), (1023, 1023)):
                a = -10.0 + ix * 20.0 / (N - 1)
                b = -10.0 + iy * 17.0 / (N - 1)
                j11, j12 = -4.0, 1.0 - math.tanh(b) ** 2
                j21, j22 = math.cos(a) * b, 2 * b - 6 + math.sin(a) - math.sin(b)
                want = max(j11 + abs(j21), j22 + abs(j12))
                err = max(err, abs(m[iy, ix] - want))
            out["mu1_check"] = err
    print(json.dumps(out))


if __name__ == "__main__":
    main()
