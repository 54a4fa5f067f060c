#!/usr/bin/python3
"""Steps per held value of the fast regime's transient in three formulations (issue 12 item 2).

The question: does the frame of the nominal homogeneous flow (rotating_frame.hpp) make the
transient of a held value after T cheap? For a run file of `ptsim run` with dense samples
(tools/fast_regime_reference.py: the held values rebuilt from x_measured - x), each held value's
transient of the measurement x_hat = x + q1_k,

    x_hat' = A x_hat + B u(x_hat) + p,    p = -A q1_k   (no disturbance),

is integrated from the engine's x(t_k) until ||x_hat - x_hat*|| <= --arrive ||x_hat*|| (where the
engine's linearised solution about the rest point takes over, simulator.cpp Run::rest_until) by
one variable-order Adams code (scipy's VODE, the ancestor of CVODE's Adams, order <= 8 as the
engine's CVODE) in
  (a) physical time t, on x_hat (the engine's formulation; rtol tau, atol 0.1 tau ||x_hat||);
  (b) the fixed polar frame in the law's regularised time sigma: x_hat = c d(rho) theta,
      theta^T P_T theta = 1, dt/dsigma = T e^rho (the polar phase's coordinates, centred on
      x_hat = 0): state (t / T, rho, theta);
  (c) the rotating polar frame: rho = rho0 - s + eta, theta = e^{s M_T} phi,
      t = t0 + T e^rho0 (1 - e^-s) + T zeta (rotating_frame.hpp, anchored at the jump): state
      (zeta, eta, phi), zero on the nominal flow, so CVODE sees only what p adds.
(b) and (c) at absolute tolerance tau on every component (rho, theta, phi are O(1); relative
accuracy tau of x_hat, as the engine's relative tau in the fast regime). The law is evaluated in
closed form on the polar state (u = K0 x + c K_T theta, eq. PT_hom_control_robust for r < 1), in
(a) by tools/disturbed_reference.py's Law. Error: |x - x_truth| / ||x0|| (Euclidean) at the
steps' ends, the truth DOP853 at rtol 1e-13 in t from the same x(t_k), x_hat* by Newton from the
engine's state at the end of the held value. Output per formulation and tau: steps, rhs per held
value, worst error, and where the steps go (decades of r).
Usage: tools/fast_frame_prototype.py RUN.h5 [--count 5] [--taus 1e-6,1e-7]
"""
import argparse
import math
import os
import sys
import warnings

import numpy as np
from scipy.integrate import ode, solve_ivp

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
from fast_regime_reference import held_values, read_held_run  # noqa: E402


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("run_file")
    ap.add_argument("--from", dest="t_from", type=float, default=1.0)
    ap.add_argument("--count", type=int, default=5)
    ap.add_argument("--taus", default="1e-5,1e-6,1e-7,1e-8")
    ap.add_argument("--arrive", type=float, default=1e-3)
    ap.add_argument("--order", type=int, default=8)
    ap.add_argument("--forms", default="phys,polar,rotating")
    ap.add_argument("--method", default="adams", help="VODE adams or bdf")
    ap.add_argument("--polar-rtol", type=float, default=1e-14,
                    help="relative tolerance of solve_ivp in the polar forms (their atol is tau)")
    args = ap.parse_args()
    scenario, d, A, B, t, x, xm, period, horizon, kind, law, x0, n0 = read_held_run(args.run_file)
    T = float(scenario["T"])
    c = law.c
    K0, KT, P = law.K0, law.KT, law.P
    G = law.V @ np.diag(law.lam) @ law.Vinv
    lam = law.lam
    MT = T * (A + B @ K0 + B @ KT) + G  # A0 + B K0 part: A + B K0 is A0 (degree -1), eq. hom_A0
    values = held_values(t, x, xm, period, args.t_from, horizon, args.count)
    nfev = [0]

    def dil(s, z):
        return law.V @ (np.exp(s * lam) * (law.Vinv @ z))

    def field(p):
        def f(_, xh):
            nfev[0] += 1
            return A @ xh + B @ law.control(xh)[0] + p
        return f

    def polar_rate(rho, th, p):
        """(drho, dtheta, dt) per unit sigma of the centred loop at x_hat = c d(rho) theta."""
        xh = c * dil(rho, th)
        u = K0 @ xh + c * (KT @ th)
        v = T * math.exp(rho) * dil(-rho, A @ xh + B @ u + p) / c
        drho = float(th @ P @ v) / float(th @ P @ (G @ th))
        return drho, v - G @ th * drho, T * math.exp(rho)

    def to_polar(xh):
        rho = law.log_norm(xh / c)
        return rho, dil(-rho, xh / c)

    # One eigendecomposition of M_T for e^{s M_T} (rotating_frame.hpp uses HomogeneousFlow's).
    mu, V = np.linalg.eig(MT)
    Vi = np.linalg.inv(V)

    def rot(s, z):
        return (V @ (np.exp(s * mu) * (Vi @ z))).real

    def run_form(form, tau, a, b, xh0, x_star, p):
        scale = np.linalg.norm(x_star)
        nfev[0] = 0
        if form == "phys":
            f = field(p)
            def rhs(tt, y):
                return f(tt, y)
            y0 = xh0.copy(); s0 = a
            atol = 0.1 * tau * np.linalg.norm(xh0)
            def x_of(s, y): return s, y
            rtol = tau
        elif form == "polar":
            rho0, th0 = to_polar(xh0)
            def rhs(_, y):
                nfev[0] += 1
                dr, dth, dt = polar_rate(y[1], y[2:], p)
                return np.concatenate(([dt / T], [dr], dth))
            y0 = np.concatenate(([a / T, rho0], th0)); s0 = 0.0
            atol = np.full(len(y0), tau); atol[0] = tau * math.exp(rho0)
            def x_of(s, y): return y[0] * T, c * dil(y[1], y[2:])
            rtol = 0.0
        elif form == "rotating_t":  # the rotating frame with t as the independent variable
            rho0, th0 = to_polar(xh0)
            def rhs(tt, z):
                nfev[0] += 1
                sv = z[0]
                rho = rho0 - sv + z[1]
                th = rot(sv, z[2:])
                dr, dth, dt = polar_rate(rho, th, p)
                dphi = rot(-sv, dth - MT @ th)
                return np.concatenate(([1.0], [dr + 1.0], dphi)) / dt
            y0 = np.concatenate(([0.0, 0.0], th0)); s0 = a
            atol = np.full(len(y0), tau)
            def x_of(tt, z): return tt, c * dil(rho0 - z[0] + z[1], rot(z[0], z[2:]))
            rtol = 0.0
        else:
            rho0, th0 = to_polar(xh0)
            def rhs(s, z):
                nfev[0] += 1
                rho = rho0 - s + z[1]
                th = rot(s, z[2:])
                dr, dth, dt = polar_rate(rho, th, p)
                dphi = rot(-s, dth - MT @ th)
                return np.concatenate(([math.exp(rho0 - s) * (math.exp(z[1]) - 1.0)], [dr + 1.0], dphi))
            y0 = np.concatenate(([0.0, 0.0], th0)); s0 = 0.0
            atol = np.full(len(y0), tau); atol[0] = tau * math.exp(rho0)
            def x_of(s, z):
                return (a + T * (math.exp(rho0) * (1 - math.exp(-s)) + z[0]),
                        c * dil(rho0 - s + z[1], rot(s, z[2:])))
            rtol = 0.0
        if args.method not in ("adams", "bdf"):  # a scipy one-step method (solve_ivp)
            def arrived(s, y):
                return np.linalg.norm(x_of(s, y)[1] - x_star) - args.arrive * scale
            arrived.terminal = True
            arrived.direction = -1
            sol = solve_ivp(rhs, (s0, b if form in ("phys", "rotating_t") else 1e3), y0, method=args.method,
                            rtol=max(rtol, 1e-14) if form == "phys" else args.polar_rtol, atol=atol,
                            events=arrived, dense_output=True)
            grid = np.unique(np.concatenate([np.linspace(u, v, 9) for u, v in zip(sol.t[:-1], sol.t[1:])]))
            out = [x_of(g, sol.sol(g)) for g in grid]
            return len(sol.t) - 1, nfev[0], [(tt, xx.copy()) for tt, xx in out]
        r = ode(rhs).set_integrator("vode", method=args.method, rtol=rtol, atol=atol,
                                    order=args.order)
        r.set_initial_value(y0, s0)
        steps = 0
        out = []
        warnings.filterwarnings("ignore")  # VODE's step-mode notes
        while True:
            r.integrate(b if form in ("phys", "rotating_t") else 1e9, step=True)
            steps += 1
            if not r.successful() and r.get_return_code() not in (1, 2, -1):
                raise RuntimeError("vode failed %d" % r.get_return_code())
            tt, xh = x_of(r.t, r.y)
            out.append((tt, xh.copy()))
            if np.linalg.norm(xh - x_star) <= args.arrive * scale or tt >= b or steps > 20000:
                break
        return steps, nfev[0], out

    def newton(xh, p):
        f = field(p)
        for _ in range(30):
            F = f(0, xh)
            J = np.zeros((len(xh), len(xh)))
            for j in range(len(xh)):
                h = 1e-7 * max(abs(xh[j]), 1e-300)
                e = np.zeros(len(xh)); e[j] = h
                J[:, j] = (f(0, xh + e) - f(0, xh - e)) / (2 * h)
            dx = np.linalg.solve(J, -F)
            xh = xh + dx
            if np.all(np.abs(dx) <= 1e-14 * np.abs(xh)):
                break
        return xh

    forms = args.forms.split(",")
    taus = [float(v) for v in args.taus.split(",")]
    acc = {(fm, tau): [0, 0, 0.0] for fm in forms for tau in taus}
    for a, b, xk, q1, inside in values:
        p = -A @ q1
        xh0 = xk + q1
        x_star = newton(xm[inside[-1]].copy(), p)
        scale = np.linalg.norm(x_star)

        def near(_, xh):
            return np.linalg.norm(xh - x_star) - 0.1 * args.arrive * scale
        near.terminal = True
        near.direction = -1
        truth = solve_ivp(field(p), (a, b), xh0, method="DOP853", rtol=1e-13,
                          atol=1e-6 * 1e-13 * np.linalg.norm(xh0), events=near, dense_output=True)
        r0 = math.exp(law.log_norm(xh0 / c))
        rs = math.exp(law.log_norm(x_star / c))
        print("held value at t = %.4f: r0 = %.2e, r* = %.2e, transient %.2e T (truth %d steps)"
              % (a, r0, rs, truth.t[-1] - a, len(truth.t) - 1))
        for fm in forms:
            for tau in taus:
                steps, ev, out = run_form(fm, tau, a, b, xh0, x_star, p)
                ts = np.array([o[0] for o in out])
                xs = np.array([o[1] for o in out])
                ok = ts <= truth.t[-1]
                err = np.linalg.norm(xs[ok] - truth.sol(ts[ok]).T, axis=1).max() / n0 if ok.any() else 0
                # where the steps go: r at each step's end
                logr = np.array([law.log_norm(xx / c) for xx in xs]) / math.log(10)
                hist = np.histogram(logr, bins=[-12, -7, -6, -5, -4, -3, 0])[0]
                logd = np.log10(np.linalg.norm(xs - x_star, axis=1) / scale)
                dhist = np.histogram(logd, bins=[-9, -3, -2, -1, 0, 1, 9])[0]
                print("  %-8s tau %.0e: %5d steps %6d rhs, err %.2e ||x0||, steps by log10 r "
                      "[<-7,-7..-6,-6..-5,-5..-4,-4..-3,>-3]: %s, by log10 d [<-3,-3..-2,-2..-1,"
                      "-1..0,0..1,>1]: %s" % (fm, tau, steps, ev, err, hist, dhist))
                acc[(fm, tau)][0] += steps
                acc[(fm, tau)][1] += ev
                acc[(fm, tau)][2] = max(acc[(fm, tau)][2], err)
        sys.stdout.flush()
    m = len(values)
    print("per held value (%d held values, to within %g of x_hat*):" % (m, args.arrive))
    for (fm, tau), (s, e, err) in acc.items():
        print("  %-8s tau %.0e: %.1f steps, %.1f rhs, worst error %.2e ||x0||" % (fm, tau, s / m, e / m, err))


if __name__ == "__main__":
    main()
