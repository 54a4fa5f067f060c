#!/usr/bin/python3
"""Tests of tools/ptsim_plot.py (and, with --plot-command, of `ptsim plot`).

    /usr/bin/python3 tests/tools/ptsim_plot_test.py --ptsim build/ptsim --source-dir . [--plot-command]

Run files come from the real `ptsim run` on shipped scenarios, plus one written with h5py
directly (two runs, one not settled, one with an exit from the origin) so that the reader is
tested against the documented layout (engine/io/run_file.hpp) independently of the engine.
Exit code 77 (CTest SKIP_RETURN_CODE) if numpy, h5py or matplotlib is missing.
"""

import argparse
import json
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

PNG_SIGNATURE = b"\x89PNG\r\n\x1a\n"
ARGS = None  # set in __main__


def script():
    return os.path.join(ARGS.source_dir, "tools", "ptsim_plot.py")


def plot(*args):
    return subprocess.run([sys.executable, script(), *args], capture_output=True, text=True,
                          timeout=300)


def ptsim(*args):
    return subprocess.run([ARGS.ptsim, *args], capture_output=True, text=True, timeout=300)


def write_benchmark_json(path, rows, extra=()):
    benchmarks = []
    for k, (settling, trajectory) in rows:
        benchmarks.append({
            "name": f"BM_SettlingAccuracyVsRtol/{k}", "run_type": "iteration",
            "cpu_time": 100.0 * k, "real_time": 110.0 * k, "time_unit": "us",
            "rtol": 10.0 ** -k, "settling_error": settling, "trajectory_error": trajectory,
            "steps": 50.0 * k, "rhs_evals": 80.0 * k})
    benchmarks += list(extra)
    with open(path, "w") as f:
        json.dump({"context": {"date": "2024-01-01T00:00:00", "num_cpus": 2},
                   "benchmarks": benchmarks}, f)


def write_synthetic_run_file(path):
    """Two runs in the documented layout: run 0 settled at 1.0 (with an earlier arrival and
    exit), run 1 not settled; n = 2, m = 1."""
    t = np.linspace(0.0, 2.0, 201)
    x0 = np.array([0.2, 0.0])
    with h5py.File(path, "w") as f:
        f.attrs["format"] = "ptsim run file"
        f.attrs["format_version"] = np.int32(1)
        f.create_group("scenario").attrs["yaml"] = "name: synthetic_two_runs\nT: 1.0\n"
        d = f.create_group("design")
        d.attrs["T"] = 1.0
        d["A"] = np.array([[0.0, 1.0], [-1.0, 0.0]])
        runs = f.create_group("runs")
        for i, settled in enumerate((True, False)):
            g = runs.create_group(str(i))
            r = np.clip(1.0 - t, 0.0, None) if settled else 0.5 + 0.1 * np.sin(t)
            x = np.outer(r, x0)
            g["t"], g["x"], g["x_measured"] = t, x, x + 1e-3
            g["u"], g["r"] = -r[:, None], r
            g.attrs["x0"] = x0 * (10.0 ** i)
            g.attrs["status"] = "settled" if settled else "not_settled"
            g.attrs["message"] = ""
            g.attrs["settling_time"] = 1.0 if settled else np.nan
            g.attrs["settling_time_error_bound"] = 1e-12 if settled else np.nan
            g.attrs["arrival_times"] = np.array([0.5, 1.0]) if settled else np.zeros(0)
            g.attrs["exit_times"] = np.array([0.55]) if settled else np.zeros(0)
            g.attrs["epsilons"] = np.array([1e-3])
            g.attrs["epsilon_settling_times"] = np.array([0.999 if settled else np.nan])
            g.attrs["final_residual"] = 0.0 if settled else 0.05
            g.attrs["max_abs_u"] = 1.0
            for k in ("steps", "rhs_evaluations", "events", "reinitializations"):
                g.attrs[k] = np.int64(10)


class PlotTest(unittest.TestCase):
    def setUp(self):
        self._tmp = tempfile.TemporaryDirectory(prefix="ptsim_plot_test_")
        self.tmp = self._tmp.name

    def tearDown(self):
        self._tmp.cleanup()

    def assertPng(self, path):
        self.assertTrue(os.path.isfile(path), f"{path} not written")
        with open(path, "rb") as f:
            head = f.read(8)
        self.assertEqual(head, PNG_SIGNATURE, f"{path} is not a PNG")
        self.assertGreater(os.path.getsize(path), 10_000, f"{path} is suspiciously small")

    def run_scenario(self, name):
        h5 = os.path.join(self.tmp, name + ".h5")
        res = ptsim("run", "--quiet", os.path.join(ARGS.source_dir, "scenarios", name + ".yaml"),
                    "-o", h5)
        self.assertEqual(res.returncode, 0, res.stderr)
        return h5

    def test_run_file_one_png_per_run(self):
        h5 = self.run_scenario("oscillator_nominal")
        out = os.path.join(self.tmp, "figures")
        res = plot(h5, "-o", out)
        self.assertEqual(res.returncode, 0, res.stderr)
        png = os.path.join(out, "oscillator_nominal_run0.png")
        self.assertPng(png)
        self.assertEqual(res.stdout.split(), [png])  # one run: no summary
        self.assertEqual(sorted(os.listdir(out)), ["oscillator_nominal_run0.png"])

    def test_default_output_dir_is_the_inputs_and_pdf(self):
        h5 = self.run_scenario("oscillator_noise_x0_0.2")
        res = plot(h5, "--pdf")
        self.assertEqual(res.returncode, 0, res.stderr)
        self.assertPng(os.path.join(self.tmp, "oscillator_noise_x0_0.2_run0.png"))
        with open(os.path.join(self.tmp, "oscillator_noise_x0_0.2_run0.pdf"), "rb") as f:
            self.assertEqual(f.read(4), b"%PDF")

    def test_many_runs_without_samples_give_a_summary(self):
        h5 = self.run_scenario("oscillator_nominal_many")
        res = plot(h5, "-o", self.tmp)
        self.assertEqual(res.returncode, 0, res.stderr)
        self.assertPng(os.path.join(self.tmp, "oscillator_nominal_many_summary.png"))
        self.assertFalse([n for n in os.listdir(self.tmp) if "_run" in n])
        self.assertIn("without samples", res.stderr)

    def test_delayed_run_reads_and_plots_the_predictor(self):
        # An input-delay run holds y beside x (engine/io/run_file.hpp). Ground truth: in the
        # nominal loop y(t) = x(t + tau) (Theorem thm:PT_predictor's proof); tau = 0.5 is 500
        # samples of 0.001, and both come from CVODE at rtol 1e-12: 1e-10 * |x0| = 2e-11.
        import importlib.util
        h5 = self.run_scenario("oscillator_delay_continuous_x0_0.2")
        spec = importlib.util.spec_from_file_location("ptsim_plot", script())
        module = importlib.util.module_from_spec(spec)
        spec.loader.exec_module(module)
        run = module.read_run_file(h5)["runs"][0]
        self.assertEqual(run["y"].shape, run["x"].shape)
        self.assertLess(np.abs(run["y"][:-500] - run["x"][500:]).max(), 2e-11)
        res = plot(h5, "-o", self.tmp)
        self.assertEqual(res.returncode, 0, res.stderr)
        self.assertPng(os.path.join(self.tmp, "oscillator_delay_continuous_x0_0.2_run0.png"))

    def test_synthetic_file_in_the_documented_layout(self):
        h5 = os.path.join(self.tmp, "synthetic.h5")
        write_synthetic_run_file(h5)
        res = plot(h5, "-o", self.tmp)
        self.assertEqual(res.returncode, 0, res.stderr)
        for name in ("synthetic_run0.png", "synthetic_run1.png", "synthetic_summary.png"):
            self.assertPng(os.path.join(self.tmp, name))

    def test_benchmark_json(self):
        path = os.path.join(self.tmp, "bench.json")
        aggregate = {"name": "BM_SettlingAccuracyVsRtol/6_mean", "run_type": "aggregate"}
        other = {"name": "BM_NominalOscillatorRun", "run_type": "iteration", "cpu_time": 1.0}
        write_benchmark_json(path, [(6, (4e-7, 5e-5)), (9, (1e-9, 2e-7)), (13, (0.0, 3e-11))],
                             extra=[aggregate, other])
        res = plot(path, "-o", self.tmp)
        self.assertEqual(res.returncode, 0, res.stderr)
        self.assertPng(os.path.join(self.tmp, "bench_rtol.png"))

    def test_bad_inputs_exit_2(self):
        text = os.path.join(self.tmp, "notes.txt")
        with open(text, "w") as f:
            f.write("not a data file\n")
        foreign = os.path.join(self.tmp, "foreign.h5")
        with h5py.File(foreign, "w") as f:
            f["data"] = np.zeros(3)
        no_bench = os.path.join(self.tmp, "nobench.json")
        with open(no_bench, "w") as f:
            json.dump({"context": {}}, f)
        other_bench = os.path.join(self.tmp, "other.json")
        write_benchmark_json(other_bench, [])
        broken = os.path.join(self.tmp, "broken.json")
        with open(broken, "w") as f:
            f.write("{\"benchmarks\": [")
        cases = {
            os.path.join(self.tmp, "missing.h5"): "no such file",
            self.tmp: "not a regular file",
            text: "unrecognised file",
            foreign: "not a ptsim run file",
            no_bench: "benchmarks",
            other_bench: "no BM_SettlingAccuracyVsRtol",
            broken: "not valid JSON",
        }
        for path, message in cases.items():
            with self.subTest(path=path):
                res = plot(path, "-o", os.path.join(self.tmp, "out"))
                self.assertEqual(res.returncode, 2, res.stderr)
                self.assertIn(message, res.stderr)
        self.assertEqual(plot().returncode, 2)  # usage error

    def test_plot_command(self):
        if not ARGS.plot_command:
            self.skipTest("--plot-command not given")
        h5 = self.run_scenario("oscillator_nominal")
        out = os.path.join(self.tmp, "dir with spaces")
        res = ptsim("plot", h5, "-o", out)
        self.assertEqual(res.returncode, 0, res.stderr)
        self.assertPng(os.path.join(out, "oscillator_nominal_run0.png"))
        res = ptsim("plot", os.path.join(self.tmp, "missing.h5"))
        self.assertEqual(res.returncode, 2)
        self.assertIn("no such file", res.stderr)


if __name__ == "__main__":
    parser = argparse.ArgumentParser()
    parser.add_argument("--ptsim", required=True, help="the ptsim program")
    parser.add_argument("--source-dir", required=True, help="the repository")
    parser.add_argument("--plot-command", action="store_true",
                        help="also test the `ptsim plot` subcommand")
    ARGS, rest = parser.parse_known_args()
    unittest.main(argv=[sys.argv[0], "-v", *rest])
