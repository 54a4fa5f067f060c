#!/usr/bin/python3
"""Write results/README.md: each claim of the paper's Numerical Example (delay-free, input delay,
sampled-data, robustness study) beside
the number the engine measured and the scenario that produced it, with a verdict computed from
the numbers.

    /usr/bin/python3 tools/results_table.py --data DIR --figures DIR --out README.md [--smoke]

DIR holds the run files <scenario>.h5 written by `ptsim run` (tools/make_results does all of
this). The script only reads the HDF5 files (tools/ptsim_files.py's readers) and compares numbers;
it computes no dynamics. Exit code 0 if every claim could be evaluated, 1 if some run file was
missing or unreadable (the README is still written, with those claims "not evaluated").
"""

import argparse
import os
import sys

import numpy as np

sys.dont_write_bytecode = True  # keep tools/ free of __pycache__
sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
import ptsim_files  # noqa: E402  (the run-file and sweep-file readers)

# Tolerances of the verdicts. The paper's simulation is sampled (h = 0.01) and observes settling
# at 1.01 "up to the sampling period"; ours is continuous-time with the default rtol = 1e-12, so a much
# stricter test is used: |t_s - T| <= SETTLING_TOL_REL * T.
SETTLING_TOL_REL = 1e-8
# "converges to zero with the precision of the machine epsilon": sup ||x|| over the final window
# <= MACHINE_EPS * ||x0||_2.
MACHINE_EPS = 2.2e-16

HOLDS, FAILS, NOT_EVALUATED = "holds", "**does not hold**", "not evaluated (no data)"


class Missing(Exception):
    pass


class Results:
    """The run files of one results directory, read on demand."""

    def __init__(self, data_dir, figures_dir, readme_dir):
        self.data_dir = data_dir
        self.figures_dir = figures_dir
        self.readme_dir = readme_dir
        self.cache = {}
        self.missing = []

    def get(self, scenario):
        if scenario not in self.cache:
            path = os.path.join(self.data_dir, scenario + ".h5")
            try:
                self.cache[scenario] = ptsim_files.read_run_file(path)
            except ptsim_files.BadInput as e:
                self.cache[scenario] = None
                self.missing.append(f"{scenario}: {e}")
        if self.cache[scenario] is None:
            raise Missing(scenario)
        return self.cache[scenario]

    def sweep(self):
        """The robustness study's sweep file: robustness_study.h5, else the smoke version.
        Returns (scenario name, cells, runs) with cells[c] = dict(controller, noise, disturbance,
        settled, not_settled, failed) and runs = dict of numpy columns (cell, status,
        completed = settled or not settled, rel_residual = final_residual / ||x0||_2)."""
        if "sweep" not in self.cache:
            self.cache["sweep"] = None
            for name in ("robustness_study", "robustness_study_smoke"):
                path = os.path.join(self.data_dir, name + ".h5")
                if not os.path.exists(path):
                    continue
                try:
                    self.cache["sweep"] = read_study(path, name)
                except (ptsim_files.BadInput, OSError, KeyError, ValueError) as e:
                    self.missing.append(f"{name}: {e}")
                break
            else:
                self.missing.append("robustness_study: no sweep file (robustness_study.h5 or "
                                    "robustness_study_smoke.h5)")
        if self.cache["sweep"] is None:
            raise Missing("robustness_study")
        return self.cache["sweep"]

    def run(self, scenario, index=0):
        data = self.get(scenario)
        if index >= len(data["runs"]):
            self.missing.append(f"{scenario}: no run {index}")
            raise Missing(scenario)
        return data["runs"][index]

    def figure_links(self, scenario):
        """Markdown links to the scenario's figures that exist."""
        links = []
        if not os.path.isdir(self.figures_dir):
            return ""
        for name in sorted(os.listdir(self.figures_dir)):
            if name.startswith(scenario + "_") and name.endswith(".png"):
                suffix = name[len(scenario) + 1:-4]
                sweep_figure = suffix.split("_")[0] in ("settling", "residual", "failures")
                if suffix.startswith("run") and suffix[3:].isdigit() or suffix == "summary" or \
                        sweep_figure:
                    rel = os.path.relpath(os.path.join(self.figures_dir, name), self.readme_dir)
                    text = name[:-4]
                    text = text[len("oscillator_"):] if text.startswith("oscillator_") else text
                    links.append(f"[{text}]({rel})")
        return " ".join(links)


# ------------------------------------------------------------------------------------------
# Measurements (read from the files) and formatting
# ------------------------------------------------------------------------------------------


def read_study(path, name):
    """The robustness study's cells and runs from its sweep file (tools/ptsim_files.py)."""
    data = ptsim_files.read_sweep(path)
    st, values = data["stats"], data["values"]
    cells = [dict(controller=values["controller"][i],
                  noise=float(values["noise_amplitude"][i]),
                  disturbance=float(values["disturbance_amplitude"][i]),
                  settled=int(st["settled"][i]), not_settled=int(st["not_settled"][i]),
                  failed=int(st["failed"][i]))
             for i in range(data["cells"])]
    r, code = data["runs"], data["status"]
    runs = dict(cell=r["cell"], status=r["status"],
                completed=np.isin(r["status"], (code["settled"], code["not_settled"])),
                rel_residual=r["final_residual"] / np.linalg.norm(r["x0"], axis=1))
    return name, cells, runs, bool(data["statistics_complete"])


def g(v, digits=4):
    return f"{float(v):.{digits}g}" if ptsim_files.finite(v) else "NaN"


def settled(run):
    return run.get("status") == "settled" and ptsim_files.finite(run.get("settling_time"))


def norm_x0(run):
    return float(np.linalg.norm(np.asarray(run["x0"], dtype=float)))


def sup_after_settling(run):
    """sup ||x(t)||_2 over the samples with t > t_s; None without samples or settling."""
    if not settled(run) or run["t"] is None or len(run["t"]) == 0:
        return None
    after = run["t"] > float(run["settling_time"])
    if not after.any():
        return None
    return float(np.linalg.norm(run["x"][after], axis=1).max())


def verdict(ok):
    return HOLDS if ok else FAILS


def x0_text(run):
    return "(" + ", ".join(g(c, 6) for c in run["x0"]) + ")"


def settling_text(run, T, target="T"):
    if not settled(run):
        return f"{run.get('status')}, final residual {g(run.get('final_residual'))}"
    ts = float(run["settling_time"])
    return (f"t_s = {ts:.12f}, \\|t_s - {target}\\| = {abs(ts - T):.2g} "
            f"(error estimate {g(run.get('settling_time_error_estimate'), 2)}, "
            f"event bound {g(run.get('settling_time_error_bound'), 2)})")


# ------------------------------------------------------------------------------------------
# Claims: each returns (claim, scenarios, measured, criterion, verdict)
# ------------------------------------------------------------------------------------------


def claim_nominal_settling(res, scenario, label):
    run = res.run(scenario)
    T = res.get(scenario)["T"]
    ok = settled(run) and abs(float(run["settling_time"]) - T) <= SETTLING_TOL_REL * T
    return (f"(a) nominal, x0 = {label}: the settling time is T = 1 whatever x0 "
            "(paper: 1.01, up to h = 0.01)",
            [scenario], settling_text(run, T),
            f"settled and \\|t_s - T\\| <= {SETTLING_TOL_REL:g} T", verdict(ok))


def claim_residual_after_T(res, scenarios):
    parts, ok = [], True
    for sc in scenarios:
        run = res.run(sc)
        fr = float(run["final_residual"])
        ok = ok and settled(run) and fr <= MACHINE_EPS * norm_x0(run)
        parts.append(f"x0 = {x0_text(run)}: {g(fr)}")
    return ("(b) nominal: the state converges to zero with machine precision after T "
            "(final_residual = sup \\|x\\|_2 over the last 0.1 of the horizon 2)",
            scenarios, "; ".join(parts),
            f"final_residual <= {MACHINE_EPS:g} \\|x0\\|_2", verdict(ok))


def claim_held_after_settling(res, scenarios):
    parts, ok = [], True
    for sc in scenarios:
        run = res.run(sc)
        sup = sup_after_settling(run)
        exits = run.get("exit_times")
        n_exits = 0 if exits is None else len(exits)
        ok = ok and sup is not None and sup == 0.0 and n_exits == 0
        parts.append(f"x0 = {x0_text(run)}: sup = {g(sup) if sup is not None else 'n/a'}, "
                     f"exits {n_exits}")
    return ("(c) nominal: x(t) = 0 for all t >= T (held at the origin)",
            scenarios, "; ".join(parts),
            "sup over samples t > t_s of \\|x\\|_2 == 0 exactly, no exit from the origin",
            verdict(ok))


def claim_matched_ct_small(res):
    sc = "oscillator_matched_ct_x0_0.2"
    run = res.run(sc)
    ok = run.get("status") == "not_settled" and float(run["final_residual"]) > 0
    return ("(d) matched B sin(5t), u_ct, x0 = (0.2, 0): the perturbation is not rejected "
            "(x0 too small)", [sc],
            f"{run.get('status')}, final residual {g(run['final_residual'])}, "
            f"max \\|u\\| {g(run['max_abs_u'])}",
            "status not_settled and final residual > 0", verdict(ok))


def claim_matched_ct_large(res):
    sc = "oscillator_matched_ct_x0_0.7"
    run = res.run(sc)
    T = res.get(sc)["T"]
    return ("(d) matched B sin(5t), u_ct, x0 = (0.7, 0): rejected, the state reaches zero "
            "(Theorem 2: by rho T/(rho-1) if eq. pt_gamma holds; rho is not computed here)",
            [sc], settling_text(run, T) + f", final residual {g(run['final_residual'])}",
            "settled", verdict(settled(run)))


def claim_matched_fxt(res):
    scs = ["oscillator_matched_fxt_x0_0.2", "oscillator_matched_fxt_x0_0.7"]
    parts, ok = [], True
    for sc in scs:
        run = res.run(sc)
        ok = ok and settled(run)
        parts.append(f"x0 = {x0_text(run)}: " + (f"t_s = {float(run['settling_time']):.6f}"
                                                 if settled(run) else
                                                 f"{run.get('status')}, final residual "
                                                 f"{g(run['final_residual'])}"))
    return ("(d) matched B sin(5t), u_fxt: rejected for all initial conditions", scs,
            "; ".join(parts), "both settled", verdict(ok))


def claim_noise(res):
    a, b = res.run("oscillator_noise_x0_0.2"), res.run("oscillator_noise_x0_0.7")
    small, large = (a, b) if norm_x0(a) <= norm_x0(b) else (b, a)
    fs, fl = float(small["final_residual"]), float(large["final_residual"])
    return ("(e) measurement noise uniform in [-0.01, 0.01]: the smaller x0, the less "
            "sensitive (residual for x0 = 0.2 smaller than for x0 = 0.7)",
            ["oscillator_noise_x0_0.2", "oscillator_noise_x0_0.7"],
            f"final residual {g(fs)} (x0 = {x0_text(small)}) vs {g(fl)} "
            f"(x0 = {x0_text(large)}); relative to \\|x0\\|_2: {g(fs / norm_x0(small), 3)} vs "
            f"{g(fl / norm_x0(large), 3)}",
            "residual(smaller \\|x0\\|) < residual(larger \\|x0\\|)",
            verdict(norm_x0(small) < norm_x0(large) and fs < fl))


def claim_many(res):
    sc = "oscillator_nominal_many"
    data = res.get(sc)
    runs = data["runs"]
    T = data["T"]
    n_settled = sum(settled(r) for r in runs)
    errs = [abs(float(r["settling_time"]) - T) for r in runs if settled(r)]
    worst = max(errs) if errs else float("nan")
    norms = [norm_x0(r) for r in runs]
    ok = n_settled == len(runs) and len(runs) > 0 and worst <= SETTLING_TOL_REL * T
    return ("(f) nominal, initial conditions up to \\|x0\\| = 1e5: the settling time "
            "remains T = 1", [sc],
            f"{n_settled} of {len(runs)} runs settled, \\|x0\\|_2 from {g(min(norms), 3)} to "
            f"{g(max(norms), 3)}; max \\|t_s - 1\\| = {g(worst, 2)}",
            f"all settled and max \\|t_s - T\\| <= {SETTLING_TOL_REL:g} T", verdict(ok))


def claim_delay_nominal(res, scenario, label):
    run = res.run(scenario)
    data = res.get(scenario)
    T = data["T"]
    tau = 0.5
    ok = settled(run) and abs(float(run["settling_time"]) - (T + tau)) <= SETTLING_TOL_REL * T
    return (f"(g) input delay tau = 0.5, nominal, x0 = {label}: x reaches 0 at T + tau = 1.5 "
            "(Theorem thm:PT_predictor; sampled predictor, consistent scheme, h = 0.01)",
            [scenario], settling_text(run, T + tau, "(T + tau)"),
            f"settled and \\|t_s - (T + tau)\\| <= {SETTLING_TOL_REL:g} T", verdict(ok))


def claim_delay_matched(res):
    scs = ["oscillator_delay_matched_x0_0.2", "oscillator_delay_matched_x0_0.7"]
    parts, ok = [], True
    for sc in scs:
        run = res.run(sc)
        fr = float(run["final_residual"])
        ok = ok and run.get("status") == "not_settled" and 0 < fr < 10.0
        parts.append(f"x0 = {x0_text(run)}: {run.get('status')}, final residual {g(fr)}")
    return ("(h) input delay, matched B sin(5t) (unmatched e^{A tau} B sin(5t) for the "
            "predictor): not rejected, ISS only (a bounded residual)", scs, "; ".join(parts),
            "both not_settled with 0 < final residual < 10 (10 x the amplitude)", verdict(ok))


def claim_delay_noise(res):
    a, b = res.run("oscillator_delay_noise_x0_0.2"), res.run("oscillator_delay_noise_x0_0.7")
    fa, fb = float(a["final_residual"]), float(b["final_residual"])
    return ("(i) input delay, measurement noise: the same sensitivity conclusion as without "
            "delay (smaller x0, smaller residual)",
            ["oscillator_delay_noise_x0_0.2", "oscillator_delay_noise_x0_0.7"],
            f"final residual {g(fa)} (x0 = {x0_text(a)}) vs {g(fb)} (x0 = {x0_text(b)})",
            "residual(0.2) < residual(0.7)", verdict(fa < fb))


def claim_sampled_consistent(res):
    sc = "oscillator_sampled_consistent"
    data = res.get(sc)
    runs, T = data["runs"], data["T"]
    worst_t, worst_x = 0.0, 0.0
    ok = len(runs) > 0
    for r in runs:
        ok = ok and settled(r)
        if not settled(r):
            continue
        worst_t = max(worst_t, abs(float(r["settling_time"]) - T))
        after = sup_after_settling(r)
        if after is not None:
            worst_x = max(worst_x, after / norm_x0(r))
    ok = ok and worst_t == 0.0 and worst_x <= 1e-15
    norms = [norm_x0(r) for r in runs]
    return ("(j) sampled-data control (h = 0.01, the paper's setting), consistent "
            "discretization: the state lands on the origin to machine precision at the first "
            "sampling instant >= T", [sc],
            f"{sum(settled(r) for r in runs)} of {len(runs)} runs settled, \\|x0\\|_2 from "
            f"{g(min(norms), 3)} to {g(max(norms), 3)}; max \\|t_s - T\\| = {g(worst_t, 2)}; "
            f"sup after t_s of \\|x\\|/\\|x0\\| = {g(worst_x, 2)}",
            "all settled at t_s = T exactly and \\|x\\| <= 1e-15 \\|x0\\| after", verdict(ok))


def claim_sampled_explicit(res):
    sc = "oscillator_sampled_explicit"
    runs = res.get(sc)["runs"]
    h = 0.01
    rel = [float(r["final_residual"]) / (h * norm_x0(r)) for r in runs]
    ok = len(runs) > 0 and all(r.get("status") == "not_settled" for r in runs) and \
        all(0.5 <= v <= 20 for v in rel)
    return ("(k) the explicit discretization (hold u_ct(x_k)) stalls at O(h \\|x0\\|)", [sc],
            f"final residual / (h \\|x0\\|) from {g(min(rel), 3)} to {g(max(rel), 3)}, "
            f"{sum(r.get('status') == 'not_settled' for r in runs)} of {len(runs)} not settled",
            "none settled and 0.5 <= residual / (h \\|x0\\|) <= 20", verdict(ok))


def study_cell(cells, controller, noise, disturbance):
    for i, c in enumerate(cells):
        if c["controller"] == controller and c["noise"] == noise and c["disturbance"] == disturbance:
            return i
    raise KeyError(f"no cell {controller}, noise {noise}, disturbance {disturbance}")


def claim_study_noise(res):
    name, cells, runs, complete = res.sweep()
    noises = sorted({c["noise"] for c in cells if c["noise"] > 0})
    parts, ok = [], bool(noises)
    for q in noises:
        med, p95 = {}, {}
        for ctrl in ("ct", "tv"):
            i = study_cell(cells, ctrl, q, 0.0)
            sel = (runs["cell"] == i) & runs["completed"]  # settled or not settled
            rel = runs["rel_residual"][sel]
            med[ctrl] = float(np.median(rel)) if sel.any() else float("nan")
            p95[ctrl] = float(np.quantile(rel, 0.95)) if sel.any() else float("nan")
        ok = ok and ptsim_files.finite(med["ct"]) and ptsim_files.finite(med["tv"]) and med["ct"] < med["tv"]
        parts.append(f"noise {q:g}: median ct {g(med['ct'], 3)} vs tv {g(med['tv'], 3)}, "
                     f"95 % ct {g(p95['ct'], 3)} vs tv {g(p95['tv'], 3)}")
    return ("(l) robustness study: the static feedback u_ct is less sensitive to measurement "
            "noise than the time-varying baseline (final residual / \\|x0\\|, no disturbance, "
            "runs that did not fail; tv at its default freeze, 1e-6 T before T, see the note below)", [name],
            "; ".join(parts), "median: ct < tv at every noise amplitude > 0", verdict(ok))


def claim_study_disturbance(res):
    name, cells, runs, complete = res.sweep()
    frac = {}
    for ctrl in ("ct", "fxt"):
        c = cells[study_cell(cells, ctrl, 0.0, 1.0)]
        total = c["settled"] + c["not_settled"] + c["failed"]
        frac[ctrl] = (c["settled"] / total) if total else float("nan")
    ok = ptsim_files.finite(frac["ct"]) and ptsim_files.finite(frac["fxt"]) and frac["fxt"] > frac["ct"]
    return ("(m) robustness study: the fixed-time variant u_fxt rejects larger matched "
            "disturbances than u_ct (B sin(5t), no noise, \\|x0\\| log-uniform in [1e-2, 1e2])",
            [name], f"settled fraction: fxt {g(frac['fxt'], 3)} vs ct {g(frac['ct'], 3)}",
            "fxt > ct", verdict(ok))


CLAIMS = [  # (short label for a claim that cannot be evaluated, function)
    ("(a) nominal settling, x0 = (0.2, 0)",
     lambda r: claim_nominal_settling(r, "oscillator_nominal", "(0.2, 0)")),
    ("(a) nominal settling, x0 = (0.7, 0)",
     lambda r: claim_nominal_settling(r, "oscillator_nominal_x0_0.7", "(0.7, 0)")),
    ("(b) residual after T",
     lambda r: claim_residual_after_T(r, ["oscillator_nominal", "oscillator_nominal_x0_0.7"])),
    ("(c) held at the origin after settling",
     lambda r: claim_held_after_settling(r, ["oscillator_nominal",
                                             "oscillator_nominal_x0_0.7"])),
    ("(d) matched, u_ct, x0 = (0.2, 0)", claim_matched_ct_small),
    ("(d) matched, u_ct, x0 = (0.7, 0)", claim_matched_ct_large),
    ("(d) matched, u_fxt", claim_matched_fxt),
    ("(e) measurement noise", claim_noise),
    ("(f) nominal, 14 initial conditions", claim_many),
    ("(g) input delay, nominal, x0 = (0.2, 0)",
     lambda r: claim_delay_nominal(r, "oscillator_delay_nominal_x0_0.2", "(0.2, 0)")),
    ("(g) input delay, nominal, x0 = (0.7, 0)",
     lambda r: claim_delay_nominal(r, "oscillator_delay_nominal_x0_0.7", "(0.7, 0)")),
    ("(h) input delay, matched", claim_delay_matched),
    ("(i) input delay, noise", claim_delay_noise),
    ("(j) sampled consistent", claim_sampled_consistent),
    ("(k) sampled explicit", claim_sampled_explicit),
    ("(l) robustness study, noise", claim_study_noise),
    ("(m) robustness study, disturbance", claim_study_disturbance),
]

# Scenarios whose data every claim above reads, for the per-scenario table.
SCENARIOS = [
    "oscillator_nominal", "oscillator_nominal_x0_0.7", "oscillator_nominal_many",
    "oscillator_matched_ct_x0_0.2", "oscillator_matched_ct_x0_0.7",
    "oscillator_matched_fxt_x0_0.2", "oscillator_matched_fxt_x0_0.7",
    "oscillator_noise_x0_0.2", "oscillator_noise_x0_0.7",
    "oscillator_delay_nominal_x0_0.2", "oscillator_delay_nominal_x0_0.7",
    "oscillator_delay_matched_x0_0.2", "oscillator_delay_matched_x0_0.7",
    "oscillator_delay_noise_x0_0.2", "oscillator_delay_noise_x0_0.7",
    "oscillator_sampled_consistent", "oscillator_sampled_explicit",
]



# ------------------------------------------------------------------------------------------


def md_escape_cell(text):
    return str(text).replace("\n", " ")


def provenance(res):
    versions, created = set(), []
    import h5py

    for sc in SCENARIOS:
        path = os.path.join(res.data_dir, sc + ".h5")
        if not os.path.isfile(path):
            continue
        try:
            with h5py.File(path, "r") as f:
                a = f["scenario"].attrs
                versions.add((ptsim_files.decode(a.get("engine_version", "?")),
                              ptsim_files.decode(a.get("git_revision", "?"))))
                created.append(ptsim_files.decode(a.get("created_utc", "")))
        except (OSError, KeyError):
            continue
    text = ", ".join(f"ptsim {v} (git {r})" for v, r in sorted(versions)) or "unknown engine"
    return text, (max(created) if created else "unknown date")


PAPER_GAINS = {"K0": [[1.0, 0.0]], "Gd": [[2.0, 0.0], [0.0, 1.0]],
               "X": [[1.0, -2.0], [-2.0, 5.5]], "K": [[-5.5, -3.0]]}


def gains_text(res):
    """Which run files carry the paper's printed gains in /design (read, not recomputed)."""
    import h5py

    paper, other = [], []
    for sc in SCENARIOS:
        path = os.path.join(res.data_dir, sc + ".h5")
        if not os.path.isfile(path):
            continue
        try:
            with h5py.File(path, "r") as f:
                same = all(np.allclose(f["design"][k][()], v, rtol=0, atol=1e-12)
                           for k, v in PAPER_GAINS.items())
        except (OSError, KeyError):
            continue
        (paper if same else other).append(sc)
    if not other:
        return f"all {len(paper)} run files carry the paper's printed gains in /design"
    return (f"{len(paper)} run files carry the paper's printed gains in /design; other gains "
            "in " + ", ".join(f"`{s}`" for s in other))


def scenario_rows(res):
    rows = []
    for sc in SCENARIOS:
        try:
            data = res.get(sc)
        except Missing:
            rows.append(f"| `{sc}` | - | no data | | | | | |")
            continue
        runs = data["runs"]
        statuses = {}
        for r in runs:
            statuses[r.get("status")] = statuses.get(r.get("status"), 0) + 1
        status = ", ".join(f"{n} {s}" for s, n in sorted(statuses.items()))
        ts = [float(r["settling_time"]) for r in runs if settled(r)]
        ts_text = (f"{ts[0]:.12f}" if len(ts) == 1 else
                   f"{min(ts):.12f} to {max(ts):.12f}" if ts else "-")
        fr = max(float(r["final_residual"]) for r in runs) if runs else float("nan")
        umax = max(float(r["max_abs_u"]) for r in runs) if runs else float("nan")
        steps = sum(int(r["steps"]) for r in runs)
        rows.append(f"| `{sc}` | {len(runs)} | {status} | {ts_text} | {g(fr)} | {g(umax)} | "
                    f"{steps} | {res.figure_links(sc)} |")
    return rows


def study_section(res):
    """The robustness study's per-cell table (tools/sweep_plots.py draws its figures)."""
    try:
        name, cells, runs, complete = res.sweep()
    except Missing:
        return ["## Robustness study", "", "No sweep file: run `ptsim sweep "
                "scenarios/robustness_study.yaml` (tools/make_results does).", ""]
    rows = []
    for i, c in enumerate(cells):
        sel = (runs["cell"] == i) & runs["completed"]
        rel = runs["rel_residual"][sel]
        q = (lambda p: g(float(np.quantile(rel, p)), 3)) if rel.size else (lambda p: "-")
        rows.append(f"| {c['controller']} | {c['noise']:g} | {c['disturbance']:g} | "
                    f"{c['settled']} / {c['not_settled']} / {c['failed']} | {q(0.5)} | {q(0.95)} |")
    return [
        "## Robustness study",
        "",
        f"`scenarios/{name}.yaml` (`ptsim sweep`; {'complete' if complete else 'INCOMPLETE'}): "
        "per cell, the runs settled / not settled / failed (failed: a solver failure or the step "
        "cap, with its message in the file's /messages) and the final residual relative to "
        "\\|x0\\|_2 over the runs that did not fail. Figures: " + (res.figure_links(name) or "-"),
        "",
        "| controller | noise | disturbance | settled / not / failed | median residual / \\|x0\\| "
        "| 95 % |",
        "|---|---|---|---|---|---|",
        *rows,
        "",
    ]


def plant_library_names(repository):
    """The plant library's scenarios (scenarios/plant_*.yaml), sorted."""
    directory = os.path.join(repository, "scenarios")
    return sorted(n[:-5] for n in os.listdir(directory)
                  if n.startswith("plant_") and n.endswith(".yaml"))


def plant_row(res, name):
    """One row of the plant-library table: the run file's numbers, or the design's failure
    message (tools/make_results keeps `ptsim run`'s stderr in <name>.err when no file came)."""
    h5 = os.path.join(res.data_dir, name + ".h5")
    err = os.path.join(res.data_dir, name + ".err")
    if not os.path.exists(h5):
        message = ""
        if os.path.exists(err):
            with open(err, encoding="utf-8", errors="replace") as f:
                lines = f.read().strip().splitlines()
            message = lines[-1] if lines else ""
        if not message:
            res.missing.append(f"{name}: no run file and no message")
            return f"| `{name}` | - | - | no data | - | - | - | - | {NOT_EVALUATED} |"
        message = message.split(": design: ", 1)[-1].replace("|", "\\|")  # a table cell
        return (f"| `{name}` | - | - | **design failed** (exit 1): {md_escape_cell(message)} "
                "| - | - | - | - | expected today (scenarios/README.md) |")
    data = res.get(name)
    design = data["design"]
    n, m = design["B"].shape
    with ptsim_files.open_ptsim_file(h5, ptsim_files.RUN_FILE_FORMAT, ptsim_files.RUN_FILE_VERSION,
                                     ("design",)) as f:
        attrs = f["design"].attrs
        cond = float(attrs["cond_X"])  # cond(P_T^-1) = cond(P_T)
        rate = float(attrs.get("settling_rate_error_integrated", attrs["settling_rate_error"]))
    T = data["T"]
    runs = data["runs"]
    errors = [abs(float(r["settling_time"]) - T) / T for r in runs if settled(r)]
    umax = max(float(r["max_abs_u"]) for r in runs)
    unit = data["labels"]["input_units"][0] if m == 1 else ""
    ok = len(errors) == len(runs) and max(errors) <= SETTLING_TOL_REL
    return (f"| `{name}` | {n}, {m} | {len(errors)} of {len(runs)} settled | "
            f"{g(max(errors), 2) if errors else '-'} | {g(umax)}{' ' + unit if unit else ''} | "
            f"{g(cond, 2)} | {g(rate, 2)} | {res.figure_links(name)} | {verdict(ok)} |")


def plant_section(res):
    repository = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
    return [
        "## Plant library",
        "",
        "The plants of `scenarios/plant_*.yaml` under the engine's own design (scenarios/README.md, "
        "plant library): `ptsim run` of each file. *settling error* is \|t_s - T\| / T; "
        "*cond(P_T)* and the *settling-rate error* (the relative error of d\|x\|_d/dt = -1/T "
        "for the gains the simulator integrates) are the design certificate's; the verdict is "
        f"\|t_s - T\| <= {SETTLING_TOL_REL:g} T for every run. A plant whose design fails today "
        "shows the engine's message.",
        "",
        "| scenario | n, m | status | settling error | max \|u\| | cond(P_T) | settling-rate error "
        "| figures | verdict |",
        "|---|---|---|---|---|---|---|---|---|",
        *[plant_row(res, name) for name in plant_library_names(repository)],
        "",
    ]


def accuracy_section(res):
    """The settling-time accuracy study: its figure and the table of tools/accuracy_study.py,
    from the study's sweep files in the data directory (accuracy_study_<plant>.h5)."""
    import accuracy_study
    paths = [os.path.join(res.data_dir, n + ".h5") for n in accuracy_study.STUDIES]
    paths = [p for p in paths if os.path.exists(p)]
    if not paths:
        res.missing.append("accuracy_study: no sweep file (accuracy_study_*.h5)")
        return []
    try:
        table = accuracy_study.table([accuracy_study.plant_study(p) for p in paths])
    except (ptsim_files.BadInput, OSError, KeyError, ValueError) as e:
        res.missing.append(f"accuracy_study: {e}")
        return []
    table = table.rstrip("\n").split("\n")
    figure = os.path.relpath(os.path.join(res.figures_dir, "accuracy_study.png"), res.readme_dir)
    return [
        "## Settling-time accuracy",
        "",
        "`scenarios/accuracy_study_*.yaml` (one `ptsim sweep` per plant; nominal u_ct, "
        "x0 log-uniform 1e-3..1e3, atol 1e-13 as in a user's run, integrator.error_estimate on): "
        "\\|t_s − T\\|/T (T is the exact settling time of the nominal loop) and the per-run "
        "estimate / T against rtol, h and the CVODE steps "
        f"([figure]({figure}); `tools/accuracy_study.py`). A continuous cell pools its three h "
        "cells (h does not act), a sampled cell its eight rtol cells (the plant is advanced "
        "exactly between instants). \"estimate ≥ error\": the estimate bounds \\|t_s − T\\|; "
        "\"estimate ≤ 100× error\": it exceeds it by at most 100× or 1e-13 T. The explicit hold "
        "never reaches the origin (no t_s): its column shows the final residual.",
        "",
        *table,
        "",
    ]


def write_readme(res, out_path, smoke, command):
    claim_rows = []
    for label, make in CLAIMS:
        try:
            claim, scs, measured, criterion, v = make(res)
        except Missing as e:
            claim_rows.append(f"| {label} | `{e}` | - | - | {NOT_EVALUATED} |")
            continue
        sc_text = "<br>".join(f"`{s}`" for s in scs)
        links = " ".join(res.figure_links(s) for s in scs).strip()
        if links:
            sc_text += f"<br>{links}"
        claim_rows.append(f"| {md_escape_cell(claim)} | {sc_text} | {md_escape_cell(measured)} "
                          f"| {md_escape_cell(criterion)} | {v} |")
    engine, created = provenance(res)
    repository = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
    scenarios_link = os.path.relpath(os.path.join(repository, "scenarios", "README.md"),
                                     res.readme_dir)
    lines = [
        "# Results: the paper's Numerical Example (delay-free, input delay, sampled, robustness)",
        "",
        "<!-- Generated by tools/make_results (tools/results_table.py): do not edit by hand. -->",
        "",
        f"Generated by `{command}` with {engine}; runs of {created}."
        + (" **Smoke mode.**" if smoke else ""),
        "Paper: Polyakov & Krstic, section \"Numerical Example\": the harmonic oscillator, "
        "delay-free and with the input delay tau = 0.5 "
        "(A = [[0, 1], [-1, 0]], B = [[0], [1]], T = 1, the paper's gains K0 = (1 0), "
        "G_d = diag(2, 1), X = [[1, -2], [-2, 5.5]], K = (-5.5 -3); "
        f"{gains_text(res)}). Scenarios: "
        f"[scenarios/README.md]({scenarios_link}). Run data: `data/*.h5` (not committed: "
        "regenerate with `bash tools/make_results`); figures: `figures/*.png`.",
        "",
        "## Claims",
        "",
        "Each verdict is computed by `tools/results_table.py` from the numbers in the run files "
        "against the stated criterion.",
        "",
        "| paper's claim | scenario (figures) | measured | criterion | verdict |",
        "|---|---|---|---|---|",
        *claim_rows,
        "",
        "Notes on the numbers:",
        "",
        "* *t_s* is the engine's arrival time at the origin; the *error estimate* is its per-run "
        "estimate of \\|t_s - t_s(exact)\\|: twice the difference to a companion run at rtol/100, "
        "plus the event bound, plus the design's settling-rate error times T "
        "(engine/simulation/settling_error_estimate.hpp); the *event bound* is the bound on "
        "the extrapolation of the arrival event only (engine/simulation/run_result.hpp). It does "
        "not include the integration error of t (about rtol T; default rtol 1e-12), so \\|t_s - T\\| may exceed it; "
        "the criterion above is \\|t_s - T\\| <= 1e-8 T, far stricter than the paper's "
        "sampling period h = 0.01.",
        "* *final residual* is sup \\|x(t)\\|_2 over the last 0.1 time units of the horizon; "
        "*sup after settling* is taken over the stored samples (every 0.001) after t_s.",
        "* Matched perturbation, u_ct, x0 = (0.7, 0): the settling time exceeds T; the paper's "
        "Theorem 2 bounds it by rho T/(rho - 1) when eq. pt_gamma holds, which is sufficient, "
        "not necessary; rho is not computed here.",
        "* Robustness study: final residuals are relative to \\|x0\\|_2 (x0 spans 1e-2 to 1e2); "
        "runs that fail (a solver failure or the step cap; the table's `failed` column counts "
        "them) are left out of the residual statistics. The tv baseline runs at its default "
        "freeze (tv_freeze_fraction 1e-6: its gain grows like T/(T - t) up to 1e-6 T before T), "
        "after which the linear phase solves its loop exactly, also under the sinusoidal "
        "disturbance: a held noise value through that gain moves the state by orders of "
        "magnitude more than under u_ct, which is the paper's point.",
        "* u_fxt coincides with u_ct when \\|x0\\| >= 1 in the design norm "
        "sqrt(x0^T P_T x0) (eq. FxT_hom_control), so identical fxt and ct runs are expected "
        "for such x0.",
        "",
        "## Runs",
        "",
        "| scenario | runs | status | settling time | max final residual | max \\|u\\| | steps "
        "| figures |",
        "|---|---|---|---|---|---|---|---|",
        *scenario_rows(res),
        "",
        *study_section(res),
        *plant_section(res),
        *accuracy_section(res),
    ]
    if res.missing:
        lines += ["## Missing data", ""] + [f"* {m}" for m in res.missing] + [""]
    os.makedirs(os.path.dirname(os.path.abspath(out_path)), exist_ok=True)
    tmp = out_path + ".tmp"
    with open(tmp, "w", encoding="utf-8") as f:
        f.write("\n".join(lines))
    os.replace(tmp, out_path)


def main(argv):
    p = argparse.ArgumentParser(prog="results_table.py", description=__doc__.split("\n\n")[0])
    p.add_argument("--data", required=True, help="directory of the run files <scenario>.h5")
    p.add_argument("--figures", required=True, help="directory of the figures")
    p.add_argument("--out", required=True, help="README.md to write")
    p.add_argument("--smoke", action="store_true", help="mark the README as a smoke run")
    p.add_argument("--command", default="bash tools/make_results",
                   help="the command to name in the README")
    args = p.parse_args(argv)
    res = Results(args.data, args.figures, os.path.dirname(os.path.abspath(args.out)))
    write_readme(res, args.out, args.smoke, args.command)
    print(args.out)
    if res.missing:
        for m in res.missing:
            print(f"results_table.py: missing data: {m}", file=sys.stderr)
        return 1
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
