"""`ptsim export IN.h5 --csv OUT.csv [--table runs|summary|cells]`: a table of a run or sweep
file as CSV, for spreadsheets. The columns are those of the readers (readers.py): sub-arrays
split (x0_0, eps_settling_1e-03, ...), strings decoded, rows sorted by run index, a sweep's runs
with their cell's parameters; numbers written exactly (shortest round-trip decimal; NaN as
empty); array cells (arrival times, histogram) as space-separated numbers.

Tables: run file (ptsim run): runs (default; every attribute of /runs/<i>), summary (/summary);
sweep file (ptsim sweep): runs (default; /runs), cells (/cells and /cells/statistics).
Exit codes as every ptsim command: 0 success, 1 failure, 2 bad input.
"""

import argparse
import sys

import h5py
import numpy as np

from . import readers

TABLES = {
    readers.RUN_FILE: {"runs": readers.read_run, "summary": readers.read_run_summary},
    readers.SWEEP_FILE: {"runs": lambda p: readers.read_sweep(p).runs,
                         "cells": lambda p: readers.read_sweep(p).cells},
}


def _cell_text(value):
    if isinstance(value, np.ndarray):
        return " ".join(repr(float(v)) for v in value.ravel())
    return value


def export(path, csv, table=None):
    """Writes table `table` (None: runs) of the file `path` to `csv`; returns the frame."""
    try:
        with h5py.File(path, "r") as f:
            fmt = readers._text(f.attrs.get("format", ""))
    except OSError as e:
        raise ValueError("%s: cannot open as HDF5 (%s)" % (path, e)) from None
    if fmt not in TABLES:
        raise ValueError("%s: not a ptsim run or sweep file (root attribute format = %r)" % (path, fmt))
    table = table or "runs"
    if table not in TABLES[fmt]:
        raise ValueError("%s: a %s has no table %r (expected one of: %s)"
                         % (path, fmt, table, ", ".join(TABLES[fmt])))
    frame = TABLES[fmt][table](path)
    for name in frame.columns:
        if frame[name].dtype == object:
            frame[name] = frame[name].map(_cell_text)
    frame.to_csv(csv, index=False)
    return frame


def main(argv=None):
    parser = argparse.ArgumentParser(prog="ptsim export", description=__doc__.split("\n\n")[0])
    parser.add_argument("input")
    parser.add_argument("--csv", required=True)
    parser.add_argument("--table", default=None)
    args = parser.parse_args(argv)
    try:
        frame = export(args.input, args.csv, args.table)
    except ValueError as e:
        print("ptsim export: %s" % e, file=sys.stderr)
        return 2
    except OSError as e:
        print("ptsim export: %s" % e, file=sys.stderr)
        return 1
    print("wrote %s (%d rows, %d columns)" % (args.csv, len(frame), len(frame.columns)))
    return 0


if __name__ == "__main__":
    sys.exit(main())
