#!/usr/bin/python3
"""Independent reference of a continuous run under an unmatched sinusoidal or held disturbance.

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

A held (random, uniform) unmatched q2 (q2(t) = xi_k on [k h, (k+1) h)) is rebuilt from the run's
seed by the engine's generator written out here (the run file does not store q2): the
disturbance's seed is mix_seed(run seed, 2) (engine/simulation/seeds.hpp), xi_k's components are
drawn column by column from std::mt19937_64 (MT19937_64 below, checked against the C++
standard's 10000th value) and mapped to [-a, a] as libstdc++'s uniform_real_distribution does
(generate_canonical: double(g()) / 2^64, then a + ret (b - a)). The integration then stops at
every jump t = k h (the engine's jump times are these products exactly, plant/signal.cpp) and
restarts from the state reached; no window is skipped (a held q2 has no zeros to cross).

Output (JSON, to stdout or --out): x at the run file's sample times (runs/0/t; null inside a
skipped window), the zeros of q2 skipped, and the reference's steps. Its own error: run
it at two tolerances and two --delta and compare.
Usage: tools/unmatched_reference.py RUN.h5 [--rtol 1e-11] [--atol 1e-15] [--delta 1e-6] (--delta: sinusoids only)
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

M64 = (1 << 64) - 1


def mix_seed(a, b):
    """simulation::mix_seed (seeds.hpp): the SplitMix64 finaliser of a + golden (b + 1)."""
    z = (a + 0x9E3779B97F4A7C15 * (b + 1)) & M64
    z = ((z ^ (z >> 30)) * 0xBF58476D1CE4E5B9) & M64
    z = ((z ^ (z >> 27)) * 0x94D049BB133111EB) & M64
    return z ^ (z >> 31)


class MT19937_64:
    """std::mt19937_64 (the parameters of the C++ standard, [rand.predef])."""

    def __init__(self, seed):
        self.mt = [seed & M64] + [0] * 311
        for i in range(1, 312):
            p = self.mt[i - 1]
            self.mt[i] = (6364136223846793005 * (p ^ (p >> 62)) + i) & M64
        self.i = 312

    def __call__(self):
        if self.i >= 312:
            mt = self.mt
            for k in range(312):
                y = (mt[k] & 0xFFFFFFFF80000000) | (mt[(k + 1) % 312] & 0x7FFFFFFF)
                v = mt[(k + 156) % 312] ^ (y >> 1)
                mt[k] = v ^ 0xB5026F5AA96619E9 if y & 1 else v
            self.i = 0
        y = self.mt[self.i]
        self.i += 1
        y ^= (y >> 29) & 0x5555555555555555
        y ^= (y << 17) & 0x71D67FFFEDA60000
        y ^= (y << 37) & 0xFFF7EEE000000000
        return (y ^ (y >> 43)) & M64


def held_values(run_seed, amplitude, count):
    """The first `count` held values xi_k (rows) of a uniform random signal of run `run_seed`'s
    disturbance stream (plant::Signal::prepare with libstdc++'s uniform_real_distribution)."""
    g = MT19937_64(mix_seed(run_seed, 2))
    out = np.empty((count, amplitude.size))
    for k in range(count):
        for i, a in enumerate(amplitude):
            ret = float(g()) / 18446744073709551616.0
            if ret >= 1.0:
                ret = math.nextafter(1.0, 0.0)
            out[k, i] = ret * (a - -a) + -a
    return out


def solve_segment(rhs, a, b, x, args, atol, first_step):
    """One stretch [a, b] of the reference (dense output), exiting with a message on failure."""
    sol = solve_ivp(rhs, (a, b), x, method=args.method, rtol=args.rtol, atol=atol,
                    first_step=first_step, dense_output=True)
    if sol.status != 0:
        print(f"reference failed at t = {sol.t[-1]!r}: {sol.message}", file=sys.stderr)
        sys.exit(1)
    return sol


def held_reference(args, scenario, A, B, run, x0, law, n0):
    """x at the run's samples under the held q2, integrated from jump to jump."""
    dist = scenario["disturbance"]
    assert dist.get("distribution", "uniform") == "uniform", "a uniform held q2 only"
    T = float(scenario.get("T", 1.0))
    h = float(dist.get("period", T / 100))
    horizon = float(scenario.get("horizon", 2.0 * T))
    a = np.atleast_1d(np.asarray(dist["amplitude"], dtype=float))
    a = a if a.size == A.shape[0] else np.full(A.shape[0], float(a[0]))
    count = int(math.floor(horizon / h)) + 2
    xi = held_values(int(run.attrs["seed"]), a, count)
    nfev = [0]
    q = xi[0]

    def rhs(t, x):
        nfev[0] += 1
        u, _ = law.control(x)
        return A @ x + B @ u + q

    pieces, steps, x, k = [], 0, x0, 0
    while k * h < horizon:
        t0, t1 = k * h, min((k + 1) * h, horizon)
        q = xi[k]
        sol = solve_segment(rhs, t0, t1, x, args, args.atol * n0, min(1e-6 * T, t1 - t0))
        pieces.append((t0, t1, sol.sol))
        steps += len(sol.t) - 1
        x = sol.y[:, -1]
        k += 1
    times = np.asarray(run["t"][()], dtype=float)
    samples = []
    for t in times:
        # A sample at a jump belongs to the new held value's piece (value() there returns it);
        # both pieces agree there (x is continuous).
        piece = [p for p in pieces if p[0] <= t <= p[1]]
        samples.append(piece[-1][2](t).tolist())
    return {"rtol": args.rtol, "atol": args.atol, "method": args.method, "steps": int(steps),
            "nfev": nfev[0], "x0_norm": n0, "held_values": int(k), "first_held": xi[0].tolist(),
            "sample_t": times.tolist(), "sample_x": samples}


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
    assert dist.get("kind") in ("sinusoid", "random") and not dist.get("matched", True), \
        "an unmatched sinusoid or held random q2 only"
    if dist["kind"] == "random":
        law = Law(d, x0, kind)
        n0 = math.sqrt(float(x0 @ law.P @ x0))
        emit(held_reference(args, scenario, A, B, run, x0, law, n0), args.out)
        return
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
        sol = solve_segment(rhs, a, end, x, args, args.atol * n0, 1e-6)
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
    emit(out, args.out)


def emit(out, path):
    text = json.dumps(out)
    if path:
        with open(path, "w") as fh:
            fh.write(text)
    else:
        print(text)


if __name__ == "__main__":
    main()
