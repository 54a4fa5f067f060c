#!/usr/bin/python3
"""Independent reference of a continuous run under an unmatched sinusoidal disturbance.

A second method for the runs ptsim integrates in homogeneous polar coordinates and regularised
time (engine/simulation/simulator.cpp, "Unmatched disturbances near the origin"): scipy's Radau
(or LSODA) in physical time t on the plant's own coordinates,

    x' = A x + B u(x) + q2(t),    q2(t) = g sin(omega t + phi) in R^n (unmatched),

with the law u_pt / u_ct / u_fxt evaluated by tools/disturbed_reference.py's Law (the homogeneous
norm by its own Newton solve; no polar coordinates, no regularised time, no code of the engine),
on the gains of the run file's /design. Near a zero of q2 the state passes within ~T ||q2|| of
x = 0, where the law is discontinuous and the loop's time scale ~r T collapses: a stiff solver
cannot step through there (t + h = t), so the reference skips a window of +-delta about each
zero (below); the loop's contraction towards its rest point (time scale ~r T) forgets the skip.
The reference is valid away from q2's zeros.

Output (JSON, to stdout or --out): x at the run file's sample times (runs/0/t; null inside a
skipped window), the zeros of q2 skipped, and the reference's steps. Its own error: run
it at two tolerances and two --delta and compare.
Usage: tools/unmatched_reference.py RUN.h5 [--rtol 1e-11] [--atol 1e-15] [--delta 1e-6]
       [--method Radau]
"""
import argparse
import json
import math
import os
import sys

import numpy as np
from scipy.integrate import solve_ivp

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
from disturbed_reference import Law, read_run  # noqa: E402


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("run_file")
    ap.add_argument("--rtol", type=float, default=1e-11)
    ap.add_argument("--atol", type=float, default=1e-15, help="relative to ||x0|| (P_T norm)")
    ap.add_argument("--method", default="Radau")
    ap.add_argument("--delta", type=float, default=1e-6,
                    help="half-width of the window skipped at each zero of q2")
    ap.add_argument("--near", type=float, default=1e-4,
                    help="a zero is skipped where ||x|| <= near ||x0|| at its window's start")
    ap.add_argument("--out")
    args = ap.parse_args()
    scenario, d, A, B, run, x0 = read_run(args.run_file)
    kind = scenario["controller"]["kind"]
    dist = scenario.get("disturbance", {})
    assert dist.get("kind") == "sinusoid" and not dist.get("matched", True), \
        "an unmatched sinusoid only"
    g = np.atleast_1d(np.asarray(dist["amplitude"], dtype=float))
    g = g if g.size == A.shape[0] else np.full(A.shape[0], float(g[0]))
    omega, phi = float(dist["frequency"]), float(dist.get("phase", 0.0))
    law = Law(d, x0, kind)
    nfev = [0]

    def rhs(t, x):
        nfev[0] += 1
        u, _ = law.control(x)
        return A @ x + B @ u + g * math.sin(omega * t + phi)

    n0 = math.sqrt(float(x0 @ law.P @ x0))
    horizon = float(scenario.get("horizon", 2.0))
    zeros = [(k * math.pi - phi) / omega for k in range(-1, int(omega * horizon / math.pi) + 2)]
    zeros = [z for z in zeros if 0 < z < horizon]
    # Segments between the zeros of q2 met near x = 0, each skipping (z - delta, z + delta): the state
    # is within ~T ||g|| omega delta of x = 0 on both sides and the next segment starts from where
    # the last one ended; their difference (<= 2 T ||g|| omega delta) is forgotten within the
    # loop's time scale at that size (~||x|| T / ||x0||), far shorter than the distance of the
    # nearest sample (check: two values of --delta give the same samples).
    pieces, steps, skipped, x, a = [], 0, [], x0, 0.0
    for b in zeros + [horizon]:
        end = b - args.delta if b < horizon else b
        sol = solve_ivp(rhs, (a, end), x, method=args.method, rtol=args.rtol,
                        atol=args.atol * n0, first_step=1e-6, dense_output=True)
        if sol.status != 0:
            print(f"reference failed at t = {sol.t[-1]!r}: {sol.message}", file=sys.stderr)
            sys.exit(1)
        pieces.append((a, end, sol.sol))
        steps += len(sol.t) - 1
        x = sol.y[:, -1]
        # Only a zero the state meets near x = 0 is skipped; elsewhere the law is smooth there.
        near = b < horizon and math.sqrt(float(x @ law.P @ x)) <= args.near * n0
        if near:
            skipped.append(b)
        a = b + args.delta if near else end
    times = np.asarray(run["t"][()], dtype=float)
    samples = []
    for t in times:
        piece = [p for p in pieces if p[0] <= t <= p[1]]
        samples.append(piece[0][2](t).tolist() if piece else None)
    out = {"rtol": args.rtol, "atol": args.atol, "method": args.method, "delta": args.delta,
           "steps": int(steps), "nfev": nfev[0], "x0_norm": n0, "q2_zeros": skipped,
           "sample_t": times.tolist(), "sample_x": samples}
    text = json.dumps(out)
    if args.out:
        with open(args.out, "w") as fh:
            fh.write(text)
    else:
        print(text)


if __name__ == "__main__":
    main()
