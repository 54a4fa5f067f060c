#!/usr/bin/python3
"""Tests of tools/ptsim_plot.py (and, with --plot-command, of `ptsim plot`).

    /usr/bin/python3 tests/tools/ptsim_plot_test.py --ptsim build/ptsim --source-dir . [--plot-command]

Run files come from the real `ptsim run` on shipped scenarios, plus files written with h5py
directly, so that the reader and the figures are tested against the documented layout
(engine/io/run_file.hpp) independently of the engine: two runs (one not settled, one with an
exit from the origin); continuous runs with and without state and input names, with samples
dense near T, whose components follow the power laws of G_d in closed form; a sampled-data run
that lands on the origin after round-off values of 1e-100; a 6-state plant; many runs whose
settling times lie within one decade. The figures are inspected through matplotlib: the near-T
panel's data and reference slopes, legend texts, marker and line colours, legend and tick-label
placement.
Exit code 77 (CTest SKIP_RETURN_CODE) if numpy, h5py or matplotlib is missing.
"""

import argparse
import json
import math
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
    import matplotlib.colors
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


def load_plot_module():
    """tools/ptsim_plot.py as a module (its ptsim_files is tools/ptsim_files.py)."""
    sys.path.insert(0, os.path.join(ARGS.source_dir, "tools"))
    import importlib
    import ptsim_plot
    return importlib.reload(ptsim_plot)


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


# ---- synthetic run files with a closed-form trajectory -------------------------------------

T_SYNTH = 1.0
TURNS_PER_DECADE = 0.45  # the rotation of the synthetic x and u per decade of T - t


def dense_near_T_times(T=T_SYNTH, horizon=2.0, h=1e-3, start=0.9, floor=1e-12, per_decade=20):
    """The log_to_T grid of engine/simulation/output_grid.hpp, written out from its description
    (uniform below start T, N per decade of T - t down to floor T, T, uniform after T)."""
    j_last = int(math.floor(per_decade * math.log10((1 - start) / floor) + 1e-9))
    t = [k * h for k in range(int(math.ceil(start * T / h)) + 1) if k * h < start * T]
    t += list(T - (1 - start) * T * 10.0 ** (-np.arange(j_last + 1) / per_decade)) + [T]
    t += [k * h for k in range(int(T / h), int(horizon / h + 1e-6) + 1) if k * h > T]
    return np.array(t)


def write_closed_form_run_file(path, t, n=2, names=None, noise=False, sampled_period=None,
                               tiny_before_landing=False, runs=1):
    """Run files whose state is x_i = 0.2 (s/T)^lambda_i cos(phase + i), s = max(T - t, 0),
    phase = 2 pi 0.45 log10(s), with G_d = diag(n, ..., 1) (lambda_i = n + 1 - i): the
    components shrink at the powers of G_d's eigenvalues, as Theorem thm:PT_hom_control's
    closed loop does, and r = s/T. x = 0 exactly from T on. names = (state names, state units)
    on a /plant group, the input's name and unit on /design. noise: the scenario has
    measurement noise and x_measured = x + 1e-3; without, x_measured = x. sampled_period: the
    scenario is a consistent sampled-data scheme of that period; tiny_before_landing scales the
    state on (0.9 T, T) by 1e-100 (round-off before the landing). runs > 1: settling times
    spread over [0.2, 0.4] (one decade), for the summary figure."""
    s = np.clip(T_SYNTH - t, 0.0, None)
    phase = 2 * np.pi * TURNS_PER_DECADE * np.log10(np.where(s > 0, s, 1.0))
    lam = np.arange(n, 0, -1).astype(float)
    x = np.stack([0.2 * (s / T_SYNTH) ** lam[i] * np.cos(phase + i) for i in range(n)], axis=1)
    if tiny_before_landing:
        x[(t > 0.9 * T_SYNTH) & (t < T_SYNTH)] *= 1e-100
    u = (np.cos(phase) * (s > 0))[:, None]
    yaml = f"name: closed_form\nT: {T_SYNTH}\n"
    if noise:
        yaml += "noise:\n  kind: random\n  amplitude: 1.0e-3\n"
    if sampled_period:
        yaml += f"sampling:\n  scheme: consistent\n  period: {sampled_period}\n"
    with h5py.File(path, "w") as f:
        f.attrs["format"] = "ptsim run file"
        f.attrs["format_version"] = np.int32(1)
        f.create_group("scenario").attrs["yaml"] = yaml
        d = f.create_group("design")
        d.attrs["T"] = T_SYNTH
        d["Gd"], d["A"], d["B"] = np.diag(lam), np.zeros((n, n)), np.ones((n, 1))
        if names:
            plant = f.create_group("plant")
            plant.attrs["state_names"], plant.attrs["state_units"] = names
            d.attrs["input_names"], d.attrs["input_units"] = ["force F"], ["N"]
        group = f.create_group("runs")
        for i in range(runs):
            g = group.create_group(str(i))
            ts = T_SYNTH if runs == 1 else 0.2 * 2.0 ** (i / max(1, runs - 1))
            g["t"], g["x"], g["u"], g["r"] = t, x, u, s / T_SYNTH
            g["x_measured"] = x + 1e-3 if noise else x
            g.attrs["x0"] = x[0] * (1.0 + i)
            g.attrs["status"] = "settled"
            g.attrs["message"] = ""
            g.attrs["settling_time"] = ts
            g.attrs["settling_time_error_bound"] = 1e-12
            g.attrs["arrival_times"] = np.array([ts])
            g.attrs["exit_times"] = np.zeros(0)
            g.attrs["epsilons"] = np.array([1e-3])
            g.attrs["epsilon_settling_times"] = np.array([0.999])
            g.attrs["final_residual"] = 0.0
            g.attrs["max_abs_u"] = 1.0 + i
            for k in ("steps", "rhs_evaluations", "events", "reinitializations"):
                g.attrs[k] = np.int64(10)


def panel(fig, title_part):
    found = [ax for ax in fig.axes if title_part in ax.get_title()]
    assert len(found) == 1, f"{len(found)} panels titled ...{title_part}..."
    return found[0]


def legend_texts(ax):
    legend = ax.get_legend()
    return [t.get_text() for t in legend.get_texts()] if legend else []


def layout_problems(fig):
    """What a reader could not read, from one drawing of fig: pairs of tick labels of one axis
    whose boxes overlap by more than 1 pixel, and titles of the axes whose legend box intersects
    the axes' data area. ([], []) for a readable figure."""
    fig.canvas.draw()
    renderer = fig.canvas.get_renderer()
    overlaps, legends = [], []
    for ax in fig.axes:
        frame = ax.get_window_extent(renderer)
        for name, axis in (("x", ax.xaxis), ("y", ax.yaxis)):
            boxes = []
            for label in axis.get_ticklabels(which="both"):
                if not (label.get_visible() and label.get_text()):
                    continue
                box = label.get_window_extent(renderer)
                centre = (box.x0 + box.x1) / 2 if name == "x" else (box.y0 + box.y1) / 2
                lo, hi = (frame.x0, frame.x1) if name == "x" else (frame.y0, frame.y1)
                if lo - 1 <= centre <= hi + 1:  # a tick inside the view (drawn)
                    boxes.append((label.get_text(), box))
            for i in range(len(boxes)):
                for j in range(i + 1, len(boxes)):
                    a, b = boxes[i][1], boxes[j][1]
                    if (min(a.x1, b.x1) - max(a.x0, b.x0) > 1 and
                            min(a.y1, b.y1) - max(a.y0, b.y0) > 1):
                        overlaps.append((ax.get_title(), name, boxes[i][0], boxes[j][0]))
        legend = ax.get_legend()
        if legend is not None:
            a = legend.get_window_extent(renderer)
            if min(a.x1, frame.x1) > max(a.x0, frame.x0) and \
                    min(a.y1, frame.y1) > max(a.y0, frame.y0):
                legends.append(ax.get_title())
    return overlaps, legends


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

    def test_control_bound_against_the_engine(self):
        # u = K0 x + c K_T z with z^T P_T z = 1 (eq. PT_hom_control), so by Cauchy-Schwarz
        # |u - K0 x| <= c sqrt(K_T P_T^{-1} K_T^T) at every sample with x != 0, with equality
        # where z is aligned: the engine's run is the ground truth for the normalisation c the
        # figure uses. Tolerances: z is on the unit sphere to the homogeneous norm's accuracy
        # (1e-12, and rtol 1e-12 of the integration): 1e-9 relative; the 1000 samples of a
        # rotation of 1.5 turns come within 1 % of its extreme (a sample every < 1 degree).
        h5 = self.run_scenario("oscillator_nominal")
        module = load_plot_module()
        data = module.read_run_file(h5)
        run = data["runs"][0]
        bound = module.control_limit(data, run)
        self.assertEqual(bound.shape, (1,))
        moving = np.any(run["x"] != 0, axis=1)
        K0 = data["design"]["K0"]
        deviation = np.abs(run["u"][moving] - run["x"][moving] @ K0.T)[:, 0]
        self.assertLessEqual(deviation.max(), bound[0] * (1 + 1e-9))
        self.assertGreaterEqual(deviation.max(), 0.99 * bound[0])

    def test_synthetic_file_in_the_documented_layout(self):
        h5 = os.path.join(self.tmp, "synthetic.h5")
        write_synthetic_run_file(h5)
        res = plot(h5, "-o", self.tmp)
        self.assertEqual(res.returncode, 0, res.stderr)
        for name in ("synthetic_run0.png", "synthetic_run1.png", "synthetic_summary.png"):
            self.assertPng(os.path.join(self.tmp, name))

    # ---- the figures, inspected ----------------------------------------------------------------

    def closed_form_figure(self, **kwargs):
        h5 = os.path.join(self.tmp, "closed_form.h5")
        write_closed_form_run_file(h5, kwargs.pop("t", dense_near_T_times()), **kwargs)
        module = load_plot_module()
        data = module.read_run_file(h5)
        return module, data, module.figure_run(data, data["runs"][0])

    def test_near_T_panel_draws_the_magnitudes_against_T_minus_t(self):
        # Ground truth: the file's closed form. The near-T panel must plot, against s = t_s - t
        # (t_s = T here), ||x||_2, r = s/T and |x_i| = 0.2 s^lambda_i |cos(...)|, and reference
        # lines whose log-log slopes are the eigenvalues {1, 2} of the file's G_d = diag(2, 1).
        # Tolerances: the samples are the file's doubles, s is recomputed as T - t in double
        # (error <= ulp(1) = 2.2e-16 absolute, 2.2e-4 relative at the floor s = 1e-12): rtol 1e-3
        # on r = s/T there; the reference lines are exact power laws: slope to 1e-9.
        module, data, fig = self.closed_form_figure()
        ax = panel(fig, "magnitudes against")
        lines = {line.get_label(): line for line in ax.get_lines()}
        t = dense_near_T_times()
        before = t < T_SYNTH
        r_line = lines["r"]
        np.testing.assert_allclose(r_line.get_xdata(), T_SYNTH - t[before], rtol=0, atol=0)
        np.testing.assert_allclose(r_line.get_ydata(), (T_SYNTH - t[before]) / T_SYNTH,
                                   rtol=1e-3)
        # the dense samples reach the floor: 12 decades of T - t are drawn
        self.assertLess(np.nanmin(np.asarray(r_line.get_xdata(), dtype=float)), 1.1e-12)
        slopes = sorted(
            (np.diff(np.log10(l.get_ydata()))[0] / np.diff(np.log10(l.get_xdata()))[0])
            for name, l in lines.items() if name.startswith("slope"))
        np.testing.assert_allclose(slopes, [1.0, 2.0], atol=1e-9)
        self.assertEqual(sorted(n for n in lines if n.startswith("slope")),
                         ["slope 1 (eigenvalue of $G_d$)", "slope 2 (eigenvalue of $G_d$)"])
        # |x_1| ~ s^2 (fit over the last 10 decades, where cos(...) varies: envelope slope
        # taken from the maxima per decade; they follow 0.2 s^2 to the cosine's max 1 within
        # the 20 samples per decade, a factor 1 - cos(pi/20 * 0.45 * 2) ~ 1 %: tol 0.05)
        x1 = lines["|$x_{1}$|"]
        s1, y1 = np.asarray(x1.get_xdata(), float), np.asarray(x1.get_ydata(), float)
        peaks = [(d, np.nanmax(y1[(s1 <= 10.0 ** -d) & (s1 > 10.0 ** -(d + 1))]))
                 for d in range(1, 11)]
        slope = np.polyfit([-(d + 0.5) for d, _ in peaks], np.log10([p for _, p in peaks]), 1)[0]
        self.assertAlmostEqual(slope, 2.0, delta=0.05)
        # x = 0 exactly from T on is named, since a log axis cannot show it
        self.assertTrue(any(text.startswith("x = 0 exactly at") for text in legend_texts(ax)))

    def test_control_panel_against_log_T_minus_t(self):
        # u = cos(2 pi 0.45 log10(s)): against log10(s) a sinusoid of 0.45 turns per decade, so
        # over the 12 decades of the dense grid its sign changes 2 * 0.45 * 12 = 10.8 times:
        # 10 or 11 (the ends cut a half turn).
        module, data, fig = self.closed_form_figure()
        ax = panel(fig, "control near the arrival")
        self.assertEqual(ax.get_xscale(), "log")
        u = np.asarray(ax.get_lines()[0].get_ydata(), float)
        s = np.asarray(ax.get_lines()[0].get_xdata(), float)
        keep = s < 1.0
        changes = int(np.sum(np.diff(np.sign(u[keep])) != 0))
        self.assertIn(changes, (10, 11))
        left, right = ax.get_xlim()
        self.assertGreater(left, right)  # time runs to the right: T - t decreases

    def test_markers_have_colours_no_state_line_uses(self):
        module, data, fig = self.closed_form_figure(n=6)
        ax = panel(fig, "state")
        to_rgba = matplotlib.colors.to_rgba
        state = [to_rgba(l.get_color()) for l in ax.get_lines() if l.get_label().startswith("$x")]
        self.assertEqual(len(state), 6)
        settling = [l for l in ax.get_lines() if l.get_label().startswith("settling time")]
        t_line = [l for l in ax.get_lines() if l.get_label().startswith("T = ")]
        self.assertEqual((len(settling), len(t_line)), (1, 1))
        for marker in settling + t_line:
            self.assertNotIn(to_rgba(marker.get_color(), 1.0), state)
        # T stays visible where the settling time coincides with it: drawn above the band
        self.assertGreater(t_line[0].get_zorder(), settling[0].get_zorder())
        self.assertEqual(layout_problems(fig), ([], []))

    def test_measured_entries_only_with_noise(self):
        for noise in (False, True):
            with self.subTest(noise=noise):
                module, data, fig = self.closed_form_figure(noise=noise)
                texts = legend_texts(panel(fig, "state"))
                measured = [t for t in texts if t.startswith("measured")]
                self.assertEqual(len(measured), 2 if noise else 0, texts)

    def test_names_and_units_from_the_file(self):
        names = (["position q", "velocity v"], ["m", "m/s"])
        module, data, fig = self.closed_form_figure(names=names)
        self.assertIn("position q [m]", legend_texts(panel(fig, "state")))
        self.assertIn("|velocity v [m/s]|", legend_texts(panel(fig, "magnitudes against")))
        self.assertIn("force F [N]", legend_texts(panel(fig, "control near")))
        # without names: x_1, x_2 and u_1
        module, data, fig = self.closed_form_figure()
        self.assertEqual(data["labels"]["state_names"], ["x_1", "x_2"])
        self.assertIn("$u_{1}$", legend_texts(panel(fig, "control near")))

    def engine_figure(self, scenario_text, name):
        """`ptsim run` of scenario_text (written to a file), read and drawn as ptsim_plot does."""
        yaml = os.path.join(self.tmp, name + ".yaml")
        with open(yaml, "w") as f:
            f.write(scenario_text)
        h5 = os.path.join(self.tmp, name + ".h5")
        res = ptsim("run", "--quiet", yaml, "-o", h5)
        self.assertEqual(res.returncode, 0, res.stderr)
        module = load_plot_module()
        data = module.read_run_file(h5)
        res = plot(h5, "-o", self.tmp)
        self.assertEqual(res.returncode, 0, res.stderr)
        self.assertPng(os.path.join(self.tmp, name + "_run0.png"))
        return data, module.figure_run(data, data["runs"][0])

    def test_engine_run_files_with_and_without_names(self):
        # Ground truth: the names and units of the scenario (plant_dc_motor.yaml), stored by the
        # engine in /plant; the figures' legends and axis labels show them, continuous and
        # sampled (the consistent scheme, h = 0.01). Without names (the oscillator): x_1, x_2, u_1.
        with open(os.path.join(ARGS.source_dir, "scenarios", "plant_dc_motor.yaml")) as f:
            motor = f.read()
        data, fig = self.engine_figure(motor, "plant_dc_motor")
        self.assertEqual(data["labels"]["state_names"],
                         ["shaft angle theta", "speed omega", "current i"])
        self.assertEqual(data["labels"]["input_units"], ["V"])
        self.assertIn("shaft angle theta [rad]", legend_texts(panel(fig, "state")))
        self.assertIn("|current i [A]|", legend_texts(panel(fig, "magnitudes against")))
        self.assertIn("armature voltage V [V]", legend_texts(panel(fig, "control near")))
        sampled = motor.replace("  sampling: log_to_T\n", "").replace(
            "name: plant_dc_motor\n", "name: motor_sampled\n") + \
            "sampling:\n  scheme: consistent\n  period: 0.01\n"
        data, fig = self.engine_figure(sampled, "motor_sampled")
        self.assertIsNotNone(data["sampling"])
        texts = [t for ax in fig.axes for t in legend_texts(ax)]
        self.assertIn("shaft angle theta [rad]", texts)
        self.assertIn("armature voltage V [V]", texts)
        panel(fig, "sampling instant")  # the per-instant panel of a sampled run
        with open(os.path.join(ARGS.source_dir, "scenarios", "oscillator_nominal.yaml")) as f:
            data, fig = self.engine_figure(f.read(), "oscillator_nominal")
        self.assertEqual(data["labels"]["state_names"], ["x_1", "x_2"])
        self.assertFalse(data["labels"]["named"])
        self.assertIn("$x_{1}$", legend_texts(panel(fig, "state")))
        self.assertIn("$u_{1}$", legend_texts(panel(fig, "control near")))

    def test_wrong_number_of_names_is_bad_input(self):
        h5 = os.path.join(self.tmp, "bad_names.h5")
        write_closed_form_run_file(h5, dense_near_T_times(), names=(["q"], ["m"]))
        res = plot(h5, "-o", self.tmp)
        self.assertEqual(res.returncode, 2, res.stderr)
        self.assertIn("/plant attribute state_names has 1 entries, expected n = 2", res.stderr)

    def test_sampled_run_per_instant_with_landing_and_clipped_floor(self):
        # A consistent sampled-data run of h = 0.01 whose state is 1e-100 of the closed form on
        # (0.9, 1) and exactly 0 from t = 1 = k h, k = 100, on. The per-instant panel draws
        # ||x_k||/||x0|| at the 151 instants of [0, 1.5]; the round-off values and the zeros go
        # on the floor, 10^-LOG_AXIS_DECADES below the largest value (1), so the axis does not
        # reach 1e-100; the landing is marked at t_k = 1.
        module, data, fig = self.closed_form_figure(t=np.arange(1501) * 1e-3,
                                                    sampled_period=0.01,
                                                    tiny_before_landing=True)
        ax = panel(fig, "sampling instant")
        drawn = sum(len(l.get_xdata()) for l in ax.get_lines()
                    if l.get_label().startswith(("$\\Vert x_k", "exactly 0")))
        self.assertEqual(drawn, 151)
        floor = 10.0 ** -module.pf.LOG_AXIS_DECADES
        self.assertGreaterEqual(ax.get_ylim()[0], floor / 10)
        landing = [l for l in ax.get_lines() if l.get_label().startswith("lands at t_s")]
        self.assertEqual(len(landing), 1)
        self.assertEqual(landing[0].get_xdata()[0], 1.0)
        self.assertIn("k = 100", landing[0].get_label())
        self.assertIn("x_k exactly 0 from t_k = 1 (k = 100) on", legend_texts(ax))
        self.assertEqual(layout_problems(fig), ([], []))

    def test_summary_tick_labels_do_not_overlap(self):
        # Settling times within [0.2, 0.4] and ||x0|| within one decade: the axes that printed
        # "2x10^-1 3x10^-1 4x10^-1" on top of each other.
        h5 = os.path.join(self.tmp, "many.h5")
        write_closed_form_run_file(h5, dense_near_T_times(), runs=8)
        module = load_plot_module()
        fig = module.figure_summary(module.read_run_file(h5))
        self.assertEqual(layout_problems(fig), ([], []))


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
