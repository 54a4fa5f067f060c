#!/usr/bin/python3
"""Broad audit of the engine: the plant library x laws x conditions x prescribed times.

Every scenario is a plant of scenarios/ (plant_*.yaml and the paper's oscillator) with its
shipped initial state, one law (pt, ct, fxt, lin, tv), one condition and one T:

    nominal     no disturbance, no noise
    delay       input delay tau = T/4 with the continuous predictor (nominal otherwise)
    noise       measurement noise uniform 1e-3 ||x0||, held T/10, T/100, T/1000 and T/10^4
                (issue 12 names holds 1e-4 ... 1e-1 T; --noise for other sizes); holds
                shorter than T/100 at T = 1 only (--short-holds-at; at T = 100 a hold of
                T/10^4 costs up to ~1e6 steps and ~100 s a run)
    matched     q2 = B gamma, gamma = 0.1 ||x0|| / T sin(5 t / T) per input
    unmatched   q2 = 1e-2 ||x0|| / T sin(5 t / T) on every state component

(the sizes scale with ||x0|| and T so that a condition is the same problem at every T), run by
`ptsim run` with the error estimate off, horizon 2 T + tau. Checked: the process exits 0, or 2
with a message naming the field (a refused design); no crash (signal), no hang (--timeout);
status not solver_failure / event_limit (the step limit is a solver_failure); x, u finite at
every sample; noisy runs take at most 2,000 + 20 x (held values in the horizon) steps (issue 12
item 2's budget); nominal and delay runs of pt, ct, fxt settle at T (T + tau) within 1e-10 T (fxt:
at T min(1, ||x0||_d) with the law's c = max(||x0||, 1), the fixed-time bound; x0 is the
predictor's initial state e^{A tau} x0 under a delay; the norm from tools/disturbed_reference.py).
Prints one line per failure with the command that reproduces it, and a summary; --json writes
every run's record.

--random-plants N --seed S adds N generated plants (users' own plants, not shipped) to the same
loop, named rand<i>_<class>, class cycling through RANDOM_CLASSES: integrator chains n = 4..8,
MIMO (n = 3..8, m = 2..3), open-loop unstable (real / complex unstable eigenvalues), stiff
(eigenvalue spread 1e3..1e5), a companion pair in random coordinates (similarity cond 10..1e3),
badly scaled states (x = D x~, D log-uniform over 1e-3..1e3), n = 2..8, x0 random of norm 1. A
drawn pair is rejected (and drawn again, the rejection recorded) where its controllability matrix
for A / max(1, rho(A)), columns normalised, has sigma_min / sigma_max < KALMAN_MIN = 1e-10 or its
PBH distance min_lambda sigma_min([A - lambda I, B]) / ||[A B]|| < PBH_MIN = 1e-8. Each generated
plant is first designed by `ptsim design --A --B --T` at every T of the grid: a certified design
must be accepted by `ptsim run` (else a failure), a refused one must name the field and reason
(then only its pt nominal run runs, to check that `ptsim run` refuses it too). --plants rand
selects the generated plants; every record of a generated plant carries its generating
parameters (class, n, m, seed, index, spectrum, scalings, A, B, x0), and --json writes
{"runs": [...], "seed": S, "rejected": [...]} (a plain list of runs without --random-plants).
Usage: tools/plant_audit.py [--ptsim build/ptsim] [--jobs 2] [--timeout 300] [--out DIR]
       [--plants a,b] [--laws ct,fxt] [--conditions nominal,noise] [--T 0.01,1,100]
       [--noise 1e-6:1e-4,1e-1:1e-1]   (noise amplitude / ||x0|| : hold period / T pairs)
       [--short-holds-at 1 | all]      (the T at which holds < T/100 run)
       [--x0-scale 1e-6] [--tau 1]     (factor on the shipped x0s; delay tau / T, default 1/4)
       [--random-plants N --seed S]    (generated plants; --plants rand for just them)
"""
import argparse
import concurrent.futures
import itertools
import json
import math
import os
import subprocess
import sys
import tempfile
import threading
import time

import h5py
import numpy as np
import yaml
from scipy.linalg import expm

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
from disturbed_reference import Law  # noqa: E402

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
LAWS = ["pt", "ct", "fxt", "lin", "tv"]
CONDITIONS = ["nominal", "delay", "noise", "matched", "unmatched"]
TIMES = [1e-2, 1.0, 100.0]
NOISE_HOLDS = [1e-1, 1e-2, 1e-3, 1e-4]  # relative to T, at amplitude 1e-3 ||x0||
SHORT_HOLD = 1e-2  # holds below this (relative to T) run only at --short-holds-at
SETTLING_TOLERANCE = 1e-10  # relative to T


def plants():
    """name -> scenario dict of the plant library (the shipped file, sweep block dropped)."""
    out = {}
    files = sorted(f for f in os.listdir(os.path.join(ROOT, "scenarios")) if f.startswith("plant_"))
    for f in files + ["oscillator_nominal.yaml"]:
        with open(os.path.join(ROOT, "scenarios", f)) as fh:
            s = yaml.safe_load(fh)
        s.pop("sweep", None)
        out[f[:-5].replace("plant_", "")] = s
    return out


# --random-plants: users' own plants, generated (seeded) beside the library. Classes cycle with
# the plant's index; every generated pair is checked controllable before use.
RANDOM_CLASSES = ["chain", "mimo", "unstable_real", "unstable_complex", "stiff", "similar",
                  "scaled", "mimo_unstable", "stiff_mimo", "scaled_unstable"]
# Rejected: pairs whose controllability matrix, taken for A / rho (rho = max(1, spectral radius,
# so the powers stay bounded) with unit columns, has sigma_min / sigma_max below this; and pairs
# whose PBH distance min_lambda sigma_min([A - lambda I, B]) / ||[A B]|| is below KALMAN_MIN too.
KALMAN_MIN = 1e-10
PBH_MIN = 1e-8


def controllability(A, B):
    """(sigma_min / sigma_max of the normalised controllability matrix, PBH distance)."""
    n = A.shape[0]
    rho = max(1.0, float(np.max(np.abs(np.linalg.eigvals(A)))))
    As, cols, V = A / rho, [], B.copy()
    for _ in range(n):
        cols.append(V)
        V = As @ V
    K = np.hstack(cols)
    K = K / np.linalg.norm(K, axis=0)
    sv = np.linalg.svd(K, compute_uv=False)
    scale = np.linalg.norm(np.hstack([A, B]), 2)
    pbh = min(np.linalg.svd(np.hstack([A - lam * np.eye(n), B.astype(complex)]),
                            compute_uv=False)[-1] for lam in np.linalg.eigvals(A)) / scale
    return float(sv[n - 1] / sv[0]), float(pbh)


def real_block(eigs):
    """Real block-diagonal matrix with the given eigenvalues (complex ones as a +- b i blocks)."""
    n = sum(2 if isinstance(e, complex) else 1 for e in eigs)
    L, i = np.zeros((n, n)), 0
    for e in eigs:
        if isinstance(e, complex):
            L[i:i + 2, i:i + 2] = [[e.real, e.imag], [-e.imag, e.real]]
            i += 2
        else:
            L[i, i] = e
            i += 1
    return L


def random_similarity(rng, n, cond):
    """S = U diag(s) V^T with singular values log-spaced over [1, cond] (U, V random orthogonal)."""
    U, _ = np.linalg.qr(rng.standard_normal((n, n)))
    V, _ = np.linalg.qr(rng.standard_normal((n, n)))
    return U @ np.diag(np.logspace(0, math.log10(cond), n)) @ V.T


def draw_plant(kind, rng):
    """(A, B, parameters) of one plant of class kind."""
    par = {"class": kind}
    if kind == "chain":
        n = int(rng.choice([4, 5, 6, 7, 8]))
        A = np.diag(np.ones(n - 1), 1)
        B = np.zeros((n, 1))
        B[-1, 0] = 1.0
        par.update(n=n, m=1)
        return A, B, par
    if kind in ("mimo", "mimo_unstable", "stiff_mimo"):
        n, m = int(rng.integers(3, 9)), int(rng.integers(2, 4))
    else:
        n, m = int(rng.integers(2, 9)), 1
    par.update(n=n, m=m)
    if kind in ("stiff", "stiff_mimo"):
        spread = float(10 ** rng.uniform(3, 5))
        eigs = list(-np.logspace(0, math.log10(spread), n) * rng.uniform(0.5, 2.0))
        par["spread"] = spread
    elif kind in ("unstable_real", "mimo_unstable", "scaled_unstable"):
        eigs = list(rng.uniform(-3, 3, n))
        k = int(rng.integers(1, max(2, n // 2 + 1)))
        for j in range(k):
            eigs[j] = float(rng.uniform(0.2, 5.0))
        eigs = [float(e) for e in eigs]
        par["unstable"] = k
    elif kind == "unstable_complex":
        eigs, left = [], n
        while left >= 2 and (len(eigs) == 0 or rng.random() < 0.5):
            eigs.append(complex(rng.uniform(0.1, 2.0), rng.uniform(0.5, 10.0)))
            left -= 2
        eigs += [float(e) for e in rng.uniform(-3, 1, left)]
    else:  # mimo, similar, scaled: stable-ish Gaussian spectra
        eigs = None
    if kind == "similar":
        # A companion (controllable canonical) pair of random coefficients in random coordinates.
        c = rng.uniform(-2, 2, n)
        C = np.diag(np.ones(n - 1), 1)
        C[-1, :] = c
        e = np.zeros((n, 1))
        e[-1, 0] = 1.0
        cond = float(10 ** rng.uniform(1, 3))
        S = random_similarity(rng, n, cond)
        A, B = S @ C @ np.linalg.inv(S), S @ e
        par.update(coefficients=c.tolist(), similarity_cond=cond)
        return A, B, par
    if eigs is None:
        A = rng.standard_normal((n, n)) / math.sqrt(n)
    else:
        cond = float(10 ** rng.uniform(0, 2))
        S = random_similarity(rng, n, cond)
        A = S @ real_block(eigs) @ np.linalg.inv(S)
        par.update(eigenvalues=[[complex(e).real, complex(e).imag] for e in eigs],
                   similarity_cond=cond)
    B = rng.standard_normal((n, m))
    if kind in ("scaled", "scaled_unstable"):
        d = 10 ** rng.uniform(-3, 3, n)
        A, B = (d[:, None] * A) / d[None, :], d[:, None] * B
        par["state_scaling"] = d.tolist()
    return A, B, par


def random_plants(count, seed):
    """name -> scenario dict of count generated plants, and the rejection log."""
    out, rejected = {}, []
    for i in range(count):
        kind = RANDOM_CLASSES[i % len(RANDOM_CLASSES)]
        rng = np.random.default_rng([seed, i])
        for attempt in range(50):
            A, B, par = draw_plant(kind, rng)
            kalman, pbh = controllability(A, B)
            if kalman >= KALMAN_MIN and pbh >= PBH_MIN:
                break
            rejected.append({"index": i, "attempt": attempt, "class": kind, "n": par["n"],
                             "kalman": kalman, "pbh": pbh})
        else:
            raise RuntimeError(f"no controllable pair of class {kind} in 50 draws")
        x0 = rng.standard_normal(par["n"])
        x0 /= np.linalg.norm(x0)
        par.update(seed=seed, index=i, attempt=attempt, kalman=kalman, pbh=pbh)
        out[f"rand{i:02d}_{kind}"] = {
            "name": f"rand{i:02d}_{kind}", "generated": par,
            "plant": {"A": A.tolist(), "B": B.tolist()}, "T": 1.0,
            "controller": {"kind": "ct"}, "initial_states": [x0.tolist()], "horizon": 2.0,
            "output": {"sample_period": 1e-3}, "seed": 1}
    return out, rejected


def turn_rate(xi, T):
    """max |Im mu| over the eigenvalues mu of M_T = T (A0 + B K_T) + G_d in the coordinates xi
    (design/xi of a run file): the rate, in radians per unit of the regularised time sigma
    (dt/dsigma = T r), at which the nominal homogeneous flow turns theta (theta = e^{s M_T} theta0,
    rotating_frame.hpp). Under held noise a held value of pt / ct / fxt after T is a collapse of
    the measurement in that flow (centred_polar_integrator.hpp), which a step-by-step method
    resolves turn by turn (>= 2 steps per turn). Measured (ct, noise 1e-6 ||x0|| held 1e-2 T,
    T = 1; rate, steps per held value after T): rand08_stiff_mimo (seed 2) 46.3, 197 (144 of them
    in the ~3.1 units of sigma of the collapse before the rest point's frame, 23 turns);
    rand07_mimo_unstable 17.3, 86; rand11_mimo 16.0, 71; dc motor 7.4, 54; triple integrator 4.8,
    41; cart-pole 8.6, 13 (an indicator of the cost, not a predictor).
    """
    A0, B, KT = (np.asarray(xi[k][()], dtype=float) for k in ("A0", "B", "KT"))
    lam = np.asarray(xi["lambda"][()], dtype=float).ravel()
    return float(np.max(np.abs(np.linalg.eigvals(T * (A0 + B @ KT) + np.diag(lam)).imag)))


def matrix_arg(M):
    return "; ".join(" ".join(repr(float(v)) for v in row) for row in M)


def design_check(ptsim, name, base, T, timeout):
    """`ptsim design` on a generated plant: certified (exit 0), or refused with a message that
    names the field and the reason (exit 1 / 2)."""
    cmd = [ptsim, "design", "--A", matrix_arg(base["plant"]["A"]), "--B",
           matrix_arg(base["plant"]["B"]), "--T", repr(T), "--json"]
    rec = {"plant": name, "law": "design", "condition": "design", "T": T,
           "command": " ".join(f"'{c}'" if " " in c else c for c in cmd)}
    p = run_timed(cmd, timeout)
    if p is None:
        rec["failure"] = f"hang: no exit within {timeout} s"
        return rec
    rec.update(exit=p.returncode, stderr=p.stderr.strip()[-400:], cpu_seconds=p.cpu_seconds)
    if p.returncode < 0:
        rec["failure"] = f"crash: signal {-p.returncode}"
    elif p.returncode == 0:
        rec["status"] = "certified"
    else:
        rec["status"] = "refused"
        rec["refused"] = rec["stderr"]
        if p.returncode not in (1, 2) or ":" not in p.stderr:
            rec["failure"] = f"design exit {p.returncode} without a message naming the field"
    return rec


def scenario(base, law, condition, T, noise=(1e-3, 1e-2), x0_scale=1.0, tau_fraction=0.25):
    s = json.loads(json.dumps(base))
    s.pop("generated", None)
    s["name"] = "audit"
    s["T"] = T
    s["controller"] = {"kind": law}
    x0 = x0_scale * np.asarray(s["initial_states"][0], dtype=float)
    s["initial_states"] = [x0.tolist()]
    n0 = float(np.linalg.norm(x0))
    m = len(s["plant"]["B"][0])
    tau = tau_fraction * T if condition == "delay" else 0.0
    s["horizon"] = 2 * T + tau
    s["output"] = {"sample_period": T / 1000}
    integ = dict(s.get("integrator", {}))
    integ["error_estimate"] = False
    s["integrator"] = integ
    if condition == "delay":
        s["delay"] = {"tau": tau}
    elif condition == "noise":
        s["noise"] = {"kind": "random", "amplitude": noise[0] * n0, "period": noise[1] * T}
    elif condition == "matched":
        s["disturbance"] = {"kind": "sinusoid", "matched": True, "amplitude": [0.1 * n0 / T] * m,
                            "frequency": 5.0 / T}
    elif condition == "unmatched":
        s["disturbance"] = {"kind": "sinusoid", "matched": False, "amplitude": 1e-2 * n0 / T,
                            "frequency": 5.0 / T}
    return s, tau


def run_timed(cmd, timeout):
    """Runs cmd; its exit code, stderr and CPU seconds (user + system, from wait4: on a shared
    machine the wall time says more about the load than about the run), or None on a timeout."""
    with tempfile.TemporaryFile(mode="w+") as err:
        p = subprocess.Popen(cmd, stdout=subprocess.DEVNULL, stderr=err, text=True)
        timer = threading.Timer(timeout, p.kill)
        timer.start()
        _, status, usage = os.wait4(p.pid, 0)
        timed_out = not timer.is_alive()
        timer.cancel()
        p.returncode = os.waitstatus_to_exitcode(status)  # reaped here, not by Popen
        if timed_out:
            return None
        err.seek(0)
        p.stderr = err.read()
        p.cpu_seconds = usage.ru_utime + usage.ru_stime
        return p


def run_one(job):
    try:
        return run_checked(job)
    except Exception as e:  # the audit's own checks failed: keep the run, say why
        ptsim, out_dir, plant, law, condition, T, text, tau, timeout, noise = job
        return {"plant": plant, "law": law, "condition": condition, "T": T,
                "failure": f"audit check raised {type(e).__name__}: {e}"}


def run_checked(job):
    ptsim, out_dir, plant, law, condition, T, text, tau, timeout, noise = job
    tag = f"{plant}_{law}_{condition}_T{T:g}"
    if condition == "noise":
        tag += f"_a{noise[0]:g}_h{noise[1]:g}"
    path = os.path.join(out_dir, tag + ".yaml")
    h5 = os.path.join(out_dir, tag + ".h5")
    with open(path, "w") as fh:
        fh.write(text)
    cmd = [ptsim, "run", path, "-o", h5, "--force"]
    rec = {"plant": plant, "law": law, "condition": condition, "T": T, "command": " ".join(cmd)}
    if condition == "noise":
        rec["noise"] = list(noise)
    start = time.monotonic()
    p = run_timed(cmd, timeout)
    if p is None:
        rec["failure"] = f"hang: no exit within {timeout} s"
        return rec
    rec["seconds"] = time.monotonic() - start
    rec["cpu_seconds"] = p.cpu_seconds
    rec["exit"] = p.returncode
    rec["stderr"] = p.stderr.strip()[-400:]
    if p.returncode < 0:
        rec["failure"] = f"crash: signal {-p.returncode}"
        return rec
    if p.returncode == 2:
        rec["refused"] = rec["stderr"]
        if "error" not in p.stderr.lower() and ":" not in p.stderr:
            rec["failure"] = "refused without a clear message"
        return rec
    if not os.path.exists(h5) and p.returncode == 1 and ": design: " in p.stderr:
        rec["refused"] = rec["stderr"]  # the design failed (solver, certificate): says why
        return rec
    if not os.path.exists(h5):
        rec["failure"] = f"exit {p.returncode} and no run file: {rec['stderr']}"
        return rec
    with h5py.File(h5, "r") as f:
        r = f["runs/0"]
        a = r.attrs
        status = a["status"].decode() if isinstance(a["status"], bytes) else str(a["status"])
        rec.update(status=status, steps=int(a["steps"]), settling_time=float(a["settling_time"]),
                   max_abs_u=float(a["max_abs_u"]), final_residual=float(a["final_residual"]),
                   message=str(a["message"]))
        finite = all(np.all(np.isfinite(r[k][()])) for k in ("x", "u") if k in r)
        if "design/xi" in f:
            rec["turn_rate"] = turn_rate(f["design/xi"], T)
        expected = T + tau
        if law == "fxt":
            # The fixed-time law's c = max(||y0||, 1) (y0 = e^{A tau} x0, the predictor's start):
            # from ||y0|| < 1 it settles at T ||y0 / c||_d < T.
            A = np.asarray(f["design/A"][()], dtype=float)
            y0 = expm(A * tau) @ np.asarray(a["x0"], dtype=float)
            fl = Law(f["design"], y0, "fxt")
            expected = tau + T * min(1.0, math.exp(fl.log_norm(y0 / fl.c)))
    problems = []
    if p.returncode not in (0, 1):
        problems.append(f"exit {p.returncode}")
    if status in ("solver_failure", "event_limit"):
        problems.append(f"{status}: {rec['message']}")
    if not finite:
        problems.append("non-finite x or u")
    if condition == "noise":
        # Issue 12 item 2: 2,000 + 20 per held value of the horizon (2 T).
        budget = 2000 + 20 * math.ceil(2.0 / noise[1])
        rec["budget"] = budget
        if rec["steps"] > budget:
            turns = f" (nominal flow turns {rec['turn_rate']:.3g} rad per unit sigma)" \
                if "turn_rate" in rec else ""
            problems.append(f"steps {rec['steps']} over the budget {budget}{turns}")
    if condition in ("nominal", "delay") and law in ("pt", "ct", "fxt"):
        err = abs(rec["settling_time"] - expected) if math.isfinite(rec["settling_time"]) else math.inf
        rec["settling_error"] = err / T
        if not err <= SETTLING_TOLERANCE * T:
            problems.append(f"settling time {rec['settling_time']!r}, expected {expected!r} "
                            f"(error {err / T:.2g} T)")
    if problems:
        rec["failure"] = "; ".join(problems)
    os.remove(h5)
    return rec


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--ptsim", default=os.path.join(ROOT, "build", "ptsim"))
    ap.add_argument("--jobs", type=int, default=2)
    ap.add_argument("--timeout", type=float, default=300.0)
    ap.add_argument("--out", default="/tmp/ptsim_plant_audit")
    ap.add_argument("--plants")
    ap.add_argument("--laws", default=",".join(LAWS))
    ap.add_argument("--conditions", default=",".join(CONDITIONS))
    ap.add_argument("--T", default=",".join(f"{t:g}" for t in TIMES))
    ap.add_argument("--noise", default=",".join(f"1e-3:{h:g}" for h in NOISE_HOLDS),
                    help="amplitude/||x0||:period/T pairs of the noise condition, comma-separated "
                         "(default %(default)s)")
    ap.add_argument("--short-holds-at", default="1",
                    help="prescribed times (comma-separated, or 'all') at which noise cells held "
                         "shorter than T/100 run (default %(default)s)")
    ap.add_argument("--x0-scale", type=float, default=1.0,
                    help="factor on every plant's shipped x0 (noise and disturbances follow ||x0||)")
    ap.add_argument("--tau", type=float, default=0.25, help="delay tau / T (default %(default)s)")
    ap.add_argument("--random-plants", type=int, default=0,
                    help="add N generated plants (rand00_chain, ...; see RANDOM_CLASSES) to the "
                         "library; --plants rand selects just them (default 0: none)")
    ap.add_argument("--seed", type=int, default=1, help="seed of --random-plants")
    ap.add_argument("--json")
    args = ap.parse_args()
    os.makedirs(args.out, exist_ok=True)
    lib = plants()
    generated, rejected = random_plants(args.random_plants, args.seed)
    lib.update(generated)
    if rejected:
        print(f"{len(rejected)} generated pairs rejected as badly controllable (normalised "
              f"controllability matrix sigma_min/sigma_max < {KALMAN_MIN:g} or PBH distance < "
              f"{PBH_MIN:g}) and drawn again")
    noises = [tuple(float(v) for v in pair.split(":")) for pair in args.noise.split(",")]
    names = []
    for name in (args.plants.split(",") if args.plants else list(lib)):
        names += list(generated) if name == "rand" else [name]
    designs = {}
    for plant in names:
        if plant in generated:
            for T in (float(t) for t in args.T.split(",")):
                designs[(plant, T)] = design_check(args.ptsim, plant, lib[plant], T, args.timeout)
    jobs = []
    for plant in names:
        for law in args.laws.split(","):
            for condition in args.conditions.split(","):
                for T in (float(t) for t in args.T.split(",")):
                    for noise in (noises if condition == "noise" else [None]):
                        if noise and noise[1] < SHORT_HOLD and not (
                                args.short_holds_at == "all" or
                                T in (float(t) for t in args.short_holds_at.split(","))):
                            continue
                        d = designs.get((plant, T), {})
                        if d.get("status") == "refused" and (law, condition) != ("pt", "nominal"):
                            continue  # a refused design: one run checks that ptsim run refuses it
                        s, tau = scenario(lib[plant], law, condition, T, noise, args.x0_scale,
                                          args.tau)
                        jobs.append((args.ptsim, args.out, plant, law, condition, T,
                                     yaml.safe_dump(s, sort_keys=False), tau, args.timeout, noise))
    records = []
    start = time.monotonic()
    with concurrent.futures.ThreadPoolExecutor(args.jobs) as pool:
        for rec in itertools.chain(designs.values(), pool.map(run_one, jobs)):
            if rec["plant"] in generated:
                g = generated[rec["plant"]]
                rec["generated"] = dict(g["generated"], A=g["plant"]["A"], B=g["plant"]["B"],
                                        x0=g["initial_states"][0])
                d = designs[(rec["plant"], rec["T"])]
                if rec["law"] != "design" and rec["condition"] in ("nominal", "noise") and \
                        d.get("status") == "certified" and "failure" not in rec and \
                        (rec.get("exit") == 2 or ": design: " in rec.get("stderr", "")):
                    # A design `ptsim design` certifies must be accepted by `ptsim run`.
                    rec["failure"] = f"design certified by ptsim design, refused by ptsim run: " \
                                     f"{rec.get('stderr', '')}"
                if rec["law"] != "design" and d.get("status") == "refused" and \
                        "refused" not in rec and "failure" not in rec:
                    rec["failure"] = "design refused by ptsim design, accepted by ptsim run"
            records.append(rec)
            line = (f"{rec['plant']:22s} {rec['law']:4s} {rec['condition']:9s} T={rec['T']:<6g} "
                    f"{rec.get('status', 'refused' if 'refused' in rec else '-'):12s} "
                    + (f"noise={rec['noise'][0]:g}:{rec['noise'][1]:g} " if "noise" in rec else "")
                    + f"steps={rec.get('steps', '-')} cpu={rec.get('cpu_seconds', 0.0):.2f}s")
            if "failure" in rec:
                line += f"  FAIL: {rec['failure']}\n    reproduce: {rec['command']}"
            print(line, flush=True)
    fails = [r for r in records if "failure" in r]
    refused = [r for r in records if "refused" in r and "failure" not in r]
    print(f"\n{len(records)} runs, {len(fails)} failures, {len(refused)} refused designs; "
          f"{time.monotonic() - start:.0f} s wall, runs summed "
          f"{sum(r.get('seconds', 0.0) for r in records):.0f} s wall, "
          f"{sum(r.get('cpu_seconds', 0.0) for r in records):.0f} s CPU")
    if args.json:
        with open(args.json, "w") as fh:
            json.dump(records if not generated else
                      {"runs": records, "seed": args.seed, "rejected": rejected}, fh, indent=1)
    return 1 if fails else 0


if __name__ == "__main__":
    sys.exit(main())
