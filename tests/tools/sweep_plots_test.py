#!/usr/bin/python3
"""Tests of tools/sweep_plots.py (the figures of a ptsim sweep file).

    /usr/bin/python3 tests/tools/sweep_plots_test.py SOURCE_DIR

The sweep files are written here with h5py, following the layout documented at the top of
engine/io/sweep_file.hpp (format_version 3) and the statistics of engine/sweep/statistics.hpp,
independently of the engine: a 2 controllers x 2 disturbance amplitudes x 3 noise amplitudes
sweep of 20 runs per cell (settled, not settled and failed runs, a cell that never settles, NaNs),
the same file without /cells/statistics and with a partly written /runs (an interrupted sweep),
a one-cell sweep without grid axes, and the 4 x 2 x 4 = 32-cell layout of the robustness study.
Exit code 0 on success, 1 on failure, 77 (CTest SKIP_RETURN_CODE) if numpy, h5py or matplotlib
is missing.
"""

import importlib.util
import os
import subprocess
import sys
import tempfile
import unittest

try:
    import h5py
    import numpy as np
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.image
except ImportError as e:
    print(f"skipped: {e} (run with /usr/bin/python3)")
    sys.exit(77)

PNG_SIGNATURE = b"\x89PNG\r\n\x1a\n"
SOURCE_DIR = None  # set in __main__
LEVELS = np.array([0.01, 0.05, 0.25, 0.5, 0.75, 0.95, 0.99])
HORIZON, BINS, T = 2.0, 40, 1.0
EPSILONS = np.array([1e-2, 1e-4, 1e-6])
N = 2  # state size


def script():
    return os.path.join(SOURCE_DIR, "tools", "sweep_plots.py")


def load_module():
    spec = importlib.util.spec_from_file_location("sweep_plots", script())
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def yaml_text(name, grid_lines):
    return (f"name: {name}\nT: {T}\nhorizon: {HORIZON}\noutput:\n  epsilons: [1.0e-2, 1.0e-4, "
            f"1.0e-6]\nsweep:\n  runs_per_cell: 20\n  grid:\n{grid_lines}  histogram_bins: "
            f"{BINS}\n")


def synthetic_runs(cells, runs_per_cell, controllers, noise, seed=1):
    """Rows of /runs as a dict of columns: settling times near T (earlier for fxt), more
    failures and non-settling with noise; the last cell never settles."""
    rng = np.random.default_rng(seed)
    total = cells * runs_per_cell
    index = np.arange(total, dtype=np.uint64)
    cell = index // np.uint64(runs_per_cell)
    status = np.zeros(total, dtype=np.int32)
    ts = np.full(total, np.nan)
    residual = np.zeros(total)
    for c in range(cells):
        rows = np.arange(c * runs_per_cell, (c + 1) * runs_per_cell)
        a = noise[c]
        p_fail = 0.0 if a == 0 else min(0.6, 30 * a)
        u = rng.random(len(rows))
        st = np.where(u < p_fail, rng.choice([2, 3], len(rows)),
                      np.where(u < p_fail + 0.2 + 10 * a, 1, 0)).astype(np.int32)
        if c == cells - 1:
            st[:] = np.where(np.arange(len(rows)) % 2 == 0, 1, 2)  # never settles
        status[rows] = st
        early = controllers[c] == "fxt"
        t = (rng.uniform(0.2, 1.0, len(rows)) if early
             else T + 1e-9 * rng.standard_normal(len(rows)))
        ts[rows] = np.where(st == 0, t, np.nan)
        residual[rows] = np.where(st == 0, 0.0, 10 ** rng.uniform(-4, 0, len(rows)) * (1 + a))
    # Oddities: a settled run without a finite settling time (left out of the sample) and a
    # not settled run whose residual is NaN (left out of the residual quantiles).
    first_settled = np.flatnonzero(status == 0)
    if len(first_settled) > 1:
        ts[first_settled[1]] = np.nan
    first_ns = np.flatnonzero(status == 1)
    if len(first_ns):
        residual[first_ns[0]] = np.nan
    return {"index": index, "cell": cell, "status": status, "settling_time": ts,
            "final_residual": residual}


def statistics(columns, cells):
    """/cells/statistics by the definitions of engine/sweep/statistics.hpp."""
    out = {k: np.zeros(cells, dtype=np.int64) for k in ("runs", "settled", "not_settled",
                                                        "failed", "count")}
    for k in ("mean", "std", "min", "max"):
        out[k] = np.full(cells, np.nan)
    out["quantiles"] = np.full((cells, len(LEVELS)), np.nan)
    out["final_residual_quantiles"] = np.full((cells, len(LEVELS)), np.nan)
    out["histogram"] = np.zeros((cells, BINS), dtype=np.int64)
    out["histogram_edges"] = HORIZON * np.arange(BINS + 1) / BINS
    for c in range(cells):
        m = columns["cell"] == c
        st = columns["status"][m]
        out["runs"][c] = m.sum()
        out["settled"][c] = (st == 0).sum()
        out["not_settled"][c] = (st == 1).sum()
        out["failed"][c] = ((st == 2) | (st == 3)).sum()
        t = columns["settling_time"][m]
        t = np.sort(t[(st == 0) & np.isfinite(t)])
        out["count"][c] = len(t)
        if len(t):
            out["mean"][c], out["std"][c] = t.mean(), t.std()
            out["min"][c], out["max"][c] = t.min(), t.max()
            out["quantiles"][c] = np.quantile(t, LEVELS)
            out["histogram"][c] = np.histogram(t, bins=BINS, range=(0.0, HORIZON))[0]
        r = columns["final_residual"][m]
        r = r[((st == 0) | (st == 1)) & np.isfinite(r)]
        if len(r):
            out["final_residual_quantiles"][c] = np.quantile(r, LEVELS)
    return out


def write_sweep_file(path, axes, name="synthetic_sweep", runs_per_cell=20, with_statistics=True,
                     rows_written=None, garbage_rows=0):
    """A sweep file in the documented layout. axes: [(axis name, values)], slowest first (the
    engine's order: controller, T, ..., disturbance_amplitude, ..., noise_amplitude).
    rows_written: rows of completed chunks (default: all); garbage_rows: rows beyond it, as a
    process killed inside a write leaves them."""
    sizes = [len(v) for _, v in axes]
    cells = int(np.prod(sizes)) if sizes else 1
    grid = dict(axes)
    idx = np.array(np.unravel_index(np.arange(cells), sizes)).T if sizes else np.zeros((1, 0),
                                                                                      int)
    col = {a: [grid[a][i[k]] for i in idx] for k, (a, _) in enumerate(axes)}
    controllers = col.get("controller", ["ct"] * cells)
    noise = np.array(col.get("noise_amplitude", [0.0] * cells), dtype=float)
    dist = np.array(col.get("disturbance_amplitude", [np.nan] * cells), dtype=float)
    runs = synthetic_runs(cells, runs_per_cell, controllers, noise)
    total = cells * runs_per_cell
    written = total if rows_written is None else rows_written
    string = h5py.string_dtype()
    grid_lines = "".join(f"    {a}: [{', '.join(str(v) for v in vals)}]\n" for a, vals in axes)

    with h5py.File(path, "w") as f:
        f.attrs["format"] = "ptsim sweep file"
        f.attrs["format_version"] = np.int32(3)
        s = f.create_group("scenario")
        for key, value in (("yaml", yaml_text(name, grid_lines)), ("path", "synthetic.yaml"),
                           ("engine_version", "0.1.0"), ("git_revision", "0" * 12),
                           ("created_utc", "2024-01-01T00:00:00Z"),
                           ("command_line", "ptsim sweep synthetic.yaml")):
            s.attrs.create(key, value, dtype=string)
        d = f.create_group("designs").create_group("0")
        d.attrs["T"] = T
        for key, value in (("A", [[0.0, 1.0], [-1.0, 0.0]]), ("B", [[0.0], [1.0]]),
                           ("K", [[-5.5, -3.0]]), ("PT", [[1.0, 0.0], [0.0, 1.0]])):
            d[key] = np.array(value)

        c = f.create_group("cells")
        c.attrs["cells"] = np.uint64(cells)
        c.attrs["runs_per_cell"] = np.uint64(runs_per_cell)
        c.attrs["total_runs"] = np.uint64(total)
        c.attrs["master_seed"] = np.uint64(2024)
        c.attrs.create("axes", np.array([a for a, _ in axes], dtype=object), dtype=string)
        c.attrs["axis_sizes"] = np.array(sizes, dtype=np.int32)
        for key, value in (("direction", "sphere"), ("norm", "euclidean"),
                           ("magnitude", "log_uniform")):
            c.attrs.create(key, value, dtype=string)
        c.attrs["magnitude_min"], c.attrs["magnitude_max"] = 1e-2, 1e2
        c.create_dataset("controller", data=np.array(controllers, dtype=object), dtype=string)
        c.create_dataset("sampling_scheme", data=np.array(["continuous"] * cells, dtype=object),
                         dtype=string)
        c["T"] = np.full(cells, T)
        c["sampling_period"] = np.zeros(cells)
        c["tau"] = np.zeros(cells)
        c["noise_amplitude"] = noise
        c["disturbance_amplitude"] = dist
        c["disturbance_frequency"] = np.where(np.isnan(dist), np.nan, 5.0)
        c["design"] = np.zeros(cells, dtype=np.int64)

        dtype = np.dtype([("index", "<u8"), ("seed", "<u8"), ("cell", "<u8"),
                          ("x0", "<f8", (N,)), ("settling_time", "<f8"),
                          ("settling_time_error_bound", "<f8"),
                          ("settling_time_error_estimate", "<f8"),
                          ("epsilon_settling_times", "<f8", (len(EPSILONS),)),
                          ("final_residual", "<f8"), ("max_abs_u", "<f8"), ("steps", "<i8"),
                          ("rhs_evaluations", "<i8"), ("events", "<i8"), ("status", "<i4")])
        table = np.zeros(total, dtype=dtype)
        for key in ("index", "cell", "status", "settling_time", "final_residual"):
            table[key] = runs[key]
        rng = np.random.default_rng(7)
        table["seed"] = rng.integers(0, 2 ** 63, total, dtype=np.uint64)
        table["x0"] = rng.standard_normal((total, N))
        settled = runs["status"] == 0
        table["settling_time_error_bound"] = np.where(settled, 1e-12, np.nan)
        table["settling_time_error_estimate"] = np.where(settled, 3e-12, np.nan)
        table["epsilon_settling_times"] = np.where(
            settled[:, None], runs["settling_time"][:, None] - 1e-3 * np.arange(len(EPSILONS)),
            np.nan)
        table["max_abs_u"] = rng.uniform(0.1, 10.0, total)
        table["steps"], table["rhs_evaluations"], table["events"] = 400, 650, 4
        messages = [(i, "max_steps (20000) reached" if st == 2 else "event limit")
                    for i, st in zip(runs["index"], runs["status"]) if st in (2, 3)]
        # Written in the order of a resumed sweep (not by index): the reader must sort.
        order = np.concatenate([np.arange(written)[::-1], np.arange(written, total)])
        stored = table[order][:written]
        if garbage_rows:
            junk = np.zeros(garbage_rows, dtype=dtype)
            junk["cell"] = 10 ** 6  # a cell that does not exist: must be ignored
            stored = np.concatenate([stored, junk])
        chunk_rows = 16
        r = f.create_dataset("runs", data=stored, maxshape=(None,), chunks=(chunk_rows,),
                             shuffle=True, compression="gzip", compression_opts=4)
        r.attrs["rows_written"] = np.uint64(written)
        written_set = set(int(i) for i in stored["index"][:written])
        kept = [(i, m) for i, m in messages if int(i) in written_set]
        f.create_dataset("messages", data=np.array(kept, dtype=[("index", "<u8"), ("message", string)]),
                         maxshape=(None,), chunks=(64,))
        r.attrs["messages_written"] = np.uint64(len(kept))
        r.attrs["epsilons"] = EPSILONS
        r.attrs.create("status_codes", "0 settled, 1 not_settled, 2 solver_failure, "
                       "3 event_limit", dtype=string)
        r.attrs["chunk_rows"] = np.uint64(chunk_rows)

        if with_statistics:
            present = {k: v[:written] for k, v in runs.items()}
            present = {k: v[np.argsort(present["index"])] for k, v in present.items()}
            g = c.create_group("statistics")
            g.attrs["complete"] = np.int32(1 if written == total else 0)
            g.attrs["quantile_levels"] = LEVELS
            g.attrs.create("quantile_method", "linear interpolation between order statistics "
                           "(numpy default 'linear', type 7)", dtype=string)
            g.attrs["std_ddof"] = np.int32(0)
            g.attrs.create("histogram_range", "equal-width bins on [0, horizon]; bin k: "
                           "edges[k] <= t < edges[k+1], the last bin closed", dtype=string)
            for key, value in statistics(present, cells).items():
                g[key] = value
    return runs


def write_run_file(path):
    """A (tiny) ptsim run file: not a sweep file."""
    with h5py.File(path, "w") as f:
        f.attrs["format"] = "ptsim run file"
        f.attrs["format_version"] = np.int32(1)
        f.create_group("scenario").attrs["yaml"] = "name: a_run\n"
        f.create_group("design").attrs["T"] = 1.0
        g = f.create_group("runs").create_group("0")
        g["t"] = np.linspace(0, 1, 11)


STUDY_AXES = [("controller", ["ct", "fxt"]), ("disturbance_amplitude", [0.0, 1.0]),
              ("noise_amplitude", [0.0, 1e-3, 1e-2])]
ROBUSTNESS_AXES = [("controller", ["ct", "fxt", "tv", "lin"]),
                   ("disturbance_amplitude", [0.0, 1.0]),
                   ("noise_amplitude", [0.0, 1e-4, 1e-3, 1e-2])]
FIGURES = ("settling_histograms", "settling_ecdf", "residual_vs_noise", "failures")


class SweepPlotsTest(unittest.TestCase):
    @classmethod
    def setUpClass(cls):
        cls.sp = load_module()
        cls.pf = cls.sp.pf  # tools/ptsim_files.py, the reader sweep_plots uses

    def setUp(self):
        self._tmp = tempfile.TemporaryDirectory(prefix="sweep_plots_test_")
        self.tmp = self._tmp.name

    def tearDown(self):
        self._tmp.cleanup()

    def assertPng(self, path):
        self.assertTrue(os.path.isfile(path), f"{path} not written")
        with open(path, "rb") as f:
            self.assertEqual(f.read(8), PNG_SIGNATURE, f"{path} is not a PNG")
        self.assertGreater(os.path.getsize(path), 10_000, f"{path} is suspiciously small")
        image = matplotlib.image.imread(path)
        self.assertGreaterEqual(image.shape[0], 200)
        self.assertGreaterEqual(image.shape[1], 200)

    def expected(self, stem, names, out=None):
        return [os.path.join(out or self.tmp, f"{stem}_{n}.png") for n in names]

    def plot(self, h5, out=None, pdf=False):
        out = out or self.tmp
        written = self.sp.plot_sweep(h5, out, pdf=pdf)
        for p in written:
            if p.endswith(".png"):
                self.assertPng(p)
        return written

    def test_full_sweep_every_figure(self):
        h5 = os.path.join(self.tmp, "study.h5")
        write_sweep_file(h5, STUDY_AXES)
        self.assertTrue(self.pf.is_sweep_file(h5))
        data = self.pf.read_sweep(h5)
        self.assertEqual(data["statistics_source"], "file")
        self.assertEqual(data["name"], "synthetic_sweep")
        self.assertEqual(data["cells"], 12)
        self.assertEqual(data["varying"], ["controller", "disturbance_amplitude",
                                           "noise_amplitude"])
        self.assertEqual(self.sp.cell_label(data, 5), "ct, dist 1, noise 0.01")
        self.assertEqual(self.sp.cell_label(data, 6), "fxt, dist 0, noise 0")
        self.assertEqual(int(data["stats"]["settled"][11]), 0)  # the cell that never settles
        written = self.plot(h5)
        self.assertEqual(written, self.expected("study", FIGURES))

    def test_statistics_from_runs_match_the_files(self):
        # The fallback of an interrupted sweep computes what the engine writes (definitions of
        # engine/sweep/statistics.hpp, as written by this test's statistics()).
        h5 = os.path.join(self.tmp, "study.h5")
        write_sweep_file(h5, STUDY_AXES)
        data = self.pf.read_sweep(h5)
        computed = self.pf.statistics_from_runs(data)
        for key in ("runs", "settled", "not_settled", "failed", "count", "histogram"):
            np.testing.assert_array_equal(computed[key], data["stats"][key], err_msg=key)
        for key in ("histogram_edges", "quantiles", "final_residual_quantiles"):
            np.testing.assert_allclose(computed[key], data["stats"][key], rtol=1e-12,
                                       equal_nan=True, err_msg=key)
        self.assertEqual(int(computed["count"].sum()), int(computed["settled"].sum()) - 1)

    def test_interrupted_sweep_without_statistics(self):
        h5 = os.path.join(self.tmp, "interrupted.h5")
        write_sweep_file(h5, STUDY_AXES, with_statistics=False, rows_written=150,
                         garbage_rows=7)
        data = self.pf.read_sweep(h5)
        self.assertEqual(data["statistics_source"], "runs")
        self.assertEqual(len(data["runs"]["index"]), 150)  # rows beyond rows_written ignored
        np.testing.assert_array_equal(data["runs"]["index"], np.arange(150))
        self.assertEqual(int(data["stats"]["runs"].sum()), 150)
        self.assertEqual(int(data["stats"]["runs"][7]), 10)  # cell 7 half done
        self.assertEqual(int(data["stats"]["runs"][11]), 0)  # cells 8-11 never started
        written = self.plot(h5)
        self.assertEqual(written, self.expected("interrupted", FIGURES))

    def test_one_cell_sweep(self):
        h5 = os.path.join(self.tmp, "one_cell.h5")
        write_sweep_file(h5, [], name="single")
        data = self.pf.read_sweep(h5)
        self.assertEqual(data["cells"], 1)
        self.assertEqual(data["varying"], [])
        written = self.plot(h5)
        # No noise axis: no residual-vs-noise figure.
        self.assertEqual(written, self.expected("one_cell", ("settling_histograms",
                                                             "settling_ecdf", "failures")))

    def test_robustness_study_layout_32_cells(self):
        h5 = os.path.join(self.tmp, "robustness.h5")
        write_sweep_file(h5, ROBUSTNESS_AXES, name="robustness_study", runs_per_cell=10)
        data = self.pf.read_sweep(h5)
        self.assertEqual(data["cells"], 32)
        self.assertEqual(len(self.sp.grouped_panels(data)), 8)  # 2 dist x 4 noise panels
        written = self.plot(h5, pdf=True)
        self.assertEqual([p for p in written if p.endswith(".png")],
                         self.expected("robustness", FIGURES))
        for p in written:
            if p.endswith(".pdf"):
                with open(p, "rb") as f:
                    self.assertEqual(f.read(4), b"%PDF")
        self.assertEqual(len(written), 2 * len(FIGURES))

    def test_single_axis_many_cells_pages(self):
        # 20 noise amplitudes and no other axis: nothing to group by, so the histograms of the
        # 20 cells take one panel each, on 2 pages of up to 16 panels; the ECDF has panels of
        # 8 consecutive cells.
        h5 = os.path.join(self.tmp, "many.h5")
        write_sweep_file(h5, [("noise_amplitude", [0.0] + list(np.logspace(-5, -2, 19)))],
                         runs_per_cell=5)
        written = self.plot(h5)
        names = [os.path.basename(p) for p in written]
        self.assertIn("many_settling_histograms.png", names)
        self.assertIn("many_settling_histograms_2.png", names)
        self.assertNotIn("many_settling_histograms_3.png", names)
        self.assertIn("many_residual_vs_noise.png", names)
        self.assertIn("many_failures.png", names)

    def test_is_sweep_file_rejects_other_files(self):
        run = os.path.join(self.tmp, "run.h5")
        write_run_file(run)
        self.assertFalse(self.pf.is_sweep_file(run))
        foreign = os.path.join(self.tmp, "foreign.h5")
        with h5py.File(foreign, "w") as f:
            f["data"] = np.zeros(3)
        self.assertFalse(self.pf.is_sweep_file(foreign))
        text = os.path.join(self.tmp, "notes.txt")
        with open(text, "w") as f:
            f.write("not a data file\n")
        self.assertFalse(self.pf.is_sweep_file(text))
        self.assertFalse(self.pf.is_sweep_file(os.path.join(self.tmp, "missing.h5")))
        self.assertFalse(self.pf.is_sweep_file(self.tmp))
        with self.assertRaises(self.pf.BadInput):
            self.pf.read_sweep(run)

    def test_command_line(self):
        h5 = os.path.join(self.tmp, "study.h5")
        write_sweep_file(h5, STUDY_AXES)
        out = os.path.join(self.tmp, "dir with spaces")
        res = subprocess.run([sys.executable, script(), h5, "-o", out, "--pdf"],
                             capture_output=True, text=True, timeout=300)
        self.assertEqual(res.returncode, 0, res.stderr)
        pngs = self.expected("study", FIGURES, out)
        self.assertEqual([p for p in res.stdout.split("\n") if p.endswith(".png")], pngs)
        for p in pngs:
            self.assertPng(p)
        run = os.path.join(self.tmp, "run.h5")
        write_run_file(run)
        for bad, message in ((run, "not a ptsim sweep file"),
                             (os.path.join(self.tmp, "missing.h5"), "no such file")):
            res = subprocess.run([sys.executable, script(), bad, "-o", out],
                                 capture_output=True, text=True, timeout=300)
            self.assertEqual(res.returncode, 2, res.stderr)
            self.assertIn(message, res.stderr)
        res = subprocess.run([sys.executable, script()], capture_output=True, text=True,
                             timeout=60)
        self.assertEqual(res.returncode, 2)  # usage error


if __name__ == "__main__":
    if len(sys.argv) < 2 or sys.argv[1].startswith("-"):
        print("usage: sweep_plots_test.py SOURCE_DIR [unittest options]", file=sys.stderr)
        sys.exit(2)
    SOURCE_DIR = os.path.abspath(sys.argv[1])
    unittest.main(argv=[sys.argv[0], "-v", *sys.argv[2:]])
