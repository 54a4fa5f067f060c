#!/usr/bin/python3
"""Nominal runs (exact measurement, no disturbance) of the discontinuous laws pt, ct and fxt
against reference values recorded by earlier engines: the physical-time phase and its hand-over
must leave them alone.

    /usr/bin/python3 tests/cli/nominal_golden_test.py --ptsim build/ptsim --check GOLDEN.json \
        --tier bitwise|accuracy [--reference pre_physical|pinned]
    /usr/bin/python3 tests/cli/nominal_golden_test.py --ptsim OTHER/ptsim --write GOLDEN.json \
        --reference pre_physical|pinned --engine "DESCRIPTION"

Why. The physical-time phase (with the run loop as one object with a method per phase) came with
commit b082e9b; the simulator hands a run over to it only for a law continuous at the origin or a
noisy measurement (simulator.cpp, Run::execute: set_handover(U0 = {0}, q1 != 0)), so a nominal
run of pt, ct or fxt stays in the polar phase. There is no switch that turns the hand-over off;
the references stand in for "the same run without it". nominal_golden.json holds two:
  pre_physical  the engine from before the physical phase, b082e9b^ = 1e79491. b082e9b itself
                computed all 18 runs bitwise equal to it (checked 2026-12-18: --check --tier bitwise
                --reference pre_physical with a build of b082e9b; the phase's introduction
                changed no nominal run). Later commits
                changed 9 of the 18 at rounding level (measured 2026-12-18 on main 236cc70: the
                oscillator's ct run from [0.7, 0] and [1e-3, -2e-3] and fxt from [0.7, 0], one
                restart fewer, |t_s difference| <= 1.0e-14 T; every triple-integrator run,
                <= 6.1e-13 T).
  pinned        the engine the bitwise tier guards (main 236cc70 at first): every later change
                to a nominal run shows, also from work on the physical phase.
tools/nominal_golden.sh rebuilds any commit in a scratch worktree and rewrites one reference.

What is compared, per run (every case is one `ptsim run` of a few initial states, read from its
run file with h5py; doubles as hex floats, so "equal" means the same 64 bits):
  --tier bitwise   against `pinned`: status, settling_time, settling_time_error_bound,
                   epsilon_settling_times, final_residual, max_abs_u, the state at the horizon
                   (last sample) and its time, the middle sample of x (on the way to the origin)
                   and its time, the number of samples, steps, rhs_evaluations, events,
                   reinitializations: all identical. An intended change of the nominal method
                   (e.g. another formulation of the polar phase) fails it; the accuracy tier then
                   says whether the change is within the method's accuracy, and `pinned` is
                   rewritten from the engine that has the change.
  --tier accuracy  against `pre_physical`: status identical; |settling_time - reference| <=
                   1e-10 T (the settling accuracy required of nominal runs, README; both engines
                   are within ~1e-11 T of the exact time at the default rtol 1e-12: 1.06e-11 T the
                   largest |t_s - T| of the pt and ct runs here); the state at the horizon
                   identical (exactly 0: the Filippov sliding mode holds x = 0 after the arrival).
Exit 0: every run agrees; 1: some differ (each difference printed); 77: h5py missing.
"""

import argparse
import json
import os
import subprocess
import sys
import tempfile

try:
    import h5py
except ImportError as e:
    print(f"skipped: {e} (run with /usr/bin/python3)")
    sys.exit(77)

# The paper's oscillator with its gains (scenarios/oscillator_nominal.yaml), and the triple
# integrator with gains written out (those `ptsim design --A "0 1 0; 0 0 1; 0 0 0" --B "0;0;1"
# --T 1` computed on 2026-12-18; explicit, so that a change of the design code changes no case:
# the cases test the simulator alone).
OSCILLATOR = """plant:
  A: [[0, 1], [-1, 0]]
  B: [[0], [1]]
T: 1.0
design:
  K0: [[1, 0]]
  Gd: [[2, 0], [0, 1]]
  X: [[1, -2], [-2, 5.5]]
  K: [[-5.5, -3]]
initial_states:
  - [0.2, 0]
  - [0.7, 0]
  - [-3.0, 40.0]
  - [1.0e-3, -2.0e-3]
horizon: 1.5
output:
  epsilons: [1.0e-3, 1.0e-6, 1.0e-9]
"""

TRIPLE_INTEGRATOR = """plant:
  A: [[0, 1, 0], [0, 0, 1], [0, 0, 0]]
  B: [[0], [0], [1]]
T: 1.0
design:
  K0: [[0, 0, 0]]
  Gd: [[3, 0, 0], [0, 2, 0], [0, 0, 1]]
  X: [[7.749884120521572, -23.249652361564717, 26.518417867625793],
      [-23.249652361564717, 89.7298439401978, -179.4596878803956],
      [26.518417867625793, -179.4596878803956, 1003.1075802086442]]
  K: [[-96.72066246705378, -42.24022082235126, -6.0]]
initial_states:
  - [1, -0.5, 0.3]
  - [-20, 5, 1]
horizon: 1.5
output:
  epsilons: [1.0e-3, 1.0e-6, 1.0e-9]
"""

CASES = {f"{plant}_{law}": text + f"controller:\n  kind: {law}\n"
         for plant, text in (("oscillator", OSCILLATOR), ("triple_integrator", TRIPLE_INTEGRATOR))
         for law in ("pt", "ct", "fxt")}
T = 1.0  # every case
SETTLING_TOLERANCE = 1e-10 * T  # the accuracy tier (docstring)

DOUBLES = ("settling_time", "settling_time_error_bound", "final_residual", "max_abs_u")
INTEGERS = ("steps", "rhs_evaluations", "events", "reinitializations")


def text(value):
    return value.decode() if isinstance(value, bytes) else str(value)


def hexes(values):
    return [float(v).hex() for v in values]


def run_case(ptsim, name, scenario):
    """The case's runs as dicts of hex floats, integers and strings."""
    with tempfile.TemporaryDirectory(prefix="ptsim_golden_") as tmp:
        yaml = os.path.join(tmp, name + ".yaml")
        out = os.path.join(tmp, name + ".h5")
        with open(yaml, "w") as f:
            f.write(scenario)
        r = subprocess.run([ptsim, "run", yaml, "-o", out, "-q"], capture_output=True, text=True)
        if r.returncode != 0:
            raise SystemExit(f"{name}: ptsim run exited {r.returncode}: {r.stdout}{r.stderr}")
        runs = []
        with h5py.File(out, "r") as f:
            for k in sorted(f["runs"].keys(), key=int):
                g = f["runs"][k]
                a = g.attrs
                run = {"status": text(a["status"])}
                for key in DOUBLES:
                    run[key] = float(a[key]).hex()
                run["epsilon_settling_times"] = hexes(a["epsilon_settling_times"])
                for key in INTEGERS:
                    run[key] = int(a[key])
                run["t_last"] = float(g["t"][-1]).hex()
                run["x_last"] = hexes(g["x"][-1, :])
                mid = len(g["t"]) // 2  # a sample on the way to the origin
                run["samples"] = len(g["t"])
                run["t_mid"] = float(g["t"][mid]).hex()
                run["x_mid"] = hexes(g["x"][mid, :])
                runs.append(run)
        return runs


def compare(name, k, golden, now, tier):
    """Differences of run k, as text lines."""
    out = []
    if golden["status"] != now["status"]:
        out.append(f"status {golden['status']} -> {now['status']}")
    if golden["x_last"] != now["x_last"] or golden["t_last"] != now["t_last"]:
        out.append(f"state at the horizon t={golden['t_last']} x={golden['x_last']} -> "
                   f"t={now['t_last']} x={now['x_last']}")
    if tier == "bitwise":
        for key in DOUBLES + INTEGERS + ("epsilon_settling_times", "samples", "t_mid", "x_mid"):
            if golden[key] != now[key]:
                out.append(f"{key} {golden[key]} -> {now[key]}")
    else:
        g, n = float.fromhex(golden["settling_time"]), float.fromhex(now["settling_time"])
        if not abs(g - n) <= SETTLING_TOLERANCE:
            out.append(f"settling_time {g!r} -> {n!r} (differs by {abs(g - n):.3g} > "
                       f"{SETTLING_TOLERANCE:g})")
    return [f"{name} run {k}: {line}" for line in out]


TIER_REFERENCE = {"bitwise": "pinned", "accuracy": "pre_physical"}


def main():
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("--ptsim", required=True)
    mode = p.add_mutually_exclusive_group(required=True)
    mode.add_argument("--check", metavar="GOLDEN.json")
    mode.add_argument("--write", metavar="GOLDEN.json")
    p.add_argument("--tier", choices=sorted(TIER_REFERENCE), default="bitwise")
    p.add_argument("--reference", choices=sorted(TIER_REFERENCE.values()),
                   help="--write: the reference to (re)write (the other one is kept); --check: "
                   "compare with this one instead of the tier's")
    p.add_argument("--engine", default="", help="--write: the engine that computed the values")
    args = p.parse_args()
    results = {name: run_case(args.ptsim, name, scenario) for name, scenario in CASES.items()}
    if args.write:
        if not args.reference:
            p.error("--write needs --reference")
        golden = {"cases": CASES, "references": {}}
        if os.path.exists(args.write):
            with open(args.write) as f:
                golden = json.load(f)
            if golden["cases"] != CASES:  # the other reference is of other cases: dropped
                golden = {"cases": CASES, "references": {}}
        golden["references"][args.reference] = {"engine": args.engine, "runs": results}
        with open(args.write, "w") as f:
            json.dump(golden, f, indent=1, sort_keys=True)
            f.write("\n")
        print(f"wrote {args.write} ({args.reference}): "
              f"{sum(len(r) for r in results.values())} runs of {args.engine}")
        return 0
    with open(args.check) as f:
        golden = json.load(f)
    if golden["cases"] != CASES:
        print(f"{args.check} was recorded for other cases than this script's: rewrite it "
              "(tools/nominal_golden.sh)")
        return 1
    against = args.reference or TIER_REFERENCE[args.tier]
    reference = golden["references"][against]
    failures = []
    for name, runs in results.items():
        if len(runs) != len(reference["runs"][name]):
            failures.append(f"{name}: {len(reference['runs'][name])} runs -> {len(runs)}")
            continue
        for k, (g, n) in enumerate(zip(reference["runs"][name], runs)):
            failures += compare(name, k, g, n, args.tier)
    for line in failures:
        print(line)
    total = sum(len(r) for r in results.values())
    differing = len({line.split(":")[0] for line in failures})
    print(f"{args.tier}: {total - differing} of {total} runs agree with {against} "
          f"({reference['engine']})")
    return 1 if failures else 0


if __name__ == "__main__":
    sys.exit(main())
