#!/usr/bin/python3
"""The settling-time accuracy study: figure and table from the sweep files of
scenarios/accuracy_study_*.yaml (one per plant; `ptsim sweep`, layout engine/io/sweep_file.hpp).

    /usr/bin/python3 tools/accuracy_study.py STUDY.h5 [STUDY.h5 ...] --figure PNG [--table MD]

Per plant (one row of the figure), from the /runs table of its sweep file:
* error vs rtol (continuous cells): the median and the largest |t_s - T|/T of the cell's runs,
  beside the median and the largest settling_time_error_estimate / T;
* error vs h (sampled cells): consistent scheme |t_s - T|/T (exact zeros drawn on a floor line)
  and its estimate; explicit hold: its final_residual (the held u_ct never reaches the origin,
  so t_s does not exist: the accuracy of that scheme is the residual it leaves, not a time);
* error vs cost: the median |t_s - T|/T of each continuous cell against its median CVODE steps.
The table (markdown, one line per plant and rtol, then per sampled cell; tools/results_table.py
puts it into results/README.md from the same files) gives the same medians,
the largest error, and in how many runs the estimate bounds |t_s - T| and exceeds it by at most
100x (or 1e-13 T, whichever is larger): the criteria of README, "Accuracy of the settling time".

The study's grid is a full product (scenarios/accuracy_study_oscillator.yaml says why): a
continuous cell's h and a sampled cell's rtol do not act, so those cells are further samples of
one setting (other x0: a run's seed follows its index): the script pools them. No dynamics in
Python: it reads and counts.

Exit codes: 0 success, 2 bad input.
"""

import argparse
import os
import sys

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
import ptsim_files as pf  # noqa: E402

# The "within 100x" criterion of the estimate (README, "Accuracy of the settling time"): it may
# exceed |t_s - T| by 100x, or by 1e-13 T where the error is below what a double resolves.
# The shipped study's sweep files (scenarios/<name>.yaml), in the order of the figure and table.
STUDIES = ("accuracy_study_oscillator", "accuracy_study_triple_integrator", "accuracy_study_attitude")
OVERESTIMATE_FACTOR = 100.0
OVERESTIMATE_FLOOR = 1e-13
# Exact zeros of |t_s - T|/T (the consistent scheme lands at T) are drawn on this line: one decade
# below double precision's relative resolution 2.2e-16, where no nonzero deviation of t_s lies.
ZERO_FLOOR = 1e-17


def plant_study(path):
    """The per-cell numbers of one study file: {"name", "continuous": [...], "sampled": [...]}."""
    import numpy as np

    data = pf.read_sweep(path)
    runs, values = data["runs"], data["values"]
    for k in ("settling_time_error_estimate", "steps"):
        if k not in runs:
            raise pf.BadInput(f"{path}: /runs lacks {k}")
    settled = runs["status"] == data["status"]["settled"]
    T_of = np.asarray(values["T"], dtype=float)
    groups = {}  # the acting parameters of a cell -> its cells
    for c in range(data["cells"]):
        scheme = values["sampling_scheme"][c]
        key = (scheme, float(values["rtol"][c])) if scheme == "continuous" else (
            scheme, float(values["sampling_period"][c]))
        groups.setdefault(key, []).append(c)
    out = {"name": data["name"], "continuous": [], "sampled": []}
    for (scheme, x), cells in groups.items():
        m = np.isin(runs["cell"], cells)
        T = float(T_of[cells[0]])
        t, est = runs["settling_time"][m], runs["settling_time_error_estimate"][m]
        ok = settled[m] & np.isfinite(t)
        err = np.abs(t[ok] - T) / T
        e = est[ok] / T
        row = {"x": x, "scheme": scheme, "runs": int(m.sum()), "settled": int(ok.sum()), "T": T,
               "err": err, "estimate": e, "steps": runs["steps"][m][ok]}
        row["residual"] = runs["final_residual"][m]
        if len(err) and np.all(np.isfinite(e)):
            row["bounds"] = int(np.sum(e >= err))
            row["within"] = int(np.sum(e <= np.maximum(OVERESTIMATE_FACTOR * err, OVERESTIMATE_FLOOR)))
        (out["continuous"] if scheme == "continuous" else out["sampled"]).append(row)
    out["continuous"].sort(key=lambda r: -r["x"])
    out["sampled"].sort(key=lambda r: (r["scheme"], -r["x"]))
    return out


def _median(v):
    import numpy as np
    return float(np.median(v)) if len(v) else float("nan")


def _max(v):
    import numpy as np
    return float(np.max(v)) if len(v) else float("nan")


def figure(studies, path):
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    import numpy as np

    fig, axes = plt.subplots(len(studies), 3, figsize=(14, 3.6 * len(studies) + 0.6),
                             constrained_layout=True, squeeze=False)
    for row, s in zip(axes, studies):
        ax = row[0]
        cont = s["continuous"]
        x = [r["x"] for r in cont]
        for key, colour, label in (("err", "tab:blue", "|t_s - T|/T"),
                                   ("estimate", "tab:orange", "estimate / T")):
            ax.loglog(x, [_median(r[key]) for r in cont], "o-", color=colour, label=f"{label} median")
            ax.loglog(x, [_max(r[key]) for r in cont], "v:", color=colour, label=f"{label} max")
        ax.loglog(x, x, color="grey", lw=0.8, ls="--", label="rtol")
        ax.invert_xaxis()
        ax.set_xlabel("rtol (atol 1e-13)")
        ax.set_ylabel("relative settling error")
        ax.set_title(f"{s['name']}: continuous", fontsize=9)
        ax.legend(fontsize=6)

        ax = row[1]
        floor = ZERO_FLOOR
        for scheme, key, colour, marker, label in (
                ("consistent", "err", "tab:green", "o-", "consistent |t_s - T|/T"),
                ("consistent", "estimate", "tab:orange", "s--", "consistent estimate / T"),
                ("explicit", "residual", "tab:red", "^-", "explicit final_residual (no t_s)")):
            rows = [r for r in s["sampled"] if r["scheme"] == scheme]
            h = [r["x"] for r in rows]
            y = [max(_median(r[key]), floor) if len(r[key]) else np.nan for r in rows]
            ax.loglog(h, y, marker, color=colour, label=f"{label} median")
        ax.axhline(floor, color=pf.ZERO_COLOUR, lw=0.8, ls=":")
        ax.text(0.02, 0.09, "dotted floor line at 1e-17: exactly 0", transform=ax.transAxes, fontsize=7,
                color=pf.ZERO_COLOUR)
        ax.invert_xaxis()
        ax.set_xlabel("sampling period h")
        ax.set_ylabel("relative settling error; explicit: residual")
        ax.set_title(f"{s['name']}: sampled", fontsize=9)
        ax.legend(fontsize=6)

        ax = row[2]
        steps = [_median(r["steps"]) for r in cont]
        ax.loglog(steps, [_median(r["err"]) for r in cont], "o-", color="tab:blue",
                  label="|t_s - T|/T median")
        ax.loglog(steps, [_median(r["estimate"]) for r in cont], "s--", color="tab:orange",
                  label="estimate / T median")
        for r, n in zip(cont, steps):
            ax.annotate(f"{r['x']:.0e}", (n, _median(r["err"])), fontsize=6,
                        textcoords="offset points", xytext=(3, 3))
        ax.set_xlabel("CVODE steps (median, without the estimate's companion run)", fontsize=8)
        ax.set_ylabel("relative settling error")
        ax.set_title(f"{s['name']}: error against cost (labels: rtol)", fontsize=9)
        ax.legend(fontsize=6)
        for a in row:
            a.grid(alpha=0.3, which="both")
            a.tick_params(labelsize=7)
    fig.suptitle("Settling-time accuracy: |t_s - T|/T and the per-run estimate "
                 "(scenarios/accuracy_study_*.yaml)", fontsize=10)
    fig.savefig(path, dpi=pf.DPI)
    plt.close(fig)


def table(studies):
    lines = ["| plant | cell | runs settled | median \\|t_s − T\\|/T | max | median estimate/T | "
             "estimate ≥ error | estimate ≤ 100× error | median steps |",
             "|---|---|---|---|---|---|---|---|---|"]
    for s in studies:
        for r in s["continuous"]:
            lines.append(f"| {s['name']} | rtol {r['x']:.0e} | {r['settled']}/{r['runs']} | "
                         f"{_median(r['err']):.1e} | {_max(r['err']):.1e} | "
                         f"{_median(r['estimate']):.1e} | {r.get('bounds', '–')}/{r['settled']} | "
                         f"{r.get('within', '–')}/{r['settled']} | {_median(r['steps']):.0f} |")
        for r in s["sampled"]:
            if r["scheme"] == "explicit":
                lines.append(f"| {s['name']} | explicit h {r['x']:g} | {r['settled']}/{r['runs']} | "
                             f"no t_s: final_residual median {_median(r['residual']):.1e} | "
                             f"{_max(r['residual']):.1e} | – | – | – | – |")
            else:
                lines.append(f"| {s['name']} | consistent h {r['x']:g} | {r['settled']}/{r['runs']} | "
                             f"{_median(r['err']):.1e} | {_max(r['err']):.1e} | "
                             f"{_median(r['estimate']):.1e} | {r.get('bounds', '–')}/{r['settled']} | "
                             f"{r.get('within', '–')}/{r['settled']} | – |")
    return "\n".join(lines) + "\n"


def main(argv=None):
    p = argparse.ArgumentParser(prog="accuracy_study.py", description=__doc__.splitlines()[0])
    p.add_argument("files", nargs="+")
    p.add_argument("--figure", required=True)
    p.add_argument("--table")
    a = p.parse_args(argv)
    try:
        studies = [plant_study(f) for f in a.files]
    except pf.BadInput as e:
        print(f"accuracy_study.py: {e}", file=sys.stderr)
        return 2
    figure(studies, a.figure)
    print(a.figure)
    if a.table:
        with open(a.table, "w") as f:
            f.write(table(studies))
        print(a.table)
    return 0


if __name__ == "__main__":
    sys.exit(main())
