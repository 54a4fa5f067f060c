"""`ptsim export`: the CSV holds the readers' frame (every column, numbers exact); wrong tables
and files that are not ptsim files are bad input (exit code 2) with a message naming the file."""
import json

import numpy as np
import pandas as pd
import pytest

import ptsim
from conftest import run_cli
import sweeps


@pytest.fixture(scope="module")
def sweep_file(tmp_path_factory):
    d = tmp_path_factory.mktemp("export")
    return ptsim.sweep(sweeps.grid_sweep(runs_per_cell=3), str(d / "sweep.h5"), quiet=True)


def assert_csv_equals_frame(csv, frame):
    # float_precision="round_trip": pandas' default fast parser may be off by an ulp.
    back = pd.read_csv(csv, keep_default_na=False, na_values=[""], float_precision="round_trip")
    assert list(back.columns) == list(frame.columns)
    for name in frame.columns:
        expected = frame[name]
        if expected.dtype.kind in "fiu":
            # The CSV holds the shortest decimal that reads back to the same double: exact.
            assert np.array_equal(back[name].to_numpy(dtype=float), expected.to_numpy(dtype=float),
                                  equal_nan=True), name
        else:
            got = back[name].fillna("").astype(str).tolist()
            assert got == expected.astype(str).tolist(), name


def test_export_sweep_runs_and_cells(ptsim_exe, sweep_file, tmp_path):
    runs, cells = ptsim.read_sweep(sweep_file)
    csv = str(tmp_path / "runs.csv")
    done = run_cli(ptsim_exe, "export", sweep_file, "--csv", csv)
    assert "12 rows" in done.stdout
    assert_csv_equals_frame(csv, runs)
    csv = str(tmp_path / "cells.csv")
    run_cli(ptsim_exe, "export", sweep_file, "--csv", csv, "--table", "cells")
    back = pd.read_csv(csv, float_precision="round_trip")
    assert len(back) == 4
    assert np.array_equal(back["settling_time_q50"], cells["settling_time_q50"], equal_nan=True)
    assert back["histogram"].iloc[0].split() == [repr(float(v)) for v in cells["histogram"].iloc[0]]


def test_export_run_file(ptsim_exe, source_dir, tmp_path):
    h5 = str(tmp_path / "run.h5")
    run_cli(ptsim_exe, "run", source_dir + "/scenarios/oscillator_sampled_consistent.yaml", "-o", h5, "-q")
    for table, reader in (("summary", ptsim.readers.read_run_summary), ("runs", ptsim.read_run)):
        csv = str(tmp_path / (table + ".csv"))
        run_cli(ptsim_exe, "export", h5, "--csv", csv, "--table", table)
        frame = reader(h5)
        back = pd.read_csv(csv, float_precision="round_trip")
        assert len(back) == 4
        assert np.array_equal(back["settling_time"], frame["settling_time"], equal_nan=True)
        assert list(back["status"]) == list(frame["status"].astype(str))


def test_export_bad_input(ptsim_exe, sweep_file, tmp_path):
    done = run_cli(ptsim_exe, "export", sweep_file, "--csv", str(tmp_path / "x.csv"),
                   "--table", "summary", check=False)
    assert done.returncode == 2
    assert sweep_file in done.stderr and "has no table 'summary'" in done.stderr
    assert "runs, cells" in done.stderr
    not_h5 = tmp_path / "not.h5"
    not_h5.write_text("plain text")
    done = run_cli(ptsim_exe, "export", str(not_h5), "--csv", str(tmp_path / "x.csv"), check=False)
    assert done.returncode == 2 and "cannot open as HDF5" in done.stderr
    done = run_cli(ptsim_exe, "export", sweep_file, "--csv", str(tmp_path / "x.csv"),
                   "--table", "bogus", check=False)
    assert done.returncode == 2 and "bogus" in done.stderr
