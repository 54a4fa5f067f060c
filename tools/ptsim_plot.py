#!/usr/bin/python3
"""Plot a ptsim output file: an HDF5 run or sweep file, or a Google Benchmark JSON file.

    /usr/bin/python3 tools/ptsim_plot.py IN [-o DIR] [--pdf]

The kind of IN is detected from its content, not its name (tools/ptsim_files.py reads it):

* a ptsim run file (HDF5, root attribute format = "ptsim run file"; layout in
  engine/io/run_file.hpp): for every run i that kept samples, DIR/<stem>_run<i>.png with
    - the state x_j(t) (an input-delay run: the predictor y_j(t) too; measured values only when
      the scenario has measurement noise and they differ from x) and the control u(t);
    - ||x(t)||_2 and r(t) = ||x/||x0|| ||_d on a log scale, and r(t) on a linear scale;
    - "near the arrival": ||x||_2, r and every |x_j| against t* - t on log-log axes, with
      reference lines of slope lambda for each eigenvalue lambda of G_d (read from /design/Gd:
      |x| ~ (t* - t)^lambda along the eigenvectors, r ~ (t* - t)^1), and u against t* - t on a
      log axis, where its rotation is one fixed angle per decade, with the bound it rotates
      inside as x -> 0 (u_ct, u_fxt: c sqrt(K_T P_T^{-1} K_T^T) from /design; control_limit).
      t* is the run's settling time when it settled (the instant the state reaches the origin),
      else T. The time axis runs to the right (t* - t decreasing);
    - for a sampled-data run (scenario sampling.scheme explicit_hold or consistent), instead of
      the log-log panel, ||x_k||/||x0|| at every sampling instant t_k = k h, the landing (the
      engine's settling time) marked and the first instant with x_k exactly 0 named;
    - the run's statistics.
  State and input names and units come from the file's attributes state_names, state_units,
  input_names, input_units (of /design or of a /plant group), else x_1..x_n and u_1..u_m.
  With more than one run, also DIR/<stem>_summary.png: settling time, |t_s - T| and max |u| per
  run against ||x0||_2.
* a ptsim sweep file (root attribute format = "ptsim sweep file"): tools/sweep_plots.py draws
  its figures.
* a Google Benchmark JSON file holding BM_SettlingAccuracyVsRtol/<k> benchmarks
  (build/bench/ptsim_bench --benchmark_filter=SettlingAccuracy --benchmark_format=json):
  DIR/<stem>_rtol.png with the settling-time and trajectory errors against rtol (log-log) and the
  cost (steps, right-hand-side evaluations, CPU time) against rtol.

<stem> is the file name of IN without its extension; DIR defaults to the directory of IN. With
--pdf every figure is also written as a PDF. Each written file is printed on its own line.

Log axes: exact zeros (x = 0 after the arrival) and, in a sampled-data run, values more than
LOG_AXIS_DECADES decades below the largest one (round-off after the landing; the number and its
reason are in tools/ptsim_files.py) are drawn on a grey floor line, so that the arrival is
visible and the transient keeps its room. Markers: T is a dotted black line on top of the
settling time's wide translucent red band (both stay visible when they coincide), exits from
the origin are dashed purple; no state or input line uses these colours. Legends sit outside
the axes; log-axis tick labels are decades only.

The script only reads and draws what the engine wrote: it computes no dynamics (the slopes are
the eigenvalues of the file's G_d, the control bound comes from the file's K_T and P_T).

Exit codes (those of ptsim): 0 success, 1 failure while plotting, 2 bad input (missing,
unreadable or unrecognised file).
"""

import argparse
import json
import math
import os
import sys

sys.dont_write_bytecode = True  # keep tools/ free of __pycache__
sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
import ptsim_files as pf  # noqa: E402  (readers, format checks, style)
from ptsim_files import BadInput  # noqa: E402,F401  (re-exported for the tools' callers)

BENCH_ACCURACY_PREFIX = "BM_SettlingAccuracyVsRtol/"
# An output sample is "at" the sampling instant k h if it is within this fraction of h of it
# (the output grid holds k h exactly when h is a multiple of the output period: rounding only).
INSTANT_MATCH = 1e-9


# --------------------------------------------------------------------------------------------
# Reading
# --------------------------------------------------------------------------------------------


def read_run_file(path):
    """tools/ptsim_files.py's reader (kept here for the callers of this script)."""
    return pf.read_run_file(path)


def read_benchmark_json(path):
    """Reads the BM_SettlingAccuracyVsRtol rows of a Google Benchmark JSON file."""
    try:
        with open(path, "r", encoding="utf-8") as f:
            doc = json.load(f)
    except (OSError, UnicodeDecodeError) as e:
        raise BadInput(f"{path}: cannot read: {e}") from e
    except json.JSONDecodeError as e:
        raise BadInput(f"{path}: not valid JSON ({e}); expected a Google Benchmark JSON file "
                       "or a ptsim run file") from e
    if not isinstance(doc, dict) or not isinstance(doc.get("benchmarks"), list):
        raise BadInput(f"{path}: JSON without a \"benchmarks\" list: not a Google Benchmark "
                       "JSON file")
    rows = []
    for b in doc["benchmarks"]:
        if not isinstance(b, dict) or not str(b.get("name", "")).startswith(BENCH_ACCURACY_PREFIX):
            continue
        if b.get("run_type", "iteration") != "iteration":
            continue  # aggregates (mean, median, stddev) of --benchmark_repetitions
        missing = [k for k in ("rtol", "settling_error", "trajectory_error", "steps",
                               "rhs_evals", "cpu_time") if k not in b]
        if missing:
            raise BadInput(f"{path}: benchmark {b['name']} lacks {', '.join(missing)}")
        rows.append(b)
    if not rows:
        raise BadInput(f"{path}: no {BENCH_ACCURACY_PREFIX}<k> benchmarks (run ptsim_bench "
                       "with --benchmark_filter=SettlingAccuracy --benchmark_format=json)")
    rows.sort(key=lambda b: -float(b["rtol"]))
    return {"path": path, "rows": rows, "context": doc.get("context", {})}


# --------------------------------------------------------------------------------------------
# Labels and markers
# --------------------------------------------------------------------------------------------


def _fmt_vector(v):
    return "(" + ", ".join(f"{float(c):.6g}" for c in v) + ")"


def _math_name(name):
    """x_1 -> $x_{1}$ (the default names); a name from the file is shown as written."""
    head, sep, tail = name.partition("_")
    if sep and tail.isdigit() and head in ("x", "u", "y"):
        return f"${head}_{{{tail}}}$"
    return name


def state_label(data, j, prefix=""):
    """"$x_{1}$" or "position q [m]" for state j (prefix: e.g. "measured ")."""
    labels = data["labels"]
    unit = labels["state_units"][j]
    return prefix + _math_name(labels["state_names"][j]) + (f" [{unit}]" if unit else "")


def input_label(data, j):
    labels = data["labels"]
    unit = labels["input_units"][j]
    return _math_name(labels["input_names"][j]) + (f" [{unit}]" if unit else "")


def arrival_instant(data, run):
    """t*: the settling time when the run settled, else T (None if neither is finite)."""
    if run.get("status") == "settled" and pf.finite(run.get("settling_time")):
        return float(run["settling_time"]), "t_s"
    if pf.finite(data["T"]):
        return float(data["T"]), "T"
    return None, None


def mark_times(ax, run, T, label=True):
    """Vertical lines: the settling time (a wide translucent band) under the prescribed time T
    (dotted, on top), every exit from the origin (dashed)."""
    if run.get("status") == "settled" and pf.finite(run.get("settling_time")):
        ts = float(run["settling_time"])
        ax.axvline(ts, color=pf.SETTLING_COLOUR, lw=5, alpha=0.35, zorder=1,
                   label=f"settling time {ts:.12g}" if label else None)
    if pf.finite(T):
        ax.axvline(T, color=pf.T_COLOUR, ls=":", lw=1.2, zorder=5,
                   label=f"T = {T:g}" if label else None)
    exits = run.get("exit_times")
    for k, te in enumerate([] if exits is None else list(exits)):
        ax.axvline(float(te), color=pf.EXIT_COLOUR, ls="--", lw=0.8,
                   label="exit from 0" if (label and k == 0) else None)


def run_title(data, run):
    status = run.get("status", "?")
    text = f"{data['name']} - run {run['index']}: x0 = {_fmt_vector(run.get('x0', []))}, {status}"
    if status == "settled" and pf.finite(run.get("settling_time")):
        text += f", settling time = {float(run['settling_time']):.12g}"
        if pf.finite(run.get("settling_time_error_estimate")):
            text += f" (error estimate {float(run['settling_time_error_estimate']):.1e})"
        elif pf.finite(run.get("settling_time_error_bound")):
            text += f" (event bound {float(run['settling_time_error_bound']):.1e})"
    elif pf.finite(run.get("final_residual")):
        text += f", final residual = {float(run['final_residual']):.3e}"
    return text


def has_noise(data):
    """Whether the scenario measures x with noise (noise.kind other than none, or an
    initial_offset): only then are measured values drawn."""
    kind = pf.scenario_value(data["yaml"], "noise.kind")
    offset = pf.scenario_value(data["yaml"], "noise.initial_offset")
    return (kind is not None and kind != "none") or offset is not None


def gd_eigenvalues(data):
    """The distinct real parts of the eigenvalues of /design/Gd, ascending (empty without Gd)."""
    import numpy as np

    Gd = data["design"].get("Gd")
    if Gd is None or Gd.ndim != 2 or Gd.shape[0] != Gd.shape[1] or not Gd.size:
        return []
    values = sorted(float(v) for v in np.linalg.eigvals(Gd).real)
    distinct = []
    for v in values:
        if not distinct or abs(v - distinct[-1]) > 1e-9 * max(1.0, abs(v)):
            distinct.append(v)
    return distinct


# --------------------------------------------------------------------------------------------
# Run file: one panel per function
# --------------------------------------------------------------------------------------------


def panel_state(ax, data, run, T):
    x, xm, t = run["x"], run["x_measured"], run["t"]
    measured = has_noise(data) and xm is not None and xm.shape == x.shape
    for j in range(x.shape[1]):
        colour, ls = pf.line_style(j)
        ax.plot(t, x[:, j], lw=1.2, color=colour, ls=ls, label=state_label(data, j))
        if measured and not (xm[:, j] == x[:, j]).all():
            ax.plot(t, xm[:, j], lw=0.5, alpha=0.5, color=colour,
                    label=state_label(data, j, "measured "))
        # An input-delay run also holds the predictor y (= x(t + tau) in the nominal loop).
        y = run.get("y")
        if y is not None and y.shape == x.shape:
            ax.plot(t, y[:, j], lw=1.0, ls=(0, (1, 1)), color=colour,
                    label="predictor of " + state_label(data, j))
    mark_times(ax, run, T)
    ax.set_title("state")
    ax.set_xlabel("t")
    ax.set_ylabel("x(t)")
    ax.grid(alpha=0.3)
    pf.legend_outside(ax)


def panel_control(ax, data, run, T):
    u, t = run["u"], run["t"]
    for j in range(u.shape[1]):
        colour, ls = pf.line_style(j)
        ax.plot(t, u[:, j], lw=1.0, color=colour, ls=ls, label=input_label(data, j))
    mark_times(ax, run, T, label=False)
    ax.set_title("control")
    ax.set_xlabel("t")
    ax.set_ylabel("u(t)")
    ax.grid(alpha=0.3)
    pf.legend_outside(ax)


def panel_norms_log(ax, run, T, sampled):
    """||x(t)||_2 and r(t) on one log axis, against t (a sampled-data run's floor clipped)."""
    import numpy as np

    norm = pf.row_norms(run["x"])
    floor = pf.log_floor(np.concatenate([norm, run["r"]]), clip=sampled)
    pf.plot_log_with_floor(ax, run["t"], norm, floor, "$\\Vert x(t)\\Vert_2$", pf.NORM_COLOUR)
    pf.plot_log_with_floor(ax, run["t"], run["r"], floor, "r(t)", pf.R_COLOUR, ls="--",
                           zero_label=False)
    ax.set_yscale("log")
    mark_times(ax, run, T, label=False)
    ax.set_title("$\\Vert x\\Vert_2$ and $r = \\Vert x/\\Vert x_0\\Vert\\,\\Vert_d$ (log scale)")
    ax.set_xlabel("t")
    ax.grid(alpha=0.3, which="both")
    ax.set_ylim(bottom=floor / 3)
    pf.tidy_log_axis(ax, "y")
    pf.legend_outside(ax)


def panel_r_linear(ax, run, T):
    ax.plot(run["t"], run["r"], color=pf.R_COLOUR, lw=1.2, label="r(t)")
    mark_times(ax, run, T, label=False)
    ax.set_title("$r(t)$ (linear scale)")
    ax.set_xlabel("t")
    ax.set_ylabel("r(t)")
    ax.set_ylim(bottom=0)
    ax.grid(alpha=0.3)


def _before_arrival(run, t_star):
    """The samples before the arrival: t < t* and x not exactly 0 (the engine holds x = 0 from
    its arrival event on, which lies up to the event bound before t_s), and s = t* - t > 0."""
    import numpy as np

    t = run["t"]
    mask = (t < t_star) & np.any(run["x"] != 0, axis=1)
    return mask, t_star - t[mask]


def _zero_note(ax, run):
    """A legend entry counting the samples at which x is exactly 0 (a log axis cannot show
    them: they are the arrival)."""
    import numpy as np

    zero = ~np.any(run["x"] != 0, axis=1)
    if zero.any():
        ax.plot([], [], " ", label=f"x = 0 exactly at {int(zero.sum())} of the {len(zero)} "
                f"samples, the first at t = {float(run['t'][zero][0]):.12g}")


def panel_near_arrival(ax, data, run, t_star, name):
    """||x||_2, r and every |x_j| against t* - t on log-log axes, with the slopes of G_d."""
    import numpy as np

    mask, s = _before_arrival(run, t_star)
    x = run["x"][mask]
    norm = pf.row_norms(x)
    curves = [(norm, "$\\Vert x\\Vert_2$", pf.NORM_COLOUR, "-", 2.2),
              (run["r"][mask], "r", pf.R_COLOUR, "--", 2.2)]
    for j in range(x.shape[1]):
        colour, ls = pf.line_style(j)
        curves.append((np.abs(x[:, j]), "|" + state_label(data, j) + "|", colour, ls, 1.0))
    every = np.concatenate([c[0] for c in curves]) if len(s) else np.zeros(0)
    top = float(np.nanmax(every)) if every.size and np.isfinite(every).any() else 1.0
    floor = pf.log_floor(every)
    for y, label, colour, ls, lw in curves:
        pf.plot_log_with_floor(ax, s, y, floor, label, colour, ls=ls, lw=lw,
                               zero_label=label == curves[0][1])
    # Reference slopes: c s^lambda through (s_max, 2 ||x(s_max)||_2), one per eigenvalue of G_d.
    positive = (s > 0) & (norm > 0)
    if positive.any():
        s_ref = float(s[positive].max())
        y_ref = 2.0 * float(norm[positive][np.argmax(s[positive])])
        s_line = np.logspace(math.log10(max(float(s[positive].min()), floor)),
                             math.log10(s_ref), 50)
        for k, lam in enumerate(gd_eigenvalues(data)):
            ax.plot(s_line, y_ref * (s_line / s_ref) ** lam, color=pf.ZERO_COLOUR,
                    ls=pf.LINE_STYLES[1 + k % 3], lw=0.9,
                    label=f"slope {lam:g} (eigenvalue of $G_d$)")
    ax.set_xscale("log")
    ax.set_yscale("log")
    if len(s):
        ax.set_xlim(float(s.max()) * 1.5, float(s[s > 0].min()) / 1.5)  # time runs to the right
    ax.set_ylim(floor / 3, top * 10)
    ax.set_title(f"near the arrival: magnitudes against {name} - t (log-log)")
    ax.set_xlabel(f"{name} - t  ({name} = {t_star:.12g}; time runs to the right)")
    ax.grid(alpha=0.3, which="both")
    pf.tidy_log_axis(ax, "x")
    pf.tidy_log_axis(ax, "y")
    _zero_note(ax, run)
    pf.legend_outside(ax)


def control_limit(data, run):
    """The bound of u_j as x -> 0, or None: u = K0 x + c K_T z with z^T P_T z = 1 (eq.
    PT_hom_control: z = d(-ln r) x/c has unit homogeneous norm) and K0 x -> 0, so
    |u_j| tends to at most c sqrt((K_T P_T^{-1} K_T^T)_jj), c = sqrt(x0^T P_T x0) for u_ct and
    max(c, 1) for u_fxt (eq. FxT_hom_control). None for other controllers, without KT and PT in
    /design, for sampled-data runs (a held or discretized control) and input-delay runs (the
    feedback acts on the predictor y), or with an initial measurement offset (c is then taken
    at x0 + q0, which the file does not store)."""
    import numpy as np

    kind = pf.scenario_value(data["yaml"], "controller.kind") or "ct"
    KT, PT = data["design"].get("KT"), data["design"].get("PT")
    x0 = np.asarray(run.get("x0", []), dtype=float)
    delayed = pf.scenario_number(data["yaml"], "delay.tau", 0.0) > 0  # u acts on y, not x
    if kind not in ("ct", "fxt") or KT is None or PT is None or x0.shape != (PT.shape[0],) \
            or data["sampling"] is not None or delayed \
            or pf.scenario_value(data["yaml"], "noise.initial_offset") is not None:
        return None
    c = math.sqrt(float(x0 @ PT @ x0))
    if kind == "fxt":
        c = max(c, 1.0)
    return c * np.sqrt(np.diag(KT @ np.linalg.solve(PT, KT.T)))


def panel_control_near_arrival(ax, data, run, t_star, name):
    """u against t* - t on a log axis: the rotation of u, one fixed angle per decade, inside
    its limit +-c sqrt((K_T P_T^{-1} K_T^T)_jj) (control_limit)."""
    mask, s = _before_arrival(run, t_star)
    u = run["u"][mask]
    limit = control_limit(data, run)
    for j in range(u.shape[1]):
        colour, ls = pf.line_style(j)
        ax.plot(s, u[:, j], lw=1.0, color=colour, ls=ls, marker=".", ms=2,
                label=input_label(data, j))
        if limit is not None:
            for sign in (1, -1):
                ax.axhline(sign * limit[j], color=colour, lw=0.8, ls=(0, (4, 4)), alpha=0.7,
                           label=(f"bound of |{input_label(data, j)}| as x -> 0: "
                                  f"{limit[j]:.4g}") if sign == 1 else None)
    ax.set_xscale("log")
    if len(s):
        ax.set_xlim(float(s.max()) * 1.5, float(s[s > 0].min()) / 1.5)
    ax.set_title(f"control near the arrival, against log({name} - t)")
    ax.set_xlabel(f"{name} - t  (log scale; time runs to the right)")
    ax.set_ylabel("u")
    ax.grid(alpha=0.3, which="both")
    pf.tidy_log_axis(ax, "x")
    pf.legend_outside(ax)


def sampling_instants(run, period):
    """(indices of the output samples at t_k = k h, t_k): the samples within INSTANT_MATCH h of
    a multiple of h."""
    import numpy as np

    t = run["t"]
    k = np.rint(t / period)
    at = np.abs(t - k * period) <= INSTANT_MATCH * period
    return np.flatnonzero(at), t[at]


def panel_sampled_instants(ax, data, run, T):
    """||x_k||/||x0||_2 at the sampling instants t_k = k h, the landing on the origin marked."""
    import numpy as np

    h = float(data["sampling"]["period"])
    idx, tk = sampling_instants(run, h)
    x0 = float(np.linalg.norm(np.asarray(run.get("x0", [np.nan]), dtype=float)))
    rel = pf.row_norms(run["x"][idx]) / x0 if x0 > 0 else np.full(len(idx), np.nan)
    floor = pf.log_floor(rel, clip=True,
                         top=max(1.0, float(np.nanmax(rel)) if len(rel) else 1.0))
    shown = rel >= floor
    ax.semilogy(tk[shown], rel[shown], "o", ms=3, color=pf.NORM_COLOUR,
                label="$\\Vert x_k\\Vert_2/\\Vert x_0\\Vert_2$ at $t_k = k h$")
    low = np.isfinite(rel) & ~shown
    if low.any():
        ax.semilogy(tk[low], np.full(low.sum(), floor), "v", ms=3, color=pf.ZERO_COLOUR,
                    label=f"exactly 0 or < {floor:.0e} (drawn at {floor:.0e})")
    # The landing: the engine's settling time (the instant at which ||x_k|| reaches round-off
    # relative to ||x0||); the first instant with x_k exactly 0 may come later.
    if run.get("status") == "settled" and pf.finite(run.get("settling_time")):
        t_land = float(run["settling_time"])
        ax.axvline(t_land, color=pf.SETTLING_COLOUR, lw=5, alpha=0.35, zorder=1,
                   label=f"lands at t_s = {t_land:.12g} (k = {t_land / h:.6g})")
    zero = np.flatnonzero(rel == 0)
    if len(zero):
        ax.plot([], [], " ", label=f"x_k exactly 0 from t_k = {float(tk[zero[0]]):.12g} "
                f"(k = {int(round(float(tk[zero[0]]) / h))}) on")
    if pf.finite(T):
        ax.axvline(T, color=pf.T_COLOUR, ls=":", lw=1.2, zorder=5, label=f"T = {T:g}")
    ax.set_title(f"sampled-data run: the state at each sampling instant (h = {h:g})")
    ax.set_xlabel("t")
    ax.set_ylim(floor / 3, max(1.0, float(np.nanmax(rel)) if len(rel) else 1.0) * 3)
    ax.grid(alpha=0.3, which="both")
    pf.tidy_log_axis(ax, "y")
    pf.legend_outside(ax)


def panel_statistics(ax, run, T):
    """The run's attributes as text, in two columns."""

    def num(name, fmt):
        value = run.get(name)
        return format(float(value), fmt) if pf.finite(value) else "-"

    def arr(name, fmt=".9g"):
        values = run.get(name)
        if values is None or len(values) == 0:
            return "none"
        return ", ".join(format(float(v), fmt) if pf.finite(v) else "NaN" for v in values)

    eps = run.get("epsilons")
    eps_lines = []
    if eps is not None:
        for e, te in zip(eps, run.get("epsilon_settling_times", [])):
            eps_lines.append(f"  r <= {float(e):.0e} from t = "
                             f"{format(float(te), '.9g') if pf.finite(te) else 'never'}")
    left = [
        f"status: {run.get('status', '?')}",
        f"prescribed time T: {T:g}",
        f"settling time: {num('settling_time', '.12g')}",
        f"  error estimate: {num('settling_time_error_estimate', '.1e')}",
        f"  event error bound: {num('settling_time_error_bound', '.1e')}",
        f"arrival times: {arr('arrival_times')}",
        f"exit times: {arr('exit_times')}",
    ]
    right = [
        "epsilon-settling times:",
        *eps_lines,
        f"final residual: {num('final_residual', '.3e')}",
        f"max |u|: {num('max_abs_u', '.6g')}",
        f"steps: {run.get('steps', '-')}, rhs evaluations: {run.get('rhs_evaluations', '-')}",
        f"events: {run.get('events', '-')}, reinitializations: "
        f"{run.get('reinitializations', '-')}",
    ]
    if run.get("message"):
        left.append(f"message: {run['message']}")
    ax.axis("off")
    for x, lines in ((0.0, left), (0.5, right)):
        ax.text(x, 1.0, "\n".join(lines), va="top", ha="left", family="monospace", fontsize=8,
                transform=ax.transAxes)


def figure_run(data, run):
    import matplotlib.pyplot as plt

    T = data["T"]
    fig = plt.figure(figsize=(15, 15), constrained_layout=True)
    grid = fig.add_gridspec(4, 2, height_ratios=[1, 1, 1.25, 0.45])
    axes = {name: fig.add_subplot(grid[r, c]) for name, (r, c) in
            (("state", (0, 0)), ("control", (0, 1)), ("norms", (1, 0)), ("r", (1, 1)),
             ("near", (2, 0)), ("u_near", (2, 1)))}
    panel_state(axes["state"], data, run, T)
    panel_control(axes["control"], data, run, T)
    panel_norms_log(axes["norms"], run, T, sampled=data["sampling"] is not None)
    panel_r_linear(axes["r"], run, T)
    for name in ("state", "control", "norms", "r"):
        axes[name].set_xlim(run["t"][0], run["t"][-1])
    t_star, star_name = arrival_instant(data, run)
    if data["sampling"] is not None:
        panel_sampled_instants(axes["near"], data, run, T)
        axes["near"].set_xlim(run["t"][0], run["t"][-1])
    elif t_star is not None:
        panel_near_arrival(axes["near"], data, run, t_star, star_name)
    if t_star is not None:
        panel_control_near_arrival(axes["u_near"], data, run, t_star, star_name)
    panel_statistics(fig.add_subplot(grid[3, :]), run, T)
    fig.suptitle(run_title(data, run), fontsize=10)
    return fig


def figure_summary(data):
    """Settling time, |t_s - T| and max |u| per run against ||x0||_2."""
    import matplotlib.pyplot as plt
    import numpy as np

    T = data["T"]
    runs = data["runs"]
    norm0 = np.array([float(np.linalg.norm(r.get("x0", [np.nan]))) for r in runs])
    settled = np.array([r.get("status") == "settled" and pf.finite(r.get("settling_time"))
                        for r in runs])
    ts = np.array([float(r["settling_time"]) if s else np.nan for r, s in zip(runs, settled)])
    bound = np.array([float(r.get("settling_time_error_bound", np.nan)) if s else np.nan
                      for r, s in zip(runs, settled)])
    umax = np.array([float(r.get("max_abs_u", np.nan)) for r in runs])

    fig, axes = plt.subplots(1, 3, figsize=(17, 4.8), constrained_layout=True)
    ax = axes[0]
    ax.semilogx(norm0[settled], ts[settled], "o", color=pf.LINE_COLOURS[0], label="settled")
    if (~settled).any():
        ax.semilogx(norm0[~settled], np.full((~settled).sum(), T if pf.finite(T) else 1.0), "x",
                    color="k", ms=9, label="not settled (drawn at T)")
    if pf.finite(T):
        ax.axhline(T, color=pf.T_COLOUR, ls=":", lw=1.0, label=f"T = {T:g}")
    ax.set_title("settling time per run")
    ax.set_xlabel("$\\Vert x_0\\Vert _2$")
    ax.set_ylabel("settling time")
    ax.ticklabel_format(axis="y", useOffset=False)
    ax.grid(alpha=0.3, which="both")
    pf.tidy_log_axis(ax, "x")
    pf.legend_outside(ax)

    ax = axes[1]
    err = np.abs(ts - T)
    shown = settled & (err > 0)
    if shown.any():
        ax.loglog(norm0[shown], err[shown], "o", color=pf.LINE_COLOURS[0], label="$|t_s - T|$")
    exact = settled & (err == 0)
    if exact.any():
        ax.loglog(norm0[exact], np.full(exact.sum(), 1e-16), "v", color=pf.ZERO_COLOUR,
                  label="$t_s = T$ exactly (drawn at 1e-16)")
    b = settled & (bound > 0)
    if b.any():
        ax.loglog(norm0[b], bound[b], "_", color="k", ms=12, label="event error bound")
    ax.set_xscale("log")
    ax.set_yscale("log")
    ax.set_title("$|t_s - T|$ per run")
    ax.set_xlabel("$\\Vert x_0\\Vert _2$")
    ax.set_ylabel("$|t_s - T|$")
    ax.grid(alpha=0.3, which="both")
    pf.tidy_log_axis(ax, "x")
    pf.tidy_log_axis(ax, "y")
    pf.legend_outside(ax)

    ax = axes[2]
    ok = umax > 0
    ax.loglog(norm0[ok], umax[ok], "s", color=pf.LINE_COLOURS[0])
    ax.set_xscale("log")
    ax.set_yscale("log")
    ax.set_title("max |u| per run")
    ax.set_xlabel("$\\Vert x_0\\Vert _2$")
    ax.set_ylabel("max |u(t)|")
    ax.grid(alpha=0.3, which="both")
    pf.tidy_log_axis(ax, "x")
    pf.tidy_log_axis(ax, "y")

    n_settled = int(settled.sum())
    fig.suptitle(f"{data['name']}: {len(runs)} runs, {n_settled} settled", fontsize=10)
    return fig


def plot_run_file(path, out_dir, pdf):
    data = pf.read_run_file(path)
    stem = os.path.splitext(os.path.basename(path))[0]
    written = []
    if not data["runs"]:
        print(f"{path}: no runs", file=sys.stderr)
    without_samples = []
    for run in data["runs"]:
        if run["t"] is None or len(run["t"]) == 0:
            without_samples.append(str(run["index"]))
            continue
        written += pf.save(figure_run(data, run), out_dir, f"{stem}_run{run['index']}", pdf)
    if without_samples:
        print(f"{path}: {len(without_samples)} run(s) without samples (keep_samples: false), "
              f"no time-series figure: {' '.join(without_samples)}", file=sys.stderr)
    if len(data["runs"]) > 1:
        written += pf.save(figure_summary(data), out_dir, f"{stem}_summary", pdf)
    return written


# --------------------------------------------------------------------------------------------
# Benchmark JSON
# --------------------------------------------------------------------------------------------


def _column(rows, key):
    import numpy as np

    return np.array([float(r[key]) for r in rows])


def panel_rtol_accuracy(ax, rows):
    """Settling-time error |t_s - T|/T and trajectory error against rtol, log-log."""
    import numpy as np

    rtol = _column(rows, "rtol")
    for key, label, marker in (("settling_error", "settling-time error $|t_s - T|/T$", "o"),
                               ("trajectory_error", "trajectory error (vs closed form)", "s")):
        y = _column(rows, key)
        ax.loglog(rtol[y > 0], y[y > 0], marker + "-", label=label)
        if (y == 0).any():
            ax.loglog(rtol[y == 0], np.full((y == 0).sum(), 1e-17), "v", color=pf.ZERO_COLOUR,
                      label=f"{key} = 0 (drawn at 1e-17)")
    ax.loglog(rtol, rtol, "k:", lw=0.8, label="error = rtol")
    ax.set_title("accuracy against rtol")
    ax.set_xlabel("rtol")
    ax.set_ylabel("error")
    ax.invert_xaxis()
    ax.grid(alpha=0.3, which="both")
    ax.legend(fontsize=8)


def panel_rtol_cost(ax, rows):
    """Steps and right-hand-side evaluations (left axis), CPU time per run (right axis)."""
    rtol = _column(rows, "rtol")
    ax.semilogx(rtol, _column(rows, "steps"), "o-", label="steps")
    ax.semilogx(rtol, _column(rows, "rhs_evals"), "s-", label="rhs evaluations")
    ax.set_xlabel("rtol")
    ax.set_ylabel("count per run")
    ax.invert_xaxis()
    ax.grid(alpha=0.3, which="both")
    unit = rows[0].get("time_unit", "ns")
    twin = ax.twinx()
    twin.semilogx(rtol, _column(rows, "cpu_time"), "^--", color="tab:red",
                  label=f"CPU time ({unit})")
    twin.set_ylabel(f"CPU time per run ({unit})")
    twin.set_ylim(bottom=0)
    ax.set_ylim(bottom=0)
    lines = ax.get_legend_handles_labels()
    lines2 = twin.get_legend_handles_labels()
    ax.legend(lines[0] + lines2[0], lines[1] + lines2[1], fontsize=8, loc="upper left")
    ax.set_title("cost against rtol")


def figure_benchmark(bench):
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(1, 2, figsize=(12, 4.5), constrained_layout=True)
    panel_rtol_accuracy(axes[0], bench["rows"])
    panel_rtol_cost(axes[1], bench["rows"])
    ctx = bench["context"]
    fig.suptitle(f"BM_SettlingAccuracyVsRtol ({os.path.basename(bench['path'])}; "
                 f"{ctx.get('date', '')}, {ctx.get('num_cpus', '?')} CPUs)", fontsize=10)
    return fig


def plot_benchmark_json(path, out_dir, pdf):
    bench = read_benchmark_json(path)
    stem = os.path.splitext(os.path.basename(path))[0]
    return pf.save(figure_benchmark(bench), out_dir, f"{stem}_rtol", pdf)


# --------------------------------------------------------------------------------------------


def parse_args(argv):
    parser = argparse.ArgumentParser(
        prog="ptsim_plot.py",
        description="Plot a ptsim HDF5 run file (one PNG per run, a summary for several runs), "
                    "a sweep file, or a Google Benchmark JSON file of BM_SettlingAccuracyVsRtol.")
    parser.add_argument("input", metavar="IN", help="run or sweep file (.h5), or benchmark JSON")
    parser.add_argument("-o", "--output-dir", metavar="DIR",
                        help="directory for the figures (created; default: the directory of IN)")
    parser.add_argument("--pdf", action="store_true", help="also write every figure as PDF")
    return parser.parse_args(argv)


def main(argv):
    try:
        args = parse_args(argv)
    except SystemExit as e:  # argparse: 0 for --help, 2 for usage errors
        return int(e.code or 0)
    try:
        try:
            import matplotlib
            matplotlib.use("Agg")
            import numpy  # noqa: F401
            import h5py  # noqa: F401
        except ImportError as e:
            print(f"ptsim_plot.py: {e}: run with /usr/bin/python3 (numpy, h5py, matplotlib)",
                  file=sys.stderr)
            return pf.EXIT_FAILURE
        kind = pf.file_kind(args.input)
        out_dir = args.output_dir or os.path.dirname(os.path.abspath(args.input))
        try:
            os.makedirs(out_dir, exist_ok=True)
        except OSError as e:
            raise BadInput(f"{out_dir}: cannot create the output directory: {e.strerror}") from e
        if kind == "sweep_file":
            import sweep_plots  # tools/sweep_plots.py: the figures of a `ptsim sweep` file
            sweep_plots.plot_sweep(args.input, out_dir, pdf=args.pdf)
        elif kind == "run_file":
            plot_run_file(args.input, out_dir, args.pdf)
        else:
            plot_benchmark_json(args.input, out_dir, args.pdf)
    except BadInput as e:
        print(f"ptsim_plot.py: {e}", file=sys.stderr)
        return pf.EXIT_BAD_INPUT
    except Exception as e:  # pylint: disable=broad-except
        print(f"ptsim_plot.py: {args.input}: failed: {type(e).__name__}: {e}", file=sys.stderr)
        return pf.EXIT_FAILURE
    return pf.EXIT_SUCCESS


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
