#!/usr/bin/python3
"""Plot a ptsim output file: an HDF5 run or sweep file, or a Google Benchmark JSON file.

    /usr/bin/python3 tools/ptsim_plot.py IN [-o DIR] [--pdf]

The kind of IN is detected from its content, not its name:

* a ptsim run file (HDF5, root attribute format = "ptsim run file"; layout in
  engine/io/run_file.hpp): for every run i that kept samples, DIR/<stem>_run<i>.png with the
  state x_j(t) (and, for an input-delay run, the predictor y_j(t) dashed), the control u(t), ||x(t)||_2 on a log scale, r(t) = ||x/||x0|| ||_d on linear and
  log scales and the run's statistics; the settling time is a vertical line when the run settled.
  With more than one run, also DIR/<stem>_summary.png: settling time, |t_s - T| and max |u| per
  run against ||x0||_2 (log x-axis).
* a ptsim sweep file (root attribute format = "ptsim sweep file"; layout in
  engine/io/sweep_file.hpp): tools/sweep_plots.py draws the settling-time histograms and ECDFs
  per cell, the final residual against the noise amplitude per controller and the per-cell
  settled / not settled / failed counts (DIR/<stem>_settling_histograms.png, _settling_ecdf.png,
  _residual_vs_noise.png, _failures.png).
* a Google Benchmark JSON file holding BM_SettlingAccuracyVsRtol/<k> benchmarks
  (build/bench/ptsim_bench --benchmark_filter=SettlingAccuracy --benchmark_format=json):
  DIR/<stem>_rtol.png with the settling-time and trajectory errors against rtol (log-log) and the
  cost (steps, right-hand-side evaluations, CPU time) against rtol.

<stem> is the file name of IN without its extension; DIR defaults to the directory of IN. With
--pdf every figure is also written as a PDF. Each written file is printed on its own line.

The script only reads and draws what the engine wrote: it computes no dynamics. Exact zeros on a
log axis (x = 0 after arrival at the origin) are drawn on a floor line one decade below the
smallest positive value, in a distinct colour, so that the arrival is visible.

Exit codes (those of ptsim): 0 success, 1 failure while plotting, 2 bad input (missing,
unreadable or unrecognised file).
"""

import argparse
import json
import math
import os
import re
import sys

EXIT_SUCCESS = 0
EXIT_FAILURE = 1
EXIT_BAD_INPUT = 2

RUN_FILE_FORMAT = "ptsim run file"
RUN_FILE_VERSION = 1
HDF5_SIGNATURE = b"\x89HDF\r\n\x1a\n"
BENCH_ACCURACY_PREFIX = "BM_SettlingAccuracyVsRtol/"
DPI = 100
ZERO_COLOUR = "tab:gray"
SETTLING_COLOUR = "tab:red"


class BadInput(Exception):
    """The input cannot be plotted: missing, unreadable or of an unknown kind (exit code 2)."""


# --------------------------------------------------------------------------------------------
# Input detection and reading
# --------------------------------------------------------------------------------------------


def detect_kind(path):
    """Returns "run_file" or "benchmark_json"; raises BadInput otherwise."""
    if not os.path.exists(path):
        raise BadInput(f"{path}: no such file")
    if not os.path.isfile(path):
        raise BadInput(f"{path}: not a regular file")
    try:
        with open(path, "rb") as f:
            head = f.read(8)
    except OSError as e:
        raise BadInput(f"{path}: cannot open: {e.strerror}") from e
    if head == HDF5_SIGNATURE:
        return "run_file"
    if head.lstrip()[:1] in (b"{", b"["):
        return "benchmark_json"
    raise BadInput(f"{path}: unrecognised file: neither an HDF5 ptsim run file nor a Google "
                   "Benchmark JSON file")


def _decode(value):
    if isinstance(value, bytes):
        return value.decode("utf-8", "replace")
    return value


def _attr(attrs, name, default=None):
    return _decode(attrs[name]) if name in attrs else default


def read_run_file(path):
    """Reads a ptsim run file into plain Python/numpy objects (see engine/io/run_file.hpp)."""
    import h5py
    import numpy as np

    try:
        f = h5py.File(path, "r")
    except OSError as e:
        raise BadInput(f"{path}: cannot read as HDF5: {e}") from e
    with f:
        fmt = _attr(f.attrs, "format")
        if fmt != RUN_FILE_FORMAT:
            raise BadInput(f"{path}: an HDF5 file but not a ptsim run file (root attribute "
                           f"format = {fmt!r}, expected {RUN_FILE_FORMAT!r})")
        version = int(_attr(f.attrs, "format_version", -1))
        if version != RUN_FILE_VERSION:
            raise BadInput(f"{path}: ptsim run file format_version {version}; this script "
                           f"reads version {RUN_FILE_VERSION}")
        for group in ("scenario", "design", "runs"):
            if group not in f:
                raise BadInput(f"{path}: ptsim run file without /{group}")
        yaml_text = _attr(f["scenario"].attrs, "yaml", "")
        match = re.search(r"^name:\s*[\"']?([^\s\"'#]+)", yaml_text, re.MULTILINE)
        data = {
            "path": path,
            "name": match.group(1) if match else os.path.splitext(os.path.basename(path))[0],
            "T": float(_attr(f["design"].attrs, "T", float("nan"))),
            "runs": [],
        }
        for key in sorted(f["runs"].keys(), key=int):
            g = f["runs"][key]
            run = {"index": int(key)}
            for name, value in g.attrs.items():
                run[name] = _decode(value)
            for name in ("t", "x", "x_measured", "u", "r", "y"):
                run[name] = np.asarray(g[name][()]) if name in g else None
            data["runs"].append(run)
    return data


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
# Drawing helpers
# --------------------------------------------------------------------------------------------


def _finite(value):
    try:
        return value is not None and math.isfinite(float(value))
    except (TypeError, ValueError):
        return False


def _fmt_vector(v):
    return "(" + ", ".join(f"{float(c):.6g}" for c in v) + ")"


def semilogy_with_zeros(ax, t, y, label, colour):
    """Plots y >= 0 on a log axis: positive values as a line, exact zeros on a floor line one
    decade below the smallest positive value (marked and labelled), so that an arrival at the
    origin is visible rather than silently dropped."""
    import numpy as np

    y = np.asarray(y, dtype=float)
    positive = np.where(y > 0, y, np.nan)
    ax.semilogy(t, positive, color=colour, label=label, lw=1.2)
    zeros = y == 0
    if zeros.any():
        smallest = np.nanmin(positive) if np.isfinite(positive).any() else 1.0
        floor = max(10.0 ** (math.floor(math.log10(smallest)) - 1), 1e-300)
        ax.semilogy(t, np.where(zeros, floor, np.nan), color=ZERO_COLOUR, lw=3,
                    label=f"exactly 0 (drawn at {floor:.0e})")
        ax.axhline(floor, color=ZERO_COLOUR, lw=0.5, ls=":")


def mark_times(ax, run, T, label=True):
    """Vertical lines: the prescribed time T (dotted) and the settling time (solid red) when the
    run settled; every exit from the origin after an arrival (dashed purple)."""
    if _finite(T):
        ax.axvline(T, color="k", ls=":", lw=0.8, label=f"T = {T:g}" if label else None)
    if run.get("status") == "settled" and _finite(run.get("settling_time")):
        ts = float(run["settling_time"])
        ax.axvline(ts, color=SETTLING_COLOUR, lw=1.2,
                   label=f"settling time {ts:.12g}" if label else None)
    exits = run.get("exit_times")
    for k, te in enumerate([] if exits is None else list(exits)):
        ax.axvline(float(te), color="tab:purple", ls="--", lw=0.8,
                   label="exit from 0" if (label and k == 0) else None)


def run_title(data, run):
    status = run.get("status", "?")
    text = f"{data['name']} - run {run['index']}: x0 = {_fmt_vector(run.get('x0', []))}, {status}"
    if status == "settled" and _finite(run.get("settling_time")):
        text += f", settling time = {float(run['settling_time']):.12g}"
        if _finite(run.get("settling_time_error_bound")):
            text += f" (event bound {float(run['settling_time_error_bound']):.1e})"
    elif _finite(run.get("final_residual")):
        text += f", final residual = {float(run['final_residual']):.3e}"
    return text


def save(fig, out_dir, stem, pdf):
    """Writes fig as DIR/stem.png (and .pdf), prints the paths, closes fig."""
    import matplotlib.pyplot as plt

    paths = [os.path.join(out_dir, stem + ".png")]
    if pdf:
        paths.append(os.path.join(out_dir, stem + ".pdf"))
    for p in paths:
        fig.savefig(p, dpi=DPI)
        print(p)
    plt.close(fig)
    return paths


# --------------------------------------------------------------------------------------------
# Run file: one panel per function
# --------------------------------------------------------------------------------------------


def panel_state(ax, run, T):
    x, xm, t = run["x"], run["x_measured"], run["t"]
    for j in range(x.shape[1]):
        line, = ax.plot(t, x[:, j], lw=1.2, label=f"$x_{{{j + 1}}}$")
        if xm is not None and xm.shape == x.shape and not (xm[:, j] == x[:, j]).all():
            ax.plot(t, xm[:, j], lw=0.5, alpha=0.5, color=line.get_color(),
                    label=f"measured $\\hat x_{{{j + 1}}}$")
        # An input-delay run also holds the predictor y (= x(t + tau) in the nominal loop).
        y = run.get("y")
        if y is not None and y.shape == x.shape:
            ax.plot(t, y[:, j], lw=1.0, ls="--", color=line.get_color(),
                    label=f"predictor $y_{{{j + 1}}}$")
    mark_times(ax, run, T)
    ax.set_title("state")
    ax.set_xlabel("t")
    ax.set_ylabel("$x_j(t)$")
    ax.grid(alpha=0.3)
    ax.legend(fontsize=7, loc="best")


def panel_control(ax, run, T):
    u, t = run["u"], run["t"]
    for j in range(u.shape[1]):
        ax.plot(t, u[:, j], lw=1.0, label=f"$u_{{{j + 1}}}$")
    mark_times(ax, run, T, label=False)
    ax.set_title("control")
    ax.set_xlabel("t")
    ax.set_ylabel("$u(t)$")
    ax.grid(alpha=0.3)
    ax.legend(fontsize=7, loc="best")


def panel_norm_log(ax, run, T):
    import numpy as np

    norm = np.linalg.norm(run["x"], axis=1)
    semilogy_with_zeros(ax, run["t"], norm, "$\\Vert x(t)\\Vert _2$", "tab:blue")
    mark_times(ax, run, T, label=False)
    ax.set_title("$\\Vert x(t)\\Vert _2$ (log scale)")
    ax.set_xlabel("t")
    ax.set_ylabel("$\\Vert x(t)\\Vert _2$")
    ax.grid(alpha=0.3, which="both")
    ax.legend(fontsize=7, loc="best")


def panel_r_linear(ax, run, T):
    ax.plot(run["t"], run["r"], color="tab:green", lw=1.2)
    mark_times(ax, run, T, label=False)
    ax.set_title("$r(t) = \\Vert x/\\Vert x_0\\Vert \\Vert _d$ (linear)")
    ax.set_xlabel("t")
    ax.set_ylabel("r(t)")
    ax.set_ylim(bottom=0)
    ax.grid(alpha=0.3)


def panel_r_log(ax, run, T):
    semilogy_with_zeros(ax, run["t"], run["r"], "r(t)", "tab:green")
    mark_times(ax, run, T, label=False)
    ax.set_title("$r(t)$ (log scale)")
    ax.set_xlabel("t")
    ax.set_ylabel("r(t)")
    ax.grid(alpha=0.3, which="both")
    ax.legend(fontsize=7, loc="best")


def panel_statistics(ax, run, T):
    """The run's attributes as text."""

    def num(name, fmt):
        value = run.get(name)
        return format(float(value), fmt) if _finite(value) else "-"

    def arr(name, fmt=".9g"):
        values = run.get(name)
        if values is None or len(values) == 0:
            return "none"
        return ", ".join(format(float(v), fmt) if _finite(v) else "NaN" for v in values)

    eps = run.get("epsilons")
    eps_lines = []
    if eps is not None:
        for e, te in zip(eps, run.get("epsilon_settling_times", [])):
            eps_lines.append(f"  r <= {float(e):.0e} from t = "
                             f"{format(float(te), '.9g') if _finite(te) else 'never'}")
    lines = [
        f"status: {run.get('status', '?')}",
        f"prescribed time T: {T:g}",
        f"settling time: {num('settling_time', '.12g')}",
        f"  event error bound: {num('settling_time_error_bound', '.1e')}",
        f"arrival times: {arr('arrival_times')}",
        f"exit times: {arr('exit_times')}",
        "epsilon-settling times:",
        *eps_lines,
        f"final residual: {num('final_residual', '.3e')}",
        f"max |u|: {num('max_abs_u', '.6g')}",
        f"steps: {run.get('steps', '-')}, rhs evaluations: {run.get('rhs_evaluations', '-')}",
        f"events: {run.get('events', '-')}, reinitializations: "
        f"{run.get('reinitializations', '-')}",
    ]
    if run.get("message"):
        lines.append(f"message: {run['message']}")
    ax.axis("off")
    ax.text(0.0, 1.0, "\n".join(lines), va="top", ha="left", family="monospace", fontsize=8,
            transform=ax.transAxes, wrap=True)


def figure_run(data, run):
    import matplotlib.pyplot as plt

    T = data["T"]
    fig, axes = plt.subplots(3, 2, figsize=(11, 10), constrained_layout=True)
    panel_state(axes[0, 0], run, T)
    panel_control(axes[0, 1], run, T)
    panel_norm_log(axes[1, 0], run, T)
    panel_r_linear(axes[1, 1], run, T)
    panel_r_log(axes[2, 0], run, T)
    panel_statistics(axes[2, 1], run, T)
    for ax in axes.flat[:5]:
        ax.set_xlim(run["t"][0], run["t"][-1])
    fig.suptitle(run_title(data, run), fontsize=10)
    return fig


def figure_summary(data):
    """Settling time, |t_s - T| and max |u| per run against ||x0||_2."""
    import matplotlib.pyplot as plt
    import numpy as np

    T = data["T"]
    runs = data["runs"]
    norm0 = np.array([float(np.linalg.norm(r.get("x0", [np.nan]))) for r in runs])
    settled = np.array([r.get("status") == "settled" and _finite(r.get("settling_time"))
                        for r in runs])
    ts = np.array([float(r["settling_time"]) if s else np.nan for r, s in zip(runs, settled)])
    bound = np.array([float(r.get("settling_time_error_bound", np.nan)) if s else np.nan
                      for r, s in zip(runs, settled)])
    umax = np.array([float(r.get("max_abs_u", np.nan)) for r in runs])

    fig, axes = plt.subplots(1, 3, figsize=(14, 4.5), constrained_layout=True)
    ax = axes[0]
    ax.semilogx(norm0[settled], ts[settled], "o", color=SETTLING_COLOUR, label="settled")
    if (~settled).any():
        ax.semilogx(norm0[~settled], np.full((~settled).sum(), T if _finite(T) else 1.0), "x",
                    color="k", ms=9, label="not settled (drawn at T)")
    if _finite(T):
        ax.axhline(T, color="k", ls=":", lw=0.8, label=f"T = {T:g}")
    ax.set_title("settling time per run")
    ax.set_xlabel("$\\Vert x_0\\Vert _2$")
    ax.set_ylabel("settling time")
    ax.ticklabel_format(axis="y", useOffset=False)
    ax.grid(alpha=0.3, which="both")
    ax.legend(fontsize=8)

    ax = axes[1]
    err = np.abs(ts - T)
    shown = settled & (err > 0)
    if shown.any():
        ax.loglog(norm0[shown], err[shown], "o", color=SETTLING_COLOUR, label="$|t_s - T|$")
    exact = settled & (err == 0)
    if exact.any():
        ax.loglog(norm0[exact], np.full(exact.sum(), 1e-16), "v", color=ZERO_COLOUR,
                  label="$t_s = T$ exactly (drawn at 1e-16)")
    b = settled & (bound > 0)
    if b.any():
        ax.loglog(norm0[b], bound[b], "_", color="k", ms=12, label="event error bound")
    ax.set_title("$|t_s - T|$ per run")
    ax.set_xlabel("$\\Vert x_0\\Vert _2$")
    ax.set_ylabel("$|t_s - T|$")
    ax.grid(alpha=0.3, which="both")
    ax.legend(fontsize=8)

    ax = axes[2]
    ok = umax > 0
    ax.loglog(norm0[ok], umax[ok], "s", color="tab:blue")
    ax.set_title("max |u| per run")
    ax.set_xlabel("$\\Vert x_0\\Vert _2$")
    ax.set_ylabel("max |u(t)|")
    ax.grid(alpha=0.3, which="both")

    n_settled = int(settled.sum())
    fig.suptitle(f"{data['name']}: {len(runs)} runs, {n_settled} settled", fontsize=10)
    return fig


def plot_run_file(path, out_dir, pdf):
    data = read_run_file(path)
    stem = os.path.splitext(os.path.basename(path))[0]
    written = []
    if not data["runs"]:
        print(f"{path}: no runs", file=sys.stderr)
    without_samples = []
    for run in data["runs"]:
        if run["t"] is None or len(run["t"]) == 0:
            without_samples.append(str(run["index"]))
            continue
        written += save(figure_run(data, run), out_dir, f"{stem}_run{run['index']}", pdf)
    if without_samples:
        print(f"{path}: {len(without_samples)} run(s) without samples (keep_samples: false), "
              f"no time-series figure: {' '.join(without_samples)}", file=sys.stderr)
    if len(data["runs"]) > 1:
        written += save(figure_summary(data), out_dir, f"{stem}_summary", pdf)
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
            ax.loglog(rtol[y == 0], np.full((y == 0).sum(), 1e-17), "v", color=ZERO_COLOUR,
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
    return save(figure_benchmark(bench), out_dir, f"{stem}_rtol", pdf)


# --------------------------------------------------------------------------------------------


def parse_args(argv):
    parser = argparse.ArgumentParser(
        prog="ptsim_plot.py",
        description="Plot a ptsim HDF5 run file (one PNG per run, a summary for several runs) "
                    "or a Google Benchmark JSON file of BM_SettlingAccuracyVsRtol.")
    parser.add_argument("input", metavar="IN", help="run file (.h5) or benchmark JSON file")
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
        kind = detect_kind(args.input)
        out_dir = args.output_dir or os.path.dirname(os.path.abspath(args.input))
        try:
            os.makedirs(out_dir, exist_ok=True)
        except OSError as e:
            raise BadInput(f"{out_dir}: cannot create the output directory: {e.strerror}") from e
        try:
            import matplotlib
            matplotlib.use("Agg")
            import numpy  # noqa: F401
            if kind == "run_file":
                import h5py  # noqa: F401
        except ImportError as e:
            print(f"ptsim_plot.py: {e}: run with /usr/bin/python3 (numpy, h5py, matplotlib)",
                  file=sys.stderr)
            return EXIT_FAILURE
        if kind == "run_file":
            sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
            import sweep_plots  # tools/sweep_plots.py: the figures of a `ptsim sweep` file
            if sweep_plots.is_sweep_file(args.input):
                try:
                    sweep_plots.plot_sweep(args.input, out_dir, pdf=args.pdf)
                except sweep_plots.BadSweepFile as e:
                    raise BadInput(str(e)) from e
            else:
                plot_run_file(args.input, out_dir, args.pdf)
        else:
            plot_benchmark_json(args.input, out_dir, args.pdf)
    except BadInput as e:
        print(f"ptsim_plot.py: {e}", file=sys.stderr)
        return EXIT_BAD_INPUT
    except Exception as e:  # pylint: disable=broad-except
        print(f"ptsim_plot.py: {args.input}: failed: {type(e).__name__}: {e}", file=sys.stderr)
        return EXIT_FAILURE
    return EXIT_SUCCESS


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
