#!/usr/bin/python3
"""Tests of tools/ptsim_files.py, the module the tools share (readers, format checks, style).

    /usr/bin/python3 tests/tools/ptsim_files_test.py SOURCE_DIR

Files are written here with h5py in the layouts of engine/io/run_file.hpp and
engine/io/sweep_file.hpp. The tools import the module and it imports none of them (checked on
the source). Exit code 77 (CTest SKIP_RETURN_CODE) if numpy, h5py or matplotlib is missing.
"""

import ast
import os
import sys
import tempfile
import unittest

try:
    import h5py
    import numpy as np
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
except ImportError as e:
    print(f"skipped: {e} (run with /usr/bin/python3)")
    sys.exit(77)

SOURCE_DIR = None  # set in __main__
pf = None          # tools/ptsim_files.py, imported in __main__


def write_run_file(path, design_attrs=None, plant_attrs=None, n=2, m=1, yaml="name: r\n"):
    with h5py.File(path, "w") as f:
        f.attrs["format"] = "ptsim run file"
        f.attrs["format_version"] = np.int32(1)
        f.create_group("scenario").attrs["yaml"] = yaml
        d = f.create_group("design")
        d.attrs["T"] = 1.0
        d["A"], d["B"], d["Gd"] = np.zeros((n, n)), np.zeros((n, m)), np.eye(n)
        for k, v in (design_attrs or {}).items():
            d.attrs[k] = v
        if plant_attrs is not None:
            p = f.create_group("plant")
            for k, v in plant_attrs.items():
                p.attrs[k] = v
        f.create_group("runs")


class ScenarioValueTest(unittest.TestCase):
    TEXT = ("# a comment\n"
            "name: oscillator_sampled  # trailing comment\n"
            "plant:\n"
            "  A: [[0, 1], [-1, 0]]\n"
            "sampling:\n"
            "  scheme: consistent\n"
            "  period: 0.01\n"
            "noise: {kind: random, amplitude: 1.0e-3}\n"
            "sweep:\n"
            "  grid:\n"
            "    noise_amplitude: [0, 1.0e-3]\n"
            "  histogram_bins: 40\n"
            "horizon: 1.5\n")

    def test_block_and_flow_values(self):
        v = pf.scenario_value
        self.assertEqual(v(self.TEXT, "name"), "oscillator_sampled")
        self.assertEqual(v(self.TEXT, "sampling.scheme"), "consistent")
        self.assertEqual(pf.scenario_number(self.TEXT, "sampling.period"), 0.01)
        self.assertEqual(v(self.TEXT, "noise.kind"), "random")
        self.assertEqual(v(self.TEXT, "noise.amplitude"), "1.0e-3")
        # a key of the same name deeper down is not the sweep's own key
        self.assertEqual(v(self.TEXT, "sweep.histogram_bins"), "40")
        self.assertIsNone(v(self.TEXT, "sweep.noise_amplitude"))
        self.assertEqual(pf.scenario_number(self.TEXT, "horizon"), 1.5)
        self.assertIsNone(v(self.TEXT, "period"))  # not a top-level key
        self.assertIsNone(v(self.TEXT, "sampling.nothing"))
        self.assertIsNone(v(self.TEXT, "name.sub"))  # a scalar, not a mapping
        self.assertEqual(pf.scenario_number(self.TEXT, "missing", 50), 50)


class StatusCodesTest(unittest.TestCase):
    def test_codes_come_from_the_attribute(self):
        codes = pf.status_codes({"status_codes": "3 settled, 2 not_settled, 1 solver_failure, "
                                                 "0 event_limit"}, "f.h5", "/runs")
        self.assertEqual(codes, {"settled": 3, "not_settled": 2, "solver_failure": 1,
                                 "event_limit": 0})

    def test_bad_or_missing_attribute(self):
        for attrs, message in (({}, "lacks the attribute status_codes"),
                               ({"status_codes": "settled 0"}, "expected \"<code> <name>"),
                               ({"status_codes": "0 settled, 1 not_settled"}, "lacks "
                                                                             "solver_failure")):
            with self.subTest(attrs=attrs):
                with self.assertRaises(pf.BadInput) as cm:
                    pf.status_codes(attrs, "f.h5", "/runs")
                self.assertIn(message, str(cm.exception))
                self.assertIn("f.h5: /runs", str(cm.exception))


class ReaderTest(unittest.TestCase):
    def setUp(self):
        self._tmp = tempfile.TemporaryDirectory(prefix="ptsim_files_test_")
        self.tmp = self._tmp.name

    def tearDown(self):
        self._tmp.cleanup()

    def test_labels_default_from_design_and_from_plant(self):
        path = os.path.join(self.tmp, "run.h5")
        write_run_file(path)
        labels = pf.read_run_file(path)["labels"]
        self.assertEqual((labels["state_names"], labels["input_names"], labels["named"]),
                         (["x_1", "x_2"], ["u_1"], False))
        write_run_file(path, design_attrs={"state_names": ["q", "v"]},
                       plant_attrs={"input_units": ["N"]})
        labels = pf.read_run_file(path)["labels"]
        self.assertEqual((labels["state_names"], labels["input_units"], labels["named"]),
                         (["q", "v"], ["N"], True))
        self.assertEqual(labels["state_units"], ["", ""])

    def test_labels_of_the_wrong_size(self):
        path = os.path.join(self.tmp, "run.h5")
        write_run_file(path, design_attrs={"input_names": ["a", "b"]})
        with self.assertRaises(pf.BadInput) as cm:
            pf.read_run_file(path)
        self.assertIn("/design attribute input_names has 2 entries, expected m = 1",
                      str(cm.exception))

    def test_format_checks(self):
        run = os.path.join(self.tmp, "run.h5")
        write_run_file(run)
        self.assertEqual(pf.file_kind(run), "run_file")
        old = os.path.join(self.tmp, "old.h5")
        write_run_file(old)
        with h5py.File(old, "r+") as f:
            f.attrs["format_version"] = np.int32(0)
        with self.assertRaises(pf.BadInput) as cm:
            pf.read_run_file(old)
        self.assertIn("format_version 0", str(cm.exception))
        sweep = os.path.join(self.tmp, "sweep.h5")
        with h5py.File(sweep, "w") as f:
            f.attrs["format"] = "ptsim sweep file"
        self.assertEqual(pf.file_kind(sweep), "sweep_file")
        self.assertTrue(pf.is_sweep_file(sweep))
        self.assertFalse(pf.is_sweep_file(run))
        json_path = os.path.join(self.tmp, "b.json")
        with open(json_path, "w") as f:
            f.write("{}")
        self.assertEqual(pf.file_kind(json_path), "benchmark_json")
        for path, message in ((os.path.join(self.tmp, "none.h5"), "no such file"),
                              (self.tmp, "not a regular file")):
            with self.assertRaises(pf.BadInput) as cm:
                pf.file_kind(path)
            self.assertIn(message, str(cm.exception))


class StyleTest(unittest.TestCase):
    def test_row_norms_do_not_underflow(self):
        # Ground truth: ||(3, 4) s||_2 = 5 s exactly in binary for s = 2^-600 (squaring it
        # would give 2^-1200, below the smallest double); a zero row stays 0.
        s = 2.0 ** -600
        x = np.array([[3 * s, 4 * s], [0.0, 0.0], [3.0, 4.0]])
        self.assertEqual(list(pf.row_norms(x)), [5 * s, 0.0, 5.0])
        self.assertEqual(float(np.linalg.norm(x[0])), 0.0)  # why row_norms exists

    def test_log_floor(self):
        values = [1.0, 1e-3, 0.0, 1e-160]
        self.assertEqual(pf.log_floor(values), 1e-161)  # one decade below the smallest
        self.assertEqual(pf.log_floor(values, clip=True), 10.0 ** -pf.LOG_AXIS_DECADES)
        self.assertEqual(pf.log_floor([0.0]), 1e-16)

    def test_line_colours_avoid_the_markers(self):
        to_rgba = matplotlib.colors.to_rgba
        markers = {to_rgba(c) for c in pf.MARKER_COLOURS}
        for j in range(30):
            colour, _ = pf.line_style(j)
            self.assertNotIn(to_rgba(colour), markers)
        # 7 colours x 4 line styles: the first 28 lines are all distinct
        self.assertEqual(len({pf.line_style(j) for j in range(28)}), 28)

    def test_tidy_log_axis_labels_decades_only(self):
        fig, ax = plt.subplots()
        ax.loglog([1e-12, 1.0], [0.2, 0.4])
        pf.tidy_log_axis(ax, "x")
        pf.tidy_log_axis(ax, "y")
        fig.canvas.draw()
        minor_x = [t.get_text() for t in ax.xaxis.get_minorticklabels() if t.get_text()]
        self.assertEqual(minor_x, [])
        # under a decade (0.2 to 0.4): plain 1-2-5 labels, not 2x10^-1 3x10^-1 4x10^-1
        texts = [t.get_text() for t in ax.yaxis.get_majorticklabels() if t.get_text()]
        self.assertTrue(texts and all("10^" not in t and "times" not in t for t in texts), texts)
        plt.close(fig)


class ImportGraphTest(unittest.TestCase):
    def imports(self, name):
        with open(os.path.join(SOURCE_DIR, "tools", name + ".py"), encoding="utf-8") as f:
            tree = ast.parse(f.read())
        found = set()
        for node in ast.walk(tree):
            if isinstance(node, ast.Import):
                found |= {a.name for a in node.names}
            elif isinstance(node, ast.ImportFrom) and node.module:
                found.add(node.module)
        return found

    def test_no_import_cycle(self):
        tools = {"ptsim_files", "ptsim_plot", "sweep_plots", "results_table"}
        self.assertEqual(self.imports("ptsim_files") & tools, set())
        for name in ("ptsim_plot", "sweep_plots", "results_table"):
            self.assertIn("ptsim_files", self.imports(name), name)
        self.assertEqual(self.imports("sweep_plots") & tools, {"ptsim_files"})
        self.assertEqual(self.imports("results_table") & tools, {"ptsim_files"})


if __name__ == "__main__":
    if len(sys.argv) < 2 or sys.argv[1].startswith("-"):
        print("usage: ptsim_files_test.py SOURCE_DIR [unittest options]", file=sys.stderr)
        sys.exit(2)
    SOURCE_DIR = os.path.abspath(sys.argv[1])
    sys.dont_write_bytecode = True
    sys.path.insert(0, os.path.join(SOURCE_DIR, "tools"))
    import ptsim_files as pf  # noqa: E402
    unittest.main(argv=[sys.argv[0], "-v", *sys.argv[2:]])
