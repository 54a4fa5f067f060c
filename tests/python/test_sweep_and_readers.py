"""ptsim.sweep writes the file of `ptsim sweep` (bitwise the same /runs and statistics);
read_sweep round-trips every field of /runs and joins the cell parameters; the per-cell
statistics agree with pandas/numpy computed from the runs (a second method); read_run
round-trips every attribute of a run file."""
import json
import os

import h5py
import numpy as np
import pandas as pd
import pytest

import ptsim
from ptsim import readers
from conftest import run_cli, same
import sweeps


@pytest.fixture(scope="module")
def sweep_files(tmp_path_factory, ptsim_exe):
    d = tmp_path_factory.mktemp("sweep")
    scenario = sweeps.grid_sweep()
    module = ptsim.sweep(scenario, str(d / "module.h5"), threads=2, chunk_size=3, quiet=True)
    text = str(d / "scenario.yaml")
    with open(text, "w") as f:
        json.dump(scenario, f)  # JSON is YAML
    cli = str(d / "cli.h5")
    done = run_cli(ptsim_exe, "sweep", text, "-o", cli, "-j", "1", "--chunk-size", "5", "-q",
                   check=False)
    # Exit code 1 when some runs failed (noisy runs at the step limit): an outcome, recorded.
    assert done.returncode == 0 or (done.returncode == 1 and "runs failed" in done.stderr), done.stderr
    return module, cli


def sorted_runs(path):
    with h5py.File(path, "r") as f:
        r = f["runs"][:int(f["runs"].attrs["rows_written"])]
    return r[np.argsort(r["index"], kind="stable")]


def test_module_sweep_equals_cli_sweep(sweep_files):
    """A run's row depends only on (scenario, index): the module's file (2 threads, chunks of 3)
    and the CLI's (1 thread, chunks of 5) hold the same rows and the same statistics, bitwise."""
    module, cli = sweep_files
    a, b = sorted_runs(module), sorted_runs(cli)
    assert a.dtype == b.dtype and len(a) == 16
    for name in a.dtype.names:
        assert same(a[name], b[name]), name
    with h5py.File(module, "r") as fa, h5py.File(cli, "r") as fb:
        for name in fb["cells/statistics"]:
            assert same(fa["cells/statistics"][name][()], fb["cells/statistics"][name][()]), name
        for name in fb["cells"]:
            if isinstance(fb["cells"][name], h5py.Dataset):
                va, vb = fa["cells"][name][()], fb["cells"][name][()]
                assert (list(va) == list(vb)) if va.dtype.kind == "O" else same(va, vb), name


def test_read_sweep_round_trips_every_field_of_runs(sweep_files):
    path = sweep_files[0]
    raw = sorted_runs(path)
    runs, cells = ptsim.read_sweep(path)
    assert len(runs) == len(raw)
    with h5py.File(path, "r") as f:
        names = readers.status_names(f["runs"].attrs["status_codes"])
        epsilons = list(f["runs"].attrs["epsilons"])
        cell_values = {k: f["cells"][k][()] for k in readers.CELL_PARAMETERS}
    covered = set()
    for field in raw.dtype.names:
        values = raw[field]
        if field == "x0":
            for j in range(values.shape[1]):
                assert same(runs["x0_%d" % j].to_numpy(), values[:, j]), field
                covered.add("x0_%d" % j)
        elif field == "epsilon_settling_times":
            for j, e in enumerate(epsilons):
                column = readers.epsilon_column(e)
                assert same(runs[column].to_numpy(), values[:, j]), field
                covered.add(column)
        elif field == "status":
            assert list(runs["status"]) == [names[int(c)] for c in values]
            covered.add(field)
        else:
            assert same(runs[field].to_numpy(), values), field
            assert runs[field].dtype == values.dtype, field
            covered.add(field)
    # The documented column names (the epsilons 1e-2, 1e-4 and 2.5e-6: exact spellings).
    assert {"eps_settling_1e-02", "eps_settling_1e-04", "eps_settling_2.5e-06"} <= covered
    # The cell parameters, joined by the run's cell; strings decoded.
    for name in readers.CELL_PARAMETERS:
        expected = cell_values[name][raw["cell"]]
        if expected.dtype.kind == "O":
            assert list(runs[name]) == [v.decode() for v in expected], name
        else:
            assert same(runs[name].to_numpy(), expected), name
        covered.add(name)
    assert runs["controller"].map(type).eq(str).all()
    with h5py.File(path, "r") as f:
        m = f["messages"][:int(f["runs"].attrs["messages_written"])]
        messages = {int(i): s.decode() for i, s in zip(m["index"], m["message"])}
    assert list(runs["message"]) == [messages.get(int(i), "") for i in raw["index"]]
    failed = runs["status"].isin(["solver_failure", "event_limit"])
    assert (runs.loc[failed, "message"] != "").all()
    covered.add("message")
    assert set(runs.columns) == covered
    assert "yaml" in runs.attrs["scenario"] and "sweep" in runs.attrs["scenario"]["yaml"]


def test_cell_statistics_agree_with_pandas(sweep_files):
    """Second method: the per-cell statistics of the engine against pandas/numpy on the runs
    frame. Counts exactly; mean/std/quantiles to 1e-15 relative (4 ulp of the O(1) settling
    times: numpy sums in a different order than the engine's sorted sum, and np.quantile's
    'linear' method is the engine's type-7 interpolation, statistics.hpp)."""
    runs, cells = ptsim.read_sweep(sweep_files[0])
    assert cells.attrs["complete"] is True
    settled = runs[runs["status"] == "settled"]
    for c, group in runs.groupby("cell"):
        row = cells.loc[cells["cell"] == c].iloc[0]
        assert row["runs"] == len(group)
        assert row["settled"] + row["not_settled"] + row["failed"] == row["runs"]
        assert row["settled"] == (group["status"] == "settled").sum()
        times = settled.loc[settled["cell"] == c, "settling_time"].to_numpy()
        assert row["count"] == len(times)
        if len(times) == 0:
            assert np.isnan(row["settling_time_mean"])
            continue
        assert row["settling_time_mean"] == pytest.approx(times.mean(), rel=1e-15)
        assert row["settling_time_std"] == pytest.approx(times.std(ddof=0), rel=1e-15, abs=1e-15)
        for level in cells.attrs["quantile_levels"]:
            column = readers._quantile_column("settling_time", level)
            assert row[column] == pytest.approx(np.quantile(times, level), rel=1e-15)
        assert row["settling_time_min"] == times.min() and row["settling_time_max"] == times.max()
        assert sum(row["histogram"]) == len(times)  # every settling time lies in [0, horizon]
    assert {"settling_time_q50", "final_residual_q99", "controller", "noise_amplitude"} <= set(cells.columns)
    # Theorem 1 in the noise-free ct cell: every run settles at T = 1 (to rtol 1e-9 times T,
    # README's accuracy table; 1e-7 is generous).
    ct = settled[(settled["controller"] == "ct") & (settled["noise_amplitude"] == 0)]
    assert len(ct) == 4 and np.abs(ct["settling_time"] - 1.0).max() < 1e-7


def test_read_sweep_messages_of_failed_runs(tmp_path):
    path = ptsim.sweep(sweeps.failing_sweep(), str(tmp_path / "failing.h5"), quiet=True)
    runs, cells = ptsim.read_sweep(path)
    with h5py.File(path, "r") as f:
        m = f["messages"][:int(f["runs"].attrs["messages_written"])]
        expected = {int(i): s.decode() for i, s in zip(m["index"], m["message"])}
    assert len(expected) == len(runs) == 2
    assert (runs["status"] == "solver_failure").all()
    assert list(runs["message"]) == [expected[i] for i in runs["index"]]
    assert all(len(s) > 0 for s in runs["message"])
    assert int(cells["failed"].sum()) == 2


def test_read_run_round_trips_every_attribute(ptsim_exe, source_dir, tmp_path):
    scenario = os.path.join(source_dir, "scenarios", "oscillator_sampled_consistent.yaml")
    path = str(tmp_path / "run.h5")
    run_cli(ptsim_exe, "run", scenario, "-o", path, "-q")
    frame = ptsim.read_run(path)
    assert list(frame["index"]) == [0, 1, 2, 3]
    with h5py.File(path, "r") as f:
        for _, row in frame.iterrows():
            a = f["runs"][str(row["index"])].attrs
            for name in a:
                if name == "x0":
                    assert same([row["x0_%d" % j] for j in range(2)], a[name])
                elif name == "epsilons":
                    continue  # in the column names
                elif name == "epsilon_settling_times":
                    got = [row[readers.epsilon_column(e)] for e in a["epsilons"]]
                    assert same(got, a[name])
                elif name in ("arrival_times", "exit_times"):
                    assert same(row[name], a[name]), name
                else:
                    assert same(row[name], a[name]), name
            assert row["samples"] == f["runs"][str(row["index"])]["t"].shape[0]
        summary = readers.read_run_summary(path)
        s = f["summary"][:]
        assert same(summary["settling_time"].to_numpy(), s["settling_time"])
    trajectory = ptsim.read_trajectory(path, 3)
    assert trajectory["x"].shape == (trajectory["t"].shape[0], 2)


def test_plant_labels_of_run_and_sweep_files(ptsim_exe, source_dir, tmp_path):
    # The cart-pole scenario names its 4 states and its input with units: the run file and the
    # sweep file carry them verbatim in /plant; the oscillator gives none: {}.
    scenario = os.path.join(source_dir, "scenarios", "plant_cart_pole.yaml")
    run_path, sweep_path = str(tmp_path / "run.h5"), str(tmp_path / "sweep.h5")
    run_cli(ptsim_exe, "run", scenario, "-o", run_path, "-q")
    run_cli(ptsim_exe, "sweep", scenario, "-o", sweep_path, "-q", "--threads", "1")
    expected = {"state_names": ["cart position", "cart velocity", "pole angle", "pole rate"],
                "state_units": ["m", "m/s", "rad", "rad/s"],
                "input_names": ["force on the cart"], "input_units": ["N"]}
    assert ptsim.read_plant(run_path) == expected
    assert ptsim.read_run(run_path).attrs["plant"] == expected
    assert ptsim.read_sweep(sweep_path).runs.attrs["plant"] == expected
    plain = str(tmp_path / "plain.h5")
    run_cli(ptsim_exe, "run", os.path.join(source_dir, "scenarios", "oscillator_nominal.yaml"),
            "-o", plain, "-q")
    assert ptsim.read_plant(plain) == {}


def test_readers_reject_other_files(tmp_path, sweep_files):
    with pytest.raises(ValueError, match="not a ptsim run file"):
        ptsim.read_run(sweep_files[0])
    with pytest.raises(ValueError, match="not a ptsim sweep file"):
        ptsim.read_sweep(_plain_h5(tmp_path))


def _plain_h5(tmp_path):
    path = str(tmp_path / "plain.h5")
    with h5py.File(path, "w") as f:
        f["x"] = [1.0]
    return path


def test_sweep_bad_input(tmp_path):
    with pytest.raises(ValueError, match="no sweep block"):
        ptsim.sweep(sweeps.OSCILLATOR, str(tmp_path / "x.h5"))
    with pytest.raises(ValueError, match=r"sweep\.grid"):
        s = sweeps.grid_sweep()
        s["sweep"] = dict(s["sweep"], grid={"controler": ["ct"]})
        ptsim.sweep(s, str(tmp_path / "x.h5"))
    with pytest.raises(ValueError, match="chunk_size"):
        ptsim.sweep(sweeps.grid_sweep(), str(tmp_path / "x.h5"), chunk_size=0)


def test_resume_of_another_scenario_is_refused(sweep_files, tmp_path):
    with pytest.raises(ValueError, match="different scenario text"):
        ptsim.sweep(sweeps.grid_sweep(runs_per_cell=5), sweep_files[0], resume=True, quiet=True)


def test_readers_work_without_the_extension(sweep_files, source_dir):
    """With only the source package on the path (no build): read_sweep works and gives the same
    frame; design raises ImportError saying how to get the extension."""
    import subprocess
    import sys
    code = (
        "import ptsim, sys\n"
        "assert ptsim._core is None\n"
        "runs, cells = ptsim.read_sweep(sys.argv[1])\n"
        "runs.to_pickle(sys.argv[2])\n"
        "try:\n"
        "    ptsim.design([[0, 1], [-1, 0]], [[0], [1]])\n"
        "except ImportError as e:\n"
        "    print(e)\n")
    pickle = sweep_files[0] + ".pkl"
    env = {"PYTHONPATH": os.path.join(source_dir, "engine", "python"), "PATH": os.environ["PATH"]}
    done = subprocess.run([sys.executable, "-c", code, sweep_files[0], pickle], env=env,
                          capture_output=True, text=True, timeout=300)
    assert done.returncode == 0, done.stderr
    assert "ptsim._core is not available" in done.stdout and "tools/setup" in done.stdout
    pd.testing.assert_frame_equal(pd.read_pickle(pickle), ptsim.read_sweep(sweep_files[0]).runs)
