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
Usage: tools/plant_audit.py [--ptsim build/ptsim] [--jobs 2] [--timeout 300] [--out DIR]
       [--plants a,b] [--laws ct,fxt] [--conditions nominal,noise] [--T 0.01,1,100]
       [--noise 1e-6:1e-4,1e-1:1e-1]   (noise amplitude / ||x0|| : hold period / T pairs)
       [--short-holds-at 1 | all]      (the T at which holds < T/100 run)
"""
import argparse
import concurrent.futures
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


def scenario(base, law, condition, T, noise=(1e-3, 1e-2)):
    s = json.loads(json.dumps(base))
    s["name"] = "audit"
    s["T"] = T
    s["controller"] = {"kind": law}
    x0 = np.asarray(s["initial_states"][0], dtype=float)
    s["initial_states"] = [x0.tolist()]
    n0 = float(np.linalg.norm(x0))
    m = len(s["plant"]["B"][0])
    tau = 0.25 * T if condition == "delay" else 0.0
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
            problems.append(f"steps {rec['steps']} over the budget {budget}")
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
    ap.add_argument("--json")
    args = ap.parse_args()
    os.makedirs(args.out, exist_ok=True)
    lib = plants()
    noises = [tuple(float(v) for v in pair.split(":")) for pair in args.noise.split(",")]
    names = args.plants.split(",") if args.plants else list(lib)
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
                        s, tau = scenario(lib[plant], law, condition, T, noise)
                        jobs.append((args.ptsim, args.out, plant, law, condition, T,
                                     yaml.safe_dump(s, sort_keys=False), tau, args.timeout, noise))
    records = []
    start = time.monotonic()
    with concurrent.futures.ThreadPoolExecutor(args.jobs) as pool:
        for rec in pool.map(run_one, jobs):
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
            json.dump(records, fh, indent=1)
    return 1 if fails else 0


if __name__ == "__main__":
    sys.exit(main())
