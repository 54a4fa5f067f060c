#!/usr/bin/python3
"""Work per held value in the fast regime of a noisy run, against independent references (issue 12 item 2).

For a run file of `ptsim run` with dense samples (output.sample_period a divisor of the noise's
period), every held value k whose jump t_k lies in [--from, horizon) is integrated again by
scipy, from the engine's own x(t_k), in the measurement's coordinates of that held value,

    x_hat' = A x_hat + B u(x_hat) - A q1_k,     x = x_hat - q1_k      (no disturbance),

with the law u_pt / u_ct / u_fxt evaluated by tools/disturbed_reference.py's Law (not by the
engine) and q1_k = x_measured - x at the run's samples inside the held value. Each method
(DOP853: order 8 with a 7th-order dense output; LSODA: Adams / BDF with a stiffness switch, the
closest multistep code to the engine's CVODE Adams; Radau IIA order 5) runs at each --rtols value
(atol = rtol 1e-3 ||x_hat(t_k)||) to where x_hat has come within --arrive (relative) of the held
value's rest point x_hat* (the state the engine's linearised solution takes from there,
simulator.cpp "Run::rest_until"); x_hat* and the ground truth at the samples come from Radau at
--truth-rtol over the whole held value. Counted: steps and right-hand side evaluations (scipy's
nfev; Radau's Jacobian is by differences, counted in nfev too) per held value up to the arrival,
and the worst error |x - x_truth| / ||x0|| (Euclidean, as the fidelity tests) at the samples up
to it. The engine's error is taken at
the same samples over the whole held value (its linearised solution included).

Output: one line per method and tolerance, and the engine's error; the engine's steps per held
value come from two `ptsim run`s (horizons --from and the run's), not from this script.
Needs scipy (Debian: apt-get install python3-scipy), which tools/setup does not install.
Usage: tools/fast_regime_reference.py RUN.h5 [--from 1.0] [--count 20] [--rtols 1e-6,1e-7,1e-8]
"""
import argparse
import math
import os
import sys

import numpy as np
from scipy.integrate import solve_ivp

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
from disturbed_reference import Law, read_run  # noqa: E402  (one implementation of the laws)


def held_values(t, x, xm, period, t_from, horizon, count):
    """(t_k, t_{k+1}, x(t_k), q1_k, sample indices inside) for the held values from t_from."""
    near = 1e-9 * period
    k0 = int(math.floor(t_from / period + 0.5))
    out = []
    k = k0
    while len(out) < count and (k + 1) * period <= horizon + near:
        a, b = k * period, (k + 1) * period
        start = np.flatnonzero(np.abs(t - a) <= near)
        inside = np.flatnonzero((t > a + near) & (t < b - near))
        if len(start) == 0 or len(inside) == 0:
            sys.exit("the run's samples do not resolve the held value at t = %g" % a)
        q1 = xm[inside[0]] - x[inside[0]]
        out.append((a, b, x[start[0]], q1, inside))
        k += 1
    return out


def read_held_run(path):
    """The run file's scenario, design, A, B, samples (t, x, x_measured), hold period, horizon, law
    kind, the law (tools/disturbed_reference.py), x0 and its Euclidean norm."""
    scenario, d, A, B, run, x0 = read_run(path)
    t = np.asarray(run["t"][()], dtype=float)
    x = np.asarray(run["x"][()], dtype=float)
    xm = np.asarray(run["x_measured"][()], dtype=float)
    kind = scenario["controller"]["kind"]
    return (scenario, d, A, B, t, x, xm, float(scenario["noise"]["period"]),
            float(scenario.get("horizon", 2.0)), kind, Law(d, x0, kind), x0,
            float(np.linalg.norm(x0)))  # errors relative to the Euclidean ||x0||, as the tests'


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("run_file")
    ap.add_argument("--from", dest="t_from", type=float, default=1.0)
    ap.add_argument("--count", type=int, default=20)
    ap.add_argument("--rtols", default="1e-6,1e-7,1e-8,1e-9")
    ap.add_argument("--methods", default="DOP853,LSODA,Radau",
                    help="scipy methods; a suffix /s integrates in the regularised time s")
    ap.add_argument("--arrive", type=float, default=1e-3)
    ap.add_argument("--truth-rtol", type=float, default=1e-12)
    args = ap.parse_args()
    scenario, d, A, B, t, x, xm, period, horizon, kind, law, x0, n0 = read_held_run(args.run_file)
    values = held_values(t, x, xm, period, args.t_from, horizon, args.count)
    nfev = [0]

    def field(q1):
        p = -A @ q1

        def rhs(_, xh):
            nfev[0] += 1
            return A @ xh + B @ law.control(xh)[0] + p
        return rhs

    T = float(scenario["T"])

    def regularised(method, q1, a, b, xh0, rtol, x_star, scale, s_true):
        """The held value in the law's regularised time s, dt/ds = r T (r = ||x_hat / c||_d,
        which the law computes anyway): y = (t - t_k, x_hat), y' = r T (1, F(x_hat)). The
        transient's time scale ~r T (README, Known limits) becomes O(1) in s, as in the polar
        phase (simulator.hpp). Errors at 16 points of every step against the truth at their t."""
        p = -A @ q1

        def rhs(_, y):
            nfev[0] += 1
            u, log_r = law.control(y[1:])
            g = math.exp(log_r) * T
            return np.concatenate(([g], g * (A @ y[1:] + B @ u + p)))

        def arrived(_, y):
            return np.linalg.norm(y[1:] - x_star) - args.arrive * scale
        arrived.terminal = True
        arrived.direction = -1

        def held_end(_, y):
            return y[0] - (b - a)
        held_end.terminal = True
        r0 = math.exp(law.log_norm(xh0 / law.c))
        y0 = np.concatenate(([0.0], xh0))
        atol = np.concatenate(([1e-3 * rtol * r0 * T], np.full(len(xh0), 1e-3 * rtol * np.linalg.norm(xh0))))
        s = solve_ivp(rhs, (0.0, 1e3), y0, method=method, rtol=rtol, atol=atol,
                      events=[arrived, held_end], dense_output=True)
        grid = np.unique(np.concatenate([np.linspace(u, v, 17) for u, v in zip(s.t[:-1], s.t[1:])]))
        ys = s.sol(grid)
        err = np.linalg.norm(ys[1:].T - s_true.sol(ys[0]).T, axis=1)
        return s, err

    # Ground truth per held value: Radau at truth_rtol over the whole held value. Every held value
    # is integrated in its own time t - t_k (the loop is autonomous between jumps): in t itself
    # the steps near x_hat = 0 fell below the spacing of the doubles at t_k (Radau failed at
    # t = 27 on the double integrator, fxt, T = 100, noise 1e-6 ||x0|| held 1e-2 T, where the
    # transient passes within ~2e-9 of the law's singular point).
    truth = []
    engine_error = 0.0
    for a, b, xk, q1, inside in values:
        xh0 = xk + q1
        rhs = field(q1)
        s = solve_ivp(rhs, (0.0, b - a), xh0, method="Radau", rtol=args.truth_rtol,
                      atol=1e-3 * args.truth_rtol * np.linalg.norm(xh0), dense_output=True)
        if not s.success:
            sys.exit("truth failed at t = %g: %s" % (a, s.message))
        x_star = s.y[:, -1]
        truth.append((s, x_star))
        ref = s.sol(t[inside] - a).T - q1
        engine_error = max(engine_error, float(np.max(np.linalg.norm(x[inside] - ref, axis=1))) / n0)
    print("%s held %g: %d held values from t = %g; engine worst error at the samples %.2e ||x0||"
          % (kind, period, len(values), args.t_from, engine_error))
    print("method rtol steps/held nfev/held worst_error/||x0|| (to within %g of x_hat*)" % args.arrive)
    for method in filter(None, args.methods.split(",")):  # --methods "": the engine's error only
        for rtol in [float(v) for v in args.rtols.split(",")]:
            steps = evals = 0
            worst = 0.0
            for (a, b, xk, q1, inside), (s_true, x_star) in zip(values, truth):
                xh0 = xk + q1
                scale = np.linalg.norm(x_star)

                def arrived(_, xh, x_star=x_star, scale=scale):
                    return np.linalg.norm(xh - x_star) - args.arrive * scale
                arrived.terminal = True
                arrived.direction = -1
                nfev[0] = 0
                if method.endswith("/s"):
                    s, err = regularised(method[:-2], q1, a, b, xh0, rtol, x_star, scale, s_true)
                else:
                    s = solve_ivp(field(q1), (0.0, b - a), xh0, method=method, rtol=rtol,
                                  atol=1e-3 * rtol * np.linalg.norm(xh0), events=arrived,
                                  dense_output=True)
                    pts = inside[t[inside] - a <= s.t[-1]]
                    err = (np.linalg.norm(s.sol(t[pts] - a).T - s_true.sol(t[pts] - a).T, axis=1)
                           if len(pts) else np.zeros(1))
                if not s.success:
                    sys.exit("%s at rtol %g failed at t = %g: %s" % (method, rtol, a, s.message))
                steps += len(s.t) - 1
                evals += nfev[0]
                worst = max(worst, float(np.max(err)) / n0)
            m = len(values)
            print("%s %.0e %.1f %.1f %.2e" % (method, rtol, steps / m, evals / m, worst))
            sys.stdout.flush()


if __name__ == "__main__":
    main()
