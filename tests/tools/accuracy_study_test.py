#!/usr/bin/python3
"""Tests of the settling-time accuracy statistics of a sweep file and of tools/accuracy_study.py.

    /usr/bin/python3 tests/tools/accuracy_study_test.py PTSIM_EXE SOURCE_DIR

A small accuracy sweep of the paper's oscillator is run with the real ptsim (rtol 1e-6, 1e-10 x
continuous, consistent x h 0.1, 0.01, 3 runs per cell, integrator.error_estimate on). Ground
truth: the /runs table read with h5py and the definitions of engine/sweep/statistics.hpp
computed here with numpy, independently of the engine's C++ (CellStatisticsAccumulator) and of
tools/accuracy_study.py (which pools cells). Exit code 0 on success, 1 on failure, 77 (CTest
SKIP_RETURN_CODE) if numpy, h5py or matplotlib is missing.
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
    import matplotlib  # noqa: F401
except ImportError as e:
    print(f"skipped: {e} (run with /usr/bin/python3)")
    sys.exit(77)

PTSIM = SOURCE_DIR = None  # set in __main__
SCENARIO = """name: accuracy_test
plant:
  A: [[0, 1], [-1, 0]]
  B: [[0], [1]]
T: 1.0
design:
  K0: [[1, 0]]
  Gd: [[2, 0], [0, 1]]
  X: [[1, -2], [-2, 5.5]]
  K: [[-5.5, -3]]
controller:
  kind: ct
initial_states:
  - [0.2, 0]
horizon: 1.5
integrator:
  error_estimate: true
seed: 4
sweep:
  runs_per_cell: 3
  initial_state:
    magnitude: {kind: log_uniform, min: 1.0e-3, max: 1.0e3}
  grid:
    sampling_scheme: [continuous, consistent]
    sampling_period: [0.1, 0.01]
    rtol: [1.0e-6, 1.0e-10]
"""


def load(name):
    spec = importlib.util.spec_from_file_location(name, os.path.join(SOURCE_DIR, "tools", name + ".py"))
    module = importlib.util.module_from_spec(spec)
    sys.path.insert(0, os.path.join(SOURCE_DIR, "tools"))
    spec.loader.exec_module(module)
    return module


class AccuracyStudyTest(unittest.TestCase):
    @classmethod
    def setUpClass(cls):
        cls.tmp = tempfile.TemporaryDirectory()
        yaml = os.path.join(cls.tmp.name, "accuracy_test.yaml")
        with open(yaml, "w") as f:
            f.write(SCENARIO)
        cls.h5 = os.path.join(cls.tmp.name, "accuracy_test.h5")
        out = subprocess.run([PTSIM, "sweep", yaml, "-o", cls.h5, "-j", "1"], capture_output=True,
                             text=True, check=True)
        cls.summary = out.stdout

    @classmethod
    def tearDownClass(cls):
        cls.tmp.cleanup()

    def test_file_statistics_equal_numpy_on_the_runs_table(self):
        with h5py.File(self.h5) as f:
            r = f["runs"][:]
            s = f["cells/statistics"]
            T = f["cells/T"][:]
            edges = s["deviation_histogram_edges"][:]
            np.testing.assert_allclose(edges, 10.0 ** (-16 + np.arange(33) / 2), rtol=1e-15)
            for c in range(len(T)):
                m = (r["cell"] == c) & (r["status"] == 0)
                self.assertEqual(m.sum(), 3)  # every nominal run settles
                dev = np.abs(r["settling_time"][m] - T[c]) / T[c]
                est = r["settling_time_error_estimate"][m]
                self.assertEqual(s["relative_deviation_count"][c], 3)
                self.assertEqual(s["relative_deviation_max"][c], dev.max())
                # Same sorted values, numpy's "linear" quantiles: equal to rounding (1e-15 relative).
                np.testing.assert_allclose(s["relative_deviation_quantiles"][c],
                                           np.quantile(dev, s.attrs["quantile_levels"]), rtol=1e-15)
                np.testing.assert_allclose(s["relative_estimate_quantiles"][c],
                                           np.quantile(est / T[c], s.attrs["quantile_levels"]),
                                           rtol=1e-15)
                self.assertEqual(s["estimate_bounds"][c], int(np.sum(est >= np.abs(r["settling_time"][m] - T[c]))))
                inside = dev[(dev >= edges[0]) & (dev < edges[-1])]
                np.testing.assert_array_equal(s["deviation_histogram"][c], np.histogram(inside, edges)[0])
                self.assertEqual(s["deviation_below"][c], int(np.sum(dev < edges[0])))
                self.assertEqual(s["deviation_above"][c], int(np.sum(dev >= edges[-1])))

    def test_summary_prints_the_deviation_and_the_estimate(self):
        lines = [l for l in self.summary.splitlines() if l.startswith("cell ")]
        self.assertEqual(len(lines), 8)
        for l in lines:
            self.assertIn("|t_s - T|/T median ", l)
            self.assertIn(">= |t_s - T| in ", l)

    def test_accuracy_study_pools_the_cells_that_repeat_a_setting(self):
        study = load("accuracy_study").plant_study(self.h5)
        self.assertEqual([r["x"] for r in study["continuous"]], [1e-6, 1e-10])
        self.assertEqual([(r["scheme"], r["x"]) for r in study["sampled"]],
                         [("consistent", 0.1), ("consistent", 0.01)])
        with h5py.File(self.h5) as f:
            s = f["cells/statistics"]
            scheme = [v.decode() if isinstance(v, bytes) else v for v in f["cells/sampling_scheme"][:]]
            rtol, h = f["cells/rtol"][:], f["cells/sampling_period"][:]
            for row in study["continuous"]:
                cells = [c for c in range(8) if scheme[c] == "continuous" and rtol[c] == row["x"]]
                self.assertEqual(len(cells), 2)  # the two h values: h does not act
                self.assertEqual(row["runs"], 6)
                self.assertEqual(row["bounds"], int(sum(s["estimate_bounds"][c] for c in cells)))
                self.assertEqual(row["err"].max(), max(s["relative_deviation_max"][c] for c in cells))
            for row in study["sampled"]:
                cells = [c for c in range(8) if scheme[c] == "consistent" and h[c] == row["x"]]
                self.assertEqual(row["runs"], 6)  # the two rtol values: rtol does not act
                self.assertEqual(row["bounds"], int(sum(s["estimate_bounds"][c] for c in cells)))
        table = load("accuracy_study").table([study])
        self.assertEqual(table.count("| accuracy_test | rtol "), 2)
        self.assertEqual(table.count("| accuracy_test | consistent h "), 2)

    def test_figures_are_written(self):
        out = os.path.join(self.tmp.name, "figures")
        os.makedirs(out, exist_ok=True)
        png = os.path.join(out, "accuracy.png")
        md = os.path.join(out, "accuracy.md")
        subprocess.run([sys.executable, os.path.join(SOURCE_DIR, "tools", "accuracy_study.py"),
                        self.h5, "--figure", png, "--table", md], check=True, capture_output=True)
        self.assertGreater(os.path.getsize(png), 10000)
        subprocess.run([sys.executable, os.path.join(SOURCE_DIR, "tools", "sweep_plots.py"),
                        self.h5, "-o", out], check=True, capture_output=True)
        self.assertTrue(os.path.exists(os.path.join(out, "accuracy_test_deviation_histograms.png")))


if __name__ == "__main__":
    PTSIM, SOURCE_DIR = sys.argv[1], sys.argv[2]
    unittest.main(argv=sys.argv[:1], verbosity=2)
