#!/usr/bin/python3
"""Independent reference of a continuous run under a matched disturbance (issue 17 item 1).

A second method for the runs ptsim integrates in homogeneous polar coordinates and regularised
time (engine/simulation/simulator.hpp): scipy's DOP853 in physical time t on the plant's own
coordinates,

    x' = A x + B (u(x) + gamma(t)),    gamma(t) = a sin(omega t + phi) (matched),

with the law u_pt / u_ct / u_fxt of the paper (eqs. PT_hom_control, PT_hom_control_robust,
FxT_hom_control) evaluated here, not by the engine: c = ||x0|| = sqrt(x0^T P_T x0) (fxt:
max{||x0||, 1}), r = ||x/c||_d the root of
    (x/c)^T d(-ln r)^T P_T d(-ln r) (x/c) = 1
(safeguarded Newton on ln of the left side, strictly decreasing in ln r: eq. mon_d_P), d(s) =
e^{s G_d} from G_d's eigenvectors, and u = K0 x + c K_T d(-ln r) x/c for r < 1 (ct, fxt: u_lin =
(K0 + K_T) x for r >= 1). The gains (A, B, K0, K_T, P_T, G_d, T) are read from a run file's
/design (they define the law; the engine's integration is not used).

Output (JSON, to stdout or --out): the times t where r = ||x/||x0|| ||_d (the engine's r) crosses
1e-3, 1e-6, 1e-9 (located by
scipy's event root finding on ln r - ln eps) and 1e-12 (the arrival threshold), the settling time
t_s = t(r = 1e-12) + 1 / |d ln r / dt| there (the engine's extrapolation, simulator.hpp), max_i |u_i|
over [0, t(r = 1e-12)] (32 points per step, the largest refined on the dense output), and x at
the sample times of the run file (runs/0/t, up to the last one before t_s). The reference's own
error: run it at two tolerances (--rtol) and compare.

Needs scipy (Debian: apt-get install python3-scipy), which tools/setup does not install: the test
that uses this reference (tests/simulation/disturbed_reference_test.cpp) carries its output.
Usage: tools/disturbed_reference.py RUN.h5 [--rtol 1e-13] [--out ref.json]
"""
import argparse
import json
import math
import sys

import h5py
import numpy as np
import yaml
from scipy.integrate import solve_ivp


class Law:
    def __init__(self, design, x0, kind):
        self.K0 = np.asarray(design["K0"][()], dtype=float)
        self.KT = np.asarray(design["KT"][()], dtype=float)
        self.P = np.asarray(design["PT"][()], dtype=float)
        Gd = np.asarray(design["Gd"][()], dtype=float)
        if "xi" in design:
            # The design's own eigenbasis of G_d (x = Phi xi, G_d = Phi diag(lambda) Phi^-1):
            # with m > 1 inputs G_d's eigenvalues repeat and np.linalg.eig's basis can be singular.
            self.lam = np.asarray(design["xi/lambda"][()], dtype=float).ravel()
            self.V = np.asarray(design["xi/Phi"][()], dtype=float)
            self.Vinv = np.asarray(design["xi/Phi_inv"][()], dtype=float)
        else:
            lam, V = np.linalg.eig(Gd)
            assert np.all(np.abs(lam.imag) < 1e-12), "G_d with a complex spectrum"
            self.lam = lam.real
            self.V = V.real
            self.Vinv = np.linalg.inv(self.V)
        # P in G_d's eigen-coordinates: z = V zeta, d(-s) z = V diag(e^{-lam s}) zeta.
        self.Pz = self.V.T @ self.P @ self.V
        self.kind = kind
        # c = ||x0|| (pt, ct; eq. PT_hom_control_robust), max{||x0||, 1} (fxt; eq. FxT_hom_control)
        self.c = math.sqrt(float(x0 @ self.P @ x0))
        if kind == "fxt":
            self.c = max(self.c, 1.0)
        self.log_r = 0.0  # warm start

    def log_norm(self, z):
        """s = ln ||z||_d: Q(s) = zeta^T E(s) Pz E(s) zeta = 1, E(s) = diag(e^{-lam s})."""
        zeta = self.Vinv @ z
        if not np.any(zeta):
            return -math.inf
        lam, Pz = self.lam, self.Pz

        def lnq(s):
            v = np.exp(-lam * s) * zeta
            q = float(v @ Pz @ v)
            # dQ/ds = -v^T (Lam Pz + Pz Lam) v
            dq = -float(v @ (lam[:, None] * Pz + Pz * lam[None, :]) @ v)
            return math.log(q), dq / q

        s = self.log_r if math.isfinite(self.log_r) else 0.0
        lo, hi = -math.inf, math.inf  # ln Q(lo) > 0 > ln Q(hi)
        for _ in range(200):
            f, df = lnq(s)
            if f > 0:
                lo = s
            else:
                hi = s
            if abs(f) < 1e-15:
                break
            step = -f / df
            s_new = s + step
            if not (lo < s_new < hi):  # safeguard: bisection, or expansion of the bracket
                if math.isfinite(lo) and math.isfinite(hi):
                    s_new = 0.5 * (lo + hi)
                elif math.isfinite(lo):
                    s_new = lo + max(1.0, abs(step))
                else:
                    s_new = hi - max(1.0, abs(step))
            if abs(s_new - s) <= 1e-16 * max(1.0, abs(s)):
                s = s_new
                break
            s = s_new
        self.log_r = s
        return s

    def dilate(self, s, z):
        return self.V @ (np.exp(s * self.lam) * (self.Vinv @ z))

    def control(self, x):
        c = self.c
        z = x / c
        s = self.log_norm(z)
        if self.kind != "pt" and s >= 0.0:
            return (self.K0 + self.KT) @ x, s
        if not math.isfinite(s):
            return np.zeros(self.K0.shape[0]), s
        return self.K0 @ x + c * (self.KT @ self.dilate(-s, z)), s

    def log_rate(self, x, dx, scale):
        """d ln ||x / scale||_d / dt at x with x' = dx (implicit differentiation of Q(s, z) = 1)."""
        z = x / scale
        s = self.log_norm(z)
        v = self.dilate(-s, z)
        dv = self.dilate(-s, dx / scale)
        G = self.V @ np.diag(self.lam) @ self.Vinv
        return float(v @ self.P @ dv) / float(v @ self.P @ (G @ v))


def read_run(path):
    """The scenario, /design, A, B, the group runs/0 and its x0 of a run file of `ptsim run`."""
    f = h5py.File(path, "r")
    scenario = yaml.safe_load(f["scenario"].attrs["yaml"])
    d = f["design"]
    run = f["runs/0"]
    return (scenario, d, np.asarray(d["A"][()], dtype=float), np.asarray(d["B"][()], dtype=float),
            run, np.asarray(run.attrs["x0"], dtype=float))


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("run_file")
    ap.add_argument("--rtol", type=float, default=1e-13)
    ap.add_argument("--method", default="DOP853")
    ap.add_argument("--out")
    args = ap.parse_args()
    scenario, d, A, B, run, x0 = read_run(args.run_file)
    kind = scenario["controller"]["kind"]
    dist = scenario.get("disturbance", {})
    assert dist.get("kind") == "sinusoid" and dist.get("matched"), "a matched sinusoid only"
    amp = np.atleast_1d(np.asarray(dist["amplitude"], dtype=float))
    amp = amp if amp.size == B.shape[1] else np.full(B.shape[1], float(amp[0]))
    omega, phi = float(dist["frequency"]), float(dist.get("phase", 0.0))
    law = Law(d, x0, kind)
    nfev = [0]

    def rhs(t, x):
        nfev[0] += 1
        u, _ = law.control(x)
        return A @ x + B @ (u + amp * math.sin(omega * t + phi))

    # The engine's r is ||x / ||x0|| ||_d (RunResult::r), whatever the law's c.
    n0 = math.sqrt(float(x0 @ law.P @ x0))
    levels = [1e-3, 1e-6, 1e-9, 1e-12]
    events = []
    for k, eps in enumerate(levels):
        def ev(t, x, eps=eps):
            return law.log_norm(x / n0) - math.log(eps)
        ev.direction = -1
        ev.terminal = k == len(levels) - 1
        events.append(ev)
    horizon = float(scenario.get("horizon", 2.0))
    sol = solve_ivp(rhs, (0.0, horizon), x0, method=args.method, rtol=args.rtol,
                    atol=1e-60, first_step=1e-4, events=events, dense_output=True)
    # The last downward crossing of each level: the engine's epsilon settling time (r stays below
    # eps from then on; it may cross a level more than once before).
    crossings = [float(te[-1]) if len(te) else None for te in sol.t_events]
    if crossings[-1] is None:
        print("no arrival at r = 1e-12 before the horizon", file=sys.stderr)
        sys.exit(1)
    t_a = crossings[-1]
    x_a = sol.y_events[-1][0]
    rate = law.log_rate(x_a, rhs(t_a, x_a), n0)
    t_s = t_a + 1.0 / -rate
    # max_i |u_i| over [0, t_a]: 32 points per step of the reference, the largest refined on the
    # dense output (bounded scalar search over the neighbouring points).
    from scipy.optimize import minimize_scalar

    def size(t):
        return float(np.max(np.abs(law.control(sol.sol(t))[0])))

    grid = np.unique(np.concatenate([np.linspace(a, b, 33) for a, b in zip(sol.t[:-1], sol.t[1:])]))
    grid = grid[grid <= t_a]
    values = np.array([size(t) for t in grid])
    k = int(np.argmax(values))
    lo, hi = grid[max(k - 1, 0)], grid[min(k + 1, len(grid) - 1)]
    best = minimize_scalar(lambda t: -size(t), bounds=(lo, hi), method="bounded",
                           options={"xatol": 1e-14 * max(1.0, hi)})
    max_abs_u = max(values[k], -best.fun)
    times = np.asarray(run["t"][()], dtype=float)
    keep = times[times < t_a]
    xs = sol.sol(keep).T if len(keep) else np.zeros((0, len(x0)))
    out = {"rtol": args.rtol, "method": args.method, "steps": int(len(sol.t) - 1), "nfev": nfev[0],
           "epsilons": levels[:-1], "epsilon_times": crossings[:-1], "arrival_time": t_a,
           "settling_time": t_s, "max_abs_u": max_abs_u, "sample_t": keep.tolist(), "sample_x": xs.tolist()}
    text = json.dumps(out)
    if args.out:
        with open(args.out, "w") as fh:
            fh.write(text)
    else:
        print(text)


if __name__ == "__main__":
    main()
