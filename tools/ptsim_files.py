"""Reading ptsim's output files, and the figure style every tool shares.

Imported by tools/ptsim_plot.py (run files, benchmark JSON), tools/sweep_plots.py (sweep files)
and tools/results_table.py (the results report); it imports none of them, so the tools form no
import cycle. It only reads what the engine wrote: no dynamics in Python.

* Format checks: file_kind() tells a run file, a sweep file and a Google Benchmark JSON file apart
  by content; open_ptsim_file() checks the root attributes format and format_version.
* Readers: read_run_file() (layout in engine/io/run_file.hpp) and read_sweep() (layout in
  engine/io/sweep_file.hpp) return plain Python/numpy objects. What the file states is taken
  from the file, not copied here: the run status codes from the /runs attribute status_codes,
  the quantile levels and histogram bins from /cells/statistics, the scenario's values from its
  yaml text.
* Style: the colours of the markers and of the state lines (no state line ever has a marker's
  colour), log axes whose exact zeros and round-off values are drawn on a documented floor,
  legends outside the data, tick labels that do not overlap, and the one figure writer save().

matplotlib, numpy and h5py are imported inside the functions that need them, so that importing
this module (and --help) works without them; run the tools with /usr/bin/python3.
"""

import math
import os
import re

EXIT_SUCCESS = 0
EXIT_FAILURE = 1
EXIT_BAD_INPUT = 2

HDF5_SIGNATURE = b"\x89HDF\r\n\x1a\n"
RUN_FILE_FORMAT = "ptsim run file"
RUN_FILE_VERSION = 1      # io::kRunFileFormatVersion (engine/io/run_file.hpp)
SWEEP_FILE_FORMAT = "ptsim sweep file"
SWEEP_FILE_VERSION = 3    # io::kSweepFileFormatVersion (engine/io/sweep_file.hpp)
# The engine's default of sweep.histogram_bins (engine/sweep/sweep_spec.hpp). Only used to
# rebuild the histograms of an interrupted sweep whose file has no /cells/statistics (whose
# histogram would give the number) and whose scenario does not set histogram_bins.
ENGINE_DEFAULT_HISTOGRAM_BINS = 50
# The names of the statuses in the status_codes attributes ("0 settled, 1 not_settled, ...").
STATUS_NAMES = ("settled", "not_settled", "solver_failure", "event_limit")
# Label attributes of /design or /plant (string arrays of n or m entries).
LABEL_ATTRIBUTES = (("state_names", "n"), ("state_units", "n"), ("input_names", "m"),
                    ("input_units", "m"))


class BadInput(Exception):
    """The input cannot be read: missing, unreadable, of an unknown kind or not in the documented
    layout (exit code 2)."""


# --------------------------------------------------------------------------------------------
# Format checks and small readers
# --------------------------------------------------------------------------------------------


def decode(value):
    """An HDF5 string attribute as str (h5py may hand bytes); other values unchanged."""
    if isinstance(value, bytes):
        return value.decode("utf-8", "replace")
    return value


def attr(attrs, name, default=None):
    return decode(attrs[name]) if name in attrs else default


def finite(value):
    try:
        return value is not None and math.isfinite(float(value))
    except (TypeError, ValueError):
        return False


def row_norms(x):
    """||x_k||_2 of every row, scaled so that rows of 1e-160 do not underflow to 0 (squaring
    them would): only rows that are exactly 0 give 0."""
    import numpy as np

    x = np.asarray(x, dtype=float)
    scale = np.max(np.abs(x), axis=1) if x.size else np.zeros(len(x))
    safe = np.where(scale > 0, scale, 1.0)
    return scale * np.sqrt(np.sum((x / safe[:, None]) ** 2, axis=1))


def check_regular_file(path):
    if not os.path.exists(path):
        raise BadInput(f"{path}: no such file")
    if not os.path.isfile(path):
        raise BadInput(f"{path}: not a regular file")


def file_kind(path):
    """"run_file", "sweep_file" or "benchmark_json", from the content; BadInput otherwise."""
    check_regular_file(path)
    try:
        with open(path, "rb") as f:
            head = f.read(8)
    except OSError as e:
        raise BadInput(f"{path}: cannot open: {e.strerror}") from e
    if head == HDF5_SIGNATURE:
        return "sweep_file" if hdf5_format(path) == SWEEP_FILE_FORMAT else "run_file"
    if head.lstrip()[:1] in (b"{", b"["):
        return "benchmark_json"
    raise BadInput(f"{path}: unrecognised file: neither an HDF5 ptsim run or sweep file nor a "
                   "Google Benchmark JSON file")


def hdf5_format(path):
    """The root attribute format of an HDF5 file (None if absent or unreadable)."""
    try:
        import h5py
        with h5py.File(path, "r") as f:
            return attr(f.attrs, "format")
    except Exception:  # pylint: disable=broad-except  (any unreadable file: not ours)
        return None


def is_sweep_file(path):
    """True iff path is an HDF5 file whose root attribute format is "ptsim sweep file"."""
    try:
        with open(path, "rb") as f:
            if f.read(8) != HDF5_SIGNATURE:
                return False
    except OSError:
        return False
    return hdf5_format(path) == SWEEP_FILE_FORMAT


def open_ptsim_file(path, fmt, version, groups):
    """Opens path with h5py after checking format, format_version and the required groups."""
    import h5py

    check_regular_file(path)
    try:
        f = h5py.File(path, "r")
    except OSError as e:
        raise BadInput(f"{path}: cannot read as HDF5: {e}") from e
    found = attr(f.attrs, "format")
    if found != fmt:
        f.close()
        raise BadInput(f"{path}: not a {fmt} (root attribute format = {found!r}, expected "
                       f"{fmt!r})")
    found_version = int(attr(f.attrs, "format_version", -1))
    if found_version != version:
        f.close()
        raise BadInput(f"{path}: {fmt} format_version {found_version}; these tools read "
                       f"version {version}")
    for group in groups:
        if group not in f:
            f.close()
            raise BadInput(f"{path}: {fmt} without /{group}")
    return f


def scenario_value(yaml_text, key_path):
    """The scalar at key_path ("horizon", "sampling.period") of a scenario's YAML text, as a
    string, or None. Reads the block style of the shipped scenarios and one-line flow mappings
    (`sampling: {scheme: consistent, period: 0.01}`); anything else gives None (the caller's
    default). The engine has validated the text, so no error is raised here."""
    keys = key_path.split(".")
    lines = [re.sub(r"\s+#.*$", "", line.rstrip()) for line in yaml_text.splitlines()]
    lines = [line for line in lines if line.strip() and not line.lstrip().startswith("#")]

    def unquote(text):
        return text.strip().strip("\"'") or None

    first, parent_indent = 0, -1
    for depth, key in enumerate(keys):
        pattern = re.compile(re.escape(key) + r":(?:\s+(.*))?$")
        found, child_indent = None, None
        for k in range(first, len(lines)):
            level = len(lines[k]) - len(lines[k].lstrip())
            if level <= parent_indent:
                break  # past the parent mapping
            child_indent = level if child_indent is None else child_indent
            match = pattern.match(lines[k].strip()) if level == child_indent else None
            if match:
                found = (k, level, (match.group(1) or "").strip())
                break
        if found is None:
            return None
        k, level, rest = found
        if depth == len(keys) - 1:
            return unquote(rest) if rest else None
        if rest.startswith("{"):  # a flow mapping holding the last key
            inner = re.search(r"[{,]\s*" + re.escape(keys[depth + 1]) + r":\s*([^,}]+)", rest)
            return unquote(inner.group(1)) if inner and depth + 2 == len(keys) else None
        if rest:
            return None  # a scalar where a mapping was expected
        first, parent_indent = k + 1, level
    return None


def scenario_number(yaml_text, key_path, default=None):
    text = scenario_value(yaml_text, key_path)
    try:
        return float(text) if text is not None else default
    except ValueError:
        return default


def status_codes(attrs, path, where):
    """{name: code} from a status_codes attribute ("0 settled, 1 not_settled, ...")."""
    text = attr(attrs, "status_codes")
    if text is None:
        raise BadInput(f"{path}: {where} lacks the attribute status_codes")
    codes = {}
    for part in str(text).split(","):
        fields = part.split()
        if len(fields) != 2 or not fields[0].lstrip("-").isdigit():
            raise BadInput(f"{path}: {where} status_codes {text!r}: expected \"<code> <name>, "
                           "...\"")
        codes[fields[1]] = int(fields[0])
    missing = [n for n in STATUS_NAMES if n not in codes]
    if missing:
        raise BadInput(f"{path}: {where} status_codes {text!r} lacks {', '.join(missing)}")
    return codes


def read_labels(f, path, n, m):
    """state_names, state_units, input_names, input_units from /design or /plant (absent:
    x_1..x_n, u_1..u_m and no units)."""
    labels = {"state_names": [f"x_{j + 1}" for j in range(n)], "state_units": [""] * n,
              "input_names": [f"u_{j + 1}" for j in range(m)], "input_units": [""] * m,
              "named": False}
    for group in ("design", "plant"):
        if group not in f:
            continue
        attrs = f[group].attrs
        for name, size in LABEL_ATTRIBUTES:
            if name not in attrs:
                continue
            raw = attrs[name]
            values = [str(decode(v)) for v in (raw if hasattr(raw, "__len__") and not
                                               isinstance(raw, (str, bytes)) else [raw])]
            expected = n if size == "n" else m
            if len(values) != expected:
                raise BadInput(f"{path}: /{group} attribute {name} has {len(values)} entries, "
                               f"expected {size} = {expected}")
            labels[name] = values
            labels["named"] = True
    return labels


# --------------------------------------------------------------------------------------------
# Run file
# --------------------------------------------------------------------------------------------


def read_run_file(path):
    """A ptsim run file as a dict: path, name, T, yaml, design (the /design matrices), labels
    (read_labels), sampling (scheme and period of a sampled-data scenario, else None) and runs
    (one dict per run: index, the attributes of /runs/<i> and the datasets t, x, x_measured, u,
    r, y, None when absent)."""
    import h5py
    import numpy as np

    with open_ptsim_file(path, RUN_FILE_FORMAT, RUN_FILE_VERSION,
                         ("scenario", "design", "runs")) as f:
        yaml_text = attr(f["scenario"].attrs, "yaml", "")
        # Datasets only: the subgroup /design/xi (the design in the simulator's coordinates) is
        # not a matrix of x.
        design = {k: np.asarray(v[()], dtype=float) for k, v in f["design"].items()
                  if isinstance(v, h5py.Dataset)}
        n = design["A"].shape[0] if "A" in design else None
        m = design["B"].shape[1] if "B" in design and design["B"].ndim == 2 else None
        runs = []
        for key in sorted(f["runs"].keys(), key=int):
            g = f["runs"][key]
            run = {"index": int(key)}
            for name, value in g.attrs.items():
                run[name] = decode(value)
            for name in ("t", "x", "x_measured", "u", "r", "y"):
                run[name] = np.asarray(g[name][()]) if name in g else None
            runs.append(run)
            if n is None and run["x"] is not None and run["x"].ndim == 2:
                n = run["x"].shape[1]
            if m is None and run["u"] is not None and run["u"].ndim == 2:
                m = run["u"].shape[1]
        n = n if n is not None else len(runs[0].get("x0", [])) if runs else 0
        m = m if m is not None else 1
        scheme = scenario_value(yaml_text, "sampling.scheme")
        period = scenario_number(yaml_text, "sampling.period")
        data = {
            "path": path,
            "name": scenario_value(yaml_text, "name")
            or os.path.splitext(os.path.basename(path))[0],
            "T": float(attr(f["design"].attrs, "T", float("nan"))),
            "yaml": yaml_text,
            "design": design,
            "labels": read_labels(f, path, n, m),
            "sampling": ({"scheme": scheme, "period": period}
                         if scheme not in (None, "continuous") and finite(period) else None),
            "runs": runs,
        }
    return data


# --------------------------------------------------------------------------------------------
# Sweep file
# --------------------------------------------------------------------------------------------

# The /cells datasets of the grid axes (engine/sweep/grid.hpp order).
SWEEP_AXES = ("controller", "T", "sampling_scheme", "sampling_period", "tau",
              "disturbance_amplitude", "disturbance_frequency", "noise_amplitude", "rtol", "atol",
              "method", "arrival_threshold")
STRING_AXES = ("controller", "sampling_scheme", "method")
STAT_DATASETS = ("runs", "settled", "not_settled", "failed", "count", "histogram",
                 "histogram_edges", "quantiles", "final_residual_quantiles")
# The settling-time accuracy statistics (|t_s - T|/T, the estimate / T, the log-scale histogram of
# |t_s - T|/T; engine/sweep/statistics.hpp). Read when present: files written before them lack them.
ACCURACY_DATASETS = ("relative_deviation_count", "relative_deviation_max",
                     "relative_deviation_quantiles", "relative_estimate_count",
                     "relative_estimate_max", "relative_estimate_quantiles", "estimate_bounds",
                     "deviation_below", "deviation_above", "deviation_histogram",
                     "deviation_histogram_edges")
# The quantile levels of engine/sweep/statistics.hpp, for an interrupted sweep whose file has no
# /cells/statistics (whose quantile_levels attribute gives them otherwise).
ENGINE_QUANTILE_LEVELS = (0.01, 0.05, 0.25, 0.5, 0.75, 0.95, 0.99)


def read_sweep(path):
    """A sweep file as a dict. The per-cell statistics come from /cells/statistics when present
    (data["statistics_source"] = "file"), else are computed from /runs ("runs");
    data["status"] maps the status names to the file's codes. /runs holds the columns index,
    cell, status, settling_time, final_residual and x0 (runs x n), and when the file has them
    settling_time_error_estimate, steps and epsilon_settling_times (runs x E); the statistics
    hold ACCURACY_DATASETS when the file's /cells/statistics has them."""
    import numpy as np

    with open_ptsim_file(path, SWEEP_FILE_FORMAT, SWEEP_FILE_VERSION, ("cells", "runs")) as f:
        yaml_text = attr(f["scenario"].attrs, "yaml", "") if "scenario" in f else ""
        stem = os.path.splitext(os.path.basename(path))[0]
        horizon = scenario_number(yaml_text, "horizon")
        bins = scenario_number(yaml_text, "sweep.histogram_bins", ENGINE_DEFAULT_HISTOGRAM_BINS)

        cells = f["cells"]
        values = {}
        for axis in SWEEP_AXES:
            if axis in cells:
                raw = cells[axis][()]
                if axis in STRING_AXES:
                    values[axis] = [str(decode(v)) for v in raw]
                else:
                    values[axis] = np.asarray(raw, dtype=float).reshape(-1)
        n_cells = int(attr(cells.attrs, "cells", 0) or 0)
        if n_cells <= 0:
            n_cells = max([len(v) for v in values.values()] + [1])
        for axis, v in values.items():
            if len(v) != n_cells:
                raise BadInput(f"{path}: /cells/{axis} has {len(v)} rows, expected "
                               f"{n_cells} (attribute cells)")
        axes = [str(decode(a)) for a in attr(cells.attrs, "axes", [])]
        sizes = [int(s) for s in attr(cells.attrs, "axis_sizes", [])]
        if len(sizes) != len(axes):
            sizes = [len(set(values[a])) if a in values else 1 for a in axes]
        varying = [a for a, s in zip(axes, sizes) if s > 1 and a in values]

        runs_ds = f["runs"]
        codes = status_codes(runs_ds.attrs, path, "/runs")
        rows = int(attr(runs_ds.attrs, "rows_written", runs_ds.shape[0]))
        rows = max(0, min(rows, runs_ds.shape[0]))
        names = runs_ds.dtype.names or ()
        missing = [k for k in ("index", "cell", "status", "settling_time", "final_residual")
                   if k not in names]
        if missing:
            raise BadInput(f"{path}: /runs lacks the field(s) {', '.join(missing)}")
        table = runs_ds[:rows] if rows > 0 else np.zeros(0, dtype=runs_ds.dtype)
        table = table[np.argsort(table["index"], kind="stable")]
        runs = {
            "index": np.asarray(table["index"]),
            "cell": np.asarray(table["cell"]).astype(np.int64),
            "status": np.asarray(table["status"]).astype(np.int64),
            "settling_time": np.asarray(table["settling_time"]).astype(float),
            "final_residual": np.asarray(table["final_residual"]).astype(float),
        }
        if "x0" in names:
            runs["x0"] = np.asarray(table["x0"], dtype=float).reshape(len(table), -1)
        for k in ("settling_time_error_estimate", "steps"):
            if k in names:
                runs[k] = np.asarray(table[k]).astype(float)
        if "epsilon_settling_times" in names:
            runs["epsilon_settling_times"] = np.asarray(
                table["epsilon_settling_times"], dtype=float).reshape(len(table), -1)

        stats, stats_complete, levels = None, None, list(ENGINE_QUANTILE_LEVELS)
        if "statistics" in cells:
            g = cells["statistics"]
            if all(k in g for k in STAT_DATASETS):
                stats = {k: np.asarray(g[k][()]) for k in STAT_DATASETS}
                levels = [float(q) for q in attr(g.attrs, "quantile_levels", levels)]
                stats_complete = bool(int(attr(g.attrs, "complete", 1)))
                if (len(stats["runs"]) != n_cells
                        or stats["final_residual_quantiles"].shape != (n_cells, len(levels))):
                    raise BadInput(f"{path}: /cells/statistics shapes disagree with "
                                   f"{n_cells} cells and {len(levels)} quantile levels")
                bins = stats["histogram"].reshape(n_cells, -1).shape[1]
                if all(k in g for k in ACCURACY_DATASETS):
                    stats.update({k: np.asarray(g[k][()]) for k in ACCURACY_DATASETS})

        data = {
            "path": path,
            "stem": stem,
            "name": scenario_value(yaml_text, "name") or stem,
            "cells": n_cells,
            "runs_per_cell": int(attr(cells.attrs, "runs_per_cell", 0) or 0),
            "total_runs": int(attr(cells.attrs, "total_runs", 0) or 0),
            "axes": axes,
            "varying": varying,
            "values": values,
            "runs": runs,
            "status": codes,
            "horizon": horizon,
            "bins": int(bins),
            "quantile_levels": levels,
            "statistics_complete": stats_complete,
        }
    bad_cells = runs["cell"][(runs["cell"] < 0) | (runs["cell"] >= n_cells)]
    if len(bad_cells):
        raise BadInput(f"{path}: /runs has a row of cell {int(bad_cells[0])} >= {n_cells}")
    if stats is not None:
        data["statistics_source"] = "file"
        data["stats"] = stats
    else:
        data["statistics_source"] = "runs"
        data["stats"] = statistics_from_runs(data)
    return data


def statistics_from_runs(data):
    """The per-cell statistics of engine/sweep/statistics.hpp, from the /runs table: for an
    interrupted sweep without /cells/statistics. Histogram on [0, horizon] with data["bins"]
    bins, numpy's default "linear" quantiles (the engine's quantile_method)."""
    import numpy as np

    C, runs, levels, code = data["cells"], data["runs"], data["quantile_levels"], data["status"]
    settled_code, not_settled_code = code["settled"], code["not_settled"]
    failed_codes = (code["solver_failure"], code["event_limit"])
    ts = runs["settling_time"]
    settled_times = ts[(runs["status"] == settled_code) & np.isfinite(ts)]
    horizon = data["horizon"]
    if horizon is None or not horizon > 0:
        horizon = float(settled_times.max()) * 1.05 if len(settled_times) else 1.0
    bins = max(1, data["bins"])
    edges = horizon * np.arange(bins + 1) / bins
    out = {k: np.zeros(C, dtype=np.int64) for k in ("runs", "settled", "not_settled", "failed",
                                                       "count")}
    out["histogram"] = np.zeros((C, bins), dtype=np.int64)
    out["histogram_edges"] = edges
    out["quantiles"] = np.full((C, len(levels)), np.nan)
    out["final_residual_quantiles"] = np.full((C, len(levels)), np.nan)
    for c in range(C):
        m = runs["cell"] == c
        status = runs["status"][m]
        out["runs"][c] = m.sum()
        out["settled"][c] = (status == settled_code).sum()
        out["not_settled"][c] = (status == not_settled_code).sum()
        out["failed"][c] = np.isin(status, failed_codes).sum()
        t = ts[m][(status == settled_code) & np.isfinite(ts[m])]
        out["count"][c] = len(t)
        if len(t):
            out["quantiles"][c] = np.quantile(t, levels)
            out["histogram"][c] = np.histogram(t, bins=bins, range=(0.0, horizon))[0]
        r = runs["final_residual"][m]
        r = r[np.isin(status, (settled_code, not_settled_code)) & np.isfinite(r)]
        if len(r):
            out["final_residual_quantiles"][c] = np.quantile(r, levels)
    return out


# --------------------------------------------------------------------------------------------
# Style
# --------------------------------------------------------------------------------------------

DPI = 100
# Markers. No state or input line uses these colours (state_colours() leaves them out).
T_COLOUR = "black"          # the prescribed time T: dotted, drawn on top
SETTLING_COLOUR = "#d62728"  # the settling time: a wide translucent band under the T line
EXIT_COLOUR = "#9467bd"      # exits from the origin: dashed
ZERO_COLOUR = "#7f7f7f"      # values drawn on a log axis's floor (exact zeros, round-off)
MARKER_COLOURS = (T_COLOUR, SETTLING_COLOUR, EXIT_COLOUR, ZERO_COLOUR)
NORM_COLOUR = "#08306b"      # ||x||_2 (dark navy)
R_COLOUR = "#00441b"         # r = ||x/||x0|| ||_d (dark green)
# The state and input lines: tab10 without its red, purple and grey (the markers' colours).
LINE_COLOURS = ("#1f77b4", "#ff7f0e", "#2ca02c", "#8c564b", "#e377c2", "#bcbd22", "#17becf")
LINE_STYLES = ("-", "--", "-.", ":")
# The log axes of a sampled-data run show at most this many decades below their largest value:
# smaller values (round-off after the landing reaches 1e-160) and exact zeros are drawn on the
# floor line, so that the transient keeps its room. 17 decades reach one decade below double
# precision's relative resolution 2.2e-16: every value a computation resolves relative to the
# largest one (the "machine precision" level of a landing) is still shown. Continuous-time runs
# are not clipped: their small values are the exact power laws of the approach to T
# (|x_i| ~ (T - t)^lambda_i reaches 1e-24 at T - t = 1e-12 for lambda_i = 2).
LOG_AXIS_DECADES = 17
LEGEND_FONTSIZE = 7


def line_style(j):
    """(colour, linestyle) of the j-th state or input line: never a marker's colour; past the
    seven colours the line style changes."""
    return LINE_COLOURS[j % len(LINE_COLOURS)], LINE_STYLES[(j // len(LINE_COLOURS)) %
                                                            len(LINE_STYLES)]


def log_floor(values, clip=False, top=None):
    """The floor of a log axis for `values`: one decade below the smallest positive finite
    value; with clip, not below top * 10^-LOG_AXIS_DECADES (top: the largest value by
    default). 1e-16 if no value is positive."""
    import numpy as np

    v = np.asarray(values, dtype=float)
    v = v[np.isfinite(v) & (v > 0)]
    if not len(v):
        return 1e-16
    floor = 10.0 ** (math.floor(math.log10(v.min())) - 1)
    if not clip:
        return floor
    top = float(v.max()) if top is None else float(top)
    return max(floor, 10.0 ** (math.floor(math.log10(top)) - LOG_AXIS_DECADES))


def plot_log_with_floor(ax, t, y, floor, label, colour, ls="-", lw=1.2, zero_label=True):
    """y >= 0 against t on a log y-axis: values >= floor as a line; exact zeros and positive
    values below the floor on the floor line (grey, marked), so that an arrival at the origin is
    visible and round-off does not stretch the axis. Returns the number of floored samples."""
    import numpy as np

    y = np.asarray(y, dtype=float)
    ax.plot(t, np.where(y >= floor, y, np.nan), color=colour, ls=ls, lw=lw, label=label)
    low = np.isfinite(y) & (y < floor)
    if low.any():
        text = f"exactly 0 or < {floor:.0e} (drawn at {floor:.0e})" if zero_label else None
        ax.plot(np.asarray(t)[low], np.full(low.sum(), floor), ".", color=ZERO_COLOUR, ms=2,
                label=text)
    return int(low.sum())


def legend_outside(ax, **kwargs):
    """The legend to the right of the axes, outside the data (None if nothing is labelled)."""
    handles, labels = ax.get_legend_handles_labels()
    if not handles:
        return None
    seen, h2, l2 = set(), [], []
    for h, label in zip(handles, labels):
        if label not in seen:
            seen.add(label)
            h2.append(h)
            l2.append(label)
    kwargs.setdefault("fontsize", LEGEND_FONTSIZE)
    return ax.legend(h2, l2, loc="upper left", bbox_to_anchor=(1.01, 1.0), borderaxespad=0.0,
                     frameon=False, **kwargs)


def tidy_log_axis(ax, which="y"):
    """Tick labels of a log axis that cannot overlap: labels on the decades only (minor ticks
    unlabelled), and at most ~8 of them (every k-th decade); an axis spanning less than a decade
    gets plain labels at 1-2-5 steps."""
    from matplotlib import ticker

    axis = ax.yaxis if which == "y" else ax.xaxis
    lo, hi = ax.get_ylim() if which == "y" else ax.get_xlim()
    lo, hi = min(lo, hi), max(lo, hi)
    if not (lo > 0 and hi > 0):
        return
    decades = math.log10(hi) - math.log10(lo)
    axis.set_minor_formatter(ticker.NullFormatter())
    if decades < 1:
        axis.set_major_locator(ticker.LogLocator(base=10, subs=(1.0, 2.0, 5.0)))
        axis.set_major_formatter(ticker.FormatStrFormatter("%g"))
    else:
        step = max(1, math.ceil(decades / 8))
        axis.set_major_locator(ticker.LogLocator(base=10 ** step, numticks=12))
        axis.set_major_formatter(ticker.LogFormatterSciNotation(base=10))
        axis.set_minor_locator(ticker.LogLocator(base=10, subs="auto", numticks=12)
                               if step == 1 else ticker.NullLocator())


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
