#!/usr/bin/env python3
"""A tolerance study from Python: design the prescribed-time feedback for your own plant, sweep
the integrator's relative tolerance, and look at how far the settling time is from the
prescribed T (Theorem 1: the nominal loop settles at exactly T, so any deviation is numerical).

    PYTHONPATH=build/python /usr/bin/python3 tools/examples/python_tolerance_study.py -o out/

Writes out/tolerance_study.csv (the groupby table) and out/tolerance_study.png (the figure).
Steps: ptsim.design for a damped oscillator -> one sweep per rtol, built from Python dicts
(the design's gains given in the scenario, so every sweep uses the same certified design) ->
ptsim.read_sweep into pandas -> groupby of the settling deviation per rtol -> matplotlib.
"""
import argparse
import os

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
import pandas as pd  # noqa: E402

import ptsim  # noqa: E402

# Your plant: a damped oscillator x1' = x2, x2' = -2 x1 - 0.5 x2 + u, prescribed time T = 1.5.
A = np.array([[0.0, 1.0], [-2.0, -0.5]])
B = np.array([[0.0], [1.0]])
T = 1.5
RTOLS = [1e-6, 1e-8, 1e-10, 1e-12]


def scenario(design, rtol, runs_per_cell):
    """The sweep scenario of one rtol, as a dict with the schema of scenarios/README.md."""
    return {
        "name": "tolerance_study",
        "plant": {"A": A, "B": B},
        "T": T,
        "design": {"K0": design.K0, "Gd": design.Gd, "X": design.X, "K": design.K},
        "controller": {"kind": "ct"},
        "initial_states": [[1.0, 0.0]],
        "integrator": {"rtol": rtol},
        "horizon": 2 * T,
        "output": {"keep_samples": False},
        "sweep": {"runs_per_cell": runs_per_cell,
                  "initial_state": {"magnitude": {"kind": "log_uniform", "min": 1e-3,
                                                  "max": 1e3}}},
    }


def main():
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("-o", "--output-dir", default=".")
    parser.add_argument("--runs-per-cell", type=int, default=50)
    args = parser.parse_args()
    os.makedirs(args.output_dir, exist_ok=True)

    design = ptsim.design(A, B, T=T)
    print(design, "\nK =", design.K, "\nG_d =", design.Gd)
    assert design.certificate["valid"], design.certificate["failures"]

    frames = []
    for rtol in RTOLS:
        path = ptsim.sweep(scenario(design, rtol, args.runs_per_cell),
                           os.path.join(args.output_dir, "tolerance_%g.h5" % rtol), quiet=True)
        runs, _ = ptsim.read_sweep(path)
        frames.append(runs.assign(rtol=rtol))
    runs = pd.concat(frames, ignore_index=True)
    runs["deviation"] = (runs["settling_time"] - T).abs()

    table = runs.groupby("rtol")["deviation"].agg(["count", "median", "max"])
    table["settled"] = runs.groupby("rtol")["status"].apply(lambda s: (s == "settled").sum())
    print("\n|settling time - T| per rtol:\n", table.to_string())
    table.to_csv(os.path.join(args.output_dir, "tolerance_study.csv"))

    fig, ax = plt.subplots(figsize=(5, 3.5))
    ax.loglog(table.index, table["max"], "o-", label="max over runs")
    ax.loglog(table.index, table["median"], "s--", label="median")
    ax.loglog(table.index, T * table.index.to_numpy(), "k:", label="rtol T")
    ax.set_xlabel("rtol")
    ax.set_ylabel("|settling time - T|")
    ax.set_title("u_ct, damped oscillator, T = %g (%d runs per rtol)" % (T, args.runs_per_cell))
    ax.legend()
    fig.tight_layout()
    figure = os.path.join(args.output_dir, "tolerance_study.png")
    fig.savefig(figure, dpi=120)
    print("wrote", figure)


if __name__ == "__main__":
    main()
