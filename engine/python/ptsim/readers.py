"""Readers of ptsim's HDF5 files into pandas DataFrames (h5py, numpy and pandas only: no build).

    runs = read_run("run.h5")              # one row per run of a `ptsim run` file
    runs, cells = read_sweep("study.h5")   # one row per run / per grid cell of a sweep file
    samples = read_trajectory("run.h5", 0) # t, x, x_measured, u, r (numpy arrays) of run 0

Columns. Sub-arrays become one column per entry: x0 -> x0_0 ... x0_{n-1}; the epsilon-settling
times -> eps_settling_<epsilon> (epsilon_column: eps_settling_1e-03 for 1e-3); quantiles ->
<name>_q<percent> (settling_time_q50 is the median). Strings come decoded (str); status is the
name ('settled', 'not_settled', 'solver_failure', 'event_limit'; a run file's also
'interrupted'). Rows are sorted by run index.
A sweep's runs frame has the run's grid cell parameters joined (controller, sampling_scheme, T,
sampling_period, tau, noise_amplitude, disturbance_amplitude, disturbance_frequency, design) and
the message of a failed run (empty if none). The file's /scenario attributes (yaml, path,
engine_version, ...) are in frame.attrs["scenario"]; the plant's labels (the /plant attributes
state_names, state_units, input_names, input_units the scenario gave, as lists of str; absent
keys were not given) in frame.attrs["plant"] (read_plant returns them alone).
File layouts: engine/io/run_file.hpp and engine/io/sweep_file.hpp.
"""

import collections

import h5py
import numpy as np
import pandas as pd

RUN_FILE = "ptsim run file"
SWEEP_FILE = "ptsim sweep file"

# The columns of /cells (sweep_file.hpp) joined to each run of the cell, in this order.
CELL_PARAMETERS = ["controller", "sampling_scheme", "T", "sampling_period", "tau",
                   "noise_amplitude", "disturbance_amplitude", "disturbance_frequency", "design",
                   "rtol", "atol", "method", "arrival_threshold"]

SweepTables = collections.namedtuple("SweepTables", ["runs", "cells"])
SweepTables.__doc__ = """read_sweep's result: runs (one row per run), cells (one row per cell)."""


def _text(value):
    return value.decode("utf-8") if isinstance(value, bytes) else value


def _attribute(value):
    """An HDF5 attribute with its strings decoded (str, or a list of str for a string array)."""
    if isinstance(value, (bytes, str)):
        return _text(value)
    if isinstance(value, np.ndarray) and value.dtype.kind in "OS":
        return [_text(v) for v in value.ravel()]
    return value


def status_names(status_codes):
    """{code: name} from a status_codes attribute "0 settled, 1 not_settled, ..."."""
    names = {}
    for item in _text(status_codes).split(","):
        code, name = item.split()
        names[int(code)] = name
    return names


def epsilon_column(epsilon):
    """Column name of the epsilon-settling time for `epsilon`: 'eps_settling_1e-03' for 1e-3;
    the shortest exact spelling (repr) when one significant digit is not exact."""
    short = "%.0e" % epsilon
    return "eps_settling_" + (short if float(short) == epsilon else repr(float(epsilon)))


def _quantile_column(name, level):
    """'settling_time_q50' for the level 0.5 (percent, without a trailing .0)."""
    percent = level * 100
    text = ("%d" % round(percent)) if abs(percent - round(percent)) < 1e-9 else repr(percent)
    return "%s_q%s" % (name, text)


def _open(path, expected_format):
    f = h5py.File(path, "r")
    fmt = _text(f.attrs.get("format", ""))
    if fmt != expected_format:
        f.close()
        raise ValueError("%s: not a %s (its root attribute format is %r; expected %r)"
                         % (path, expected_format, fmt, expected_format))
    return f


def _scenario_attrs(f):
    return {k: _attribute(v) for k, v in f["scenario"].attrs.items()}


def _plant_attrs(f):
    """The /plant labels as {name: list of str}; {} for files written before /plant existed."""
    if "plant" not in f:
        return {}
    return {k: list(np.atleast_1d(_attribute(v))) for k, v in f["plant"].attrs.items()}


def read_plant(path):
    """The state and input names and units of a run or sweep file (the /plant group): a dict
    with the keys the scenario gave among state_names, state_units (n str each), input_names,
    input_units (m str each)."""
    with h5py.File(path, "r") as f:
        return _plant_attrs(f)


def _split_columns(frame, name, values, names):
    """Adds one column per entry of the 2-D `values` (rows x k), named names[j]."""
    values = np.asarray(values)
    for j, column in enumerate(names):
        frame[column] = values[:, j]


def read_run(path):
    """The runs of a `ptsim run` file as a DataFrame, one row per run (sorted by index).

    Columns: index, seed, x0_0 ... x0_{n-1}, status, message, settling_time,
    settling_time_error_bound (the arrival extrapolation), settling_time_error_estimate (the
    error estimate of t_s), eps_settling_<epsilon> ..., final_residual, max_abs_u, steps,
    rhs_evaluations, events, reinitializations, samples (the number K of kept samples), and
    arrival_times, exit_times (numpy arrays: every arrival at and exit from the origin).
    The trajectories: read_trajectory(path, index).
    """
    with _open(path, RUN_FILE) as f:
        records = []
        for name in f["runs"]:
            a = f["runs"][name].attrs
            rec = collections.OrderedDict()
            rec["index"] = int(name)
            rec["seed"] = np.uint64(a["seed"])
            for j, v in enumerate(np.atleast_1d(a["x0"])):
                rec["x0_%d" % j] = float(v)
            rec["status"] = _text(a["status"])
            rec["message"] = _text(a["message"])
            for key in ("settling_time", "settling_time_error_bound"):
                rec[key] = float(a[key])
            rec["settling_time_error_estimate"] = float(
                a.get("settling_time_error_estimate", np.nan))
            for e, t in zip(np.atleast_1d(a["epsilons"]), np.atleast_1d(a["epsilon_settling_times"])):
                rec[epsilon_column(float(e))] = float(t)
            for key in ("final_residual", "max_abs_u"):
                rec[key] = float(a[key])
            for key in ("steps", "rhs_evaluations", "events", "reinitializations"):
                rec[key] = np.int64(a[key])
            rec["samples"] = f["runs"][name]["t"].shape[0] if "t" in f["runs"][name] else 0
            rec["arrival_times"] = np.atleast_1d(np.asarray(a["arrival_times"], dtype=float))
            rec["exit_times"] = np.atleast_1d(np.asarray(a["exit_times"], dtype=float))
            records.append(rec)
        frame = pd.DataFrame.from_records(records) if records else pd.DataFrame()
        if len(frame):
            frame = frame.sort_values("index", kind="stable").reset_index(drop=True)
        frame.attrs["scenario"] = _scenario_attrs(f)
        frame.attrs["plant"] = _plant_attrs(f)
        return frame


def read_run_summary(path):
    """The /summary table of a `ptsim run` file (sorted by index), status as its name."""
    with _open(path, RUN_FILE) as f:
        table = f["summary"][:]
        names = status_names(f["summary"].attrs["status_codes"])
        frame = _table_frame(table, names, epsilons=[])
        frame.attrs["scenario"] = _scenario_attrs(f)
        return frame


def read_trajectory(path, index):
    """The samples of run `index` of a run file: dict of t (K), x (K x n), x_measured (K x n),
    u (K x m), r (K) and, for an input-delay run, y (K x n); empty dict without samples."""
    with _open(path, RUN_FILE) as f:
        key = str(int(index))
        if key not in f["runs"]:
            raise KeyError("%s: no run %s (runs: %s)" % (path, key, ", ".join(sorted(f["runs"], key=int))))
        return {name: ds[()] for name, ds in f["runs"][key].items()}


def _table_frame(table, status, epsilons):
    """A compound table (numpy structured array) as a DataFrame: sub-arrays split, status named,
    rows sorted by index."""
    frame = pd.DataFrame(index=pd.RangeIndex(len(table)))
    for name in table.dtype.names:
        column = table[name]
        if name == "x0":
            column = column.reshape(len(table), -1)
            _split_columns(frame, name, column, ["x0_%d" % j for j in range(column.shape[1])])
        elif name == "epsilon_settling_times":
            column = column.reshape(len(table), -1)
            _split_columns(frame, name, column, [epsilon_column(float(e)) for e in epsilons])
        elif name == "status":
            frame[name] = pd.Categorical([status.get(int(c), "unknown status %d" % c) for c in column],
                                         categories=[status[k] for k in sorted(status)])
        else:
            frame[name] = column
    if len(frame):
        frame = frame.sort_values("index", kind="stable").reset_index(drop=True)
    return frame


def _cells_frame(f):
    """/cells (one row per cell: its parameters) and /cells/statistics when present."""
    cells = f["cells"]
    C = int(cells.attrs["cells"])
    frame = pd.DataFrame({"cell": np.arange(C, dtype=np.uint64)})
    for name in CELL_PARAMETERS:
        values = cells[name][:]
        if values.dtype.kind in "OS":
            values = [_text(v) for v in values]
        frame[name] = values
    if "statistics" in cells:
        s = cells["statistics"]
        levels = [float(q) for q in s.attrs["quantile_levels"]]
        for name in ("runs", "settled", "not_settled", "failed", "count", "mean", "std", "min", "max"):
            frame[name if name in ("runs", "settled", "not_settled", "failed", "count")
                  else "settling_time_" + name] = s[name][:]
        for name, prefix in (("quantiles", "settling_time"),
                             ("final_residual_quantiles", "final_residual")):
            _split_columns(frame, name, s[name][:], [_quantile_column(prefix, q) for q in levels])
        frame["histogram"] = list(s["histogram"][:])
        frame.attrs["histogram_edges"] = s["histogram_edges"][:]
        if "relative_deviation_quantiles" in s:  # the settling-time accuracy (|t_s - T|/T)
            for prefix in ("relative_deviation", "relative_estimate"):
                frame[prefix + "_count"] = s[prefix + "_count"][:]
                frame[prefix + "_max"] = s[prefix + "_max"][:]
                _split_columns(frame, prefix + "_quantiles", s[prefix + "_quantiles"][:],
                               [_quantile_column(prefix, q) for q in levels])
            for name in ("estimate_bounds", "deviation_below", "deviation_above"):
                frame[name] = s[name][:]
            frame["deviation_histogram"] = list(s["deviation_histogram"][:])
            frame.attrs["deviation_histogram_edges"] = s["deviation_histogram_edges"][:]
        frame.attrs["complete"] = bool(s.attrs["complete"])
        frame.attrs["quantile_levels"] = levels
    frame.attrs.update({k: _attribute(v) for k, v in cells.attrs.items()})
    return frame


def read_sweep(path):
    """The runs and the cells of a `ptsim sweep` file: SweepTables(runs, cells).

    runs: one row per run present (the rows of completed chunks, sorted by index): index, seed,
    cell, x0_0 ..., settling_time, settling_time_error_bound, settling_time_error_estimate,
    eps_settling_<epsilon> ...,
    final_residual, max_abs_u, steps, rhs_evaluations, events, status (name), message, and the
    cell's parameters (controller, sampling_scheme, T, sampling_period, tau, noise_amplitude,
    disturbance_amplitude, disturbance_frequency, design).
    cells: one row per cell: cell, its parameters and, once the sweep has ended (also after an
    interruption), the statistics of /cells/statistics (sweep/statistics.hpp): runs, settled,
    not_settled, failed, count, settling_time_{mean,std,min,max}, settling_time_q1 ... q99,
    final_residual_q1 ... q99, histogram (counts; edges in cells.attrs['histogram_edges']);
    the settling-time accuracy: relative_deviation_{count,max,q1 ... q99} of |t_s - T|/T,
    relative_estimate_{count,max,q1 ... q99} of the estimate / T, estimate_bounds,
    deviation_below, deviation_above, deviation_histogram (edges in
    cells.attrs['deviation_histogram_edges']).
    """
    with _open(path, SWEEP_FILE) as f:
        runs = f["runs"]
        rows = int(runs.attrs["rows_written"])
        table = runs[:rows]
        epsilons = [float(e) for e in np.atleast_1d(runs.attrs["epsilons"])]
        frame = _table_frame(table, status_names(runs.attrs["status_codes"]), epsilons)
        messages = dict()
        if "messages" in f:
            m = f["messages"][:int(runs.attrs["messages_written"])]
            messages = {int(i): _text(s) for i, s in zip(m["index"], m["message"])}
        frame["message"] = [messages.get(int(i), "") for i in frame["index"]] if len(frame) else []
        cells = _cells_frame(f)
        parameters = cells[["cell"] + CELL_PARAMETERS]
        if len(frame):
            frame = frame.merge(parameters, on="cell", how="left", sort=False, validate="many_to_one")
        else:
            for name in CELL_PARAMETERS:
                frame[name] = parameters[name].iloc[:0]
        frame.attrs["scenario"] = _scenario_attrs(f)
        frame.attrs["plant"] = _plant_attrs(f)
        frame.attrs["epsilons"] = epsilons
        cells.attrs["scenario"] = frame.attrs["scenario"]
        return SweepTables(frame, cells)
