#!/usr/bin/python3
"""One plant of the library in scenarios/plant_*.yaml, run as a user would (CTest: one entry per
plant, tests/scenarios/CMakeLists.txt).

    /usr/bin/python3 tests/scenarios/plant_library_test.py --ptsim build/ptsim SCENARIO.yaml
    /usr/bin/python3 tests/scenarios/plant_library_test.py --ptsim build/ptsim SCENARIO.yaml \
        --expect-failure REGEX
    /usr/bin/python3 tests/scenarios/plant_library_test.py --ptsim build/ptsim SCENARIO.yaml \
        --expect-run-failure REGEX

Without --expect-failure: `ptsim run` must exit 0 and every run settle at T, and `ptsim sweep`
(the file's sweep block) must settle every run at its cell's T, within

    tol = eps T + b + 100 rtol T,

with the ground truths the engine itself reports: eps, the design certificate's settling-rate
error (the relative error of d||x||_d/dt = -1/T for the gains the simulator integrates: a run
integrated exactly arrives at T / (1 + delta), |delta| <= eps, i.e. within eps T / (1 - eps)
of T), b, the run's own settling_time_error_bound (the extrapolation of the arrival event), and
the integration error of t, about rtol T (README's accuracy table: 5.2e-12 T at the default rtol
1e-12 on the oscillator; 5.1e-11 T measured on the stiff plant with BDF, the worst of the
library): 100 rtol T leaves a factor 2 above that. --integration-rtols raises it for a plant
whose measured integration error is larger (its CTest entry says why). The state must be exactly 0 after t_s
(final_residual 0: the engine's exact arrival), the design certificate valid, and the run file
must carry the scenario's plant labels in /plant.

With --expect-failure: the design of this plant fails today; `ptsim run` must exit 1 (the
documented exit code of a failed computation) with a message matching REGEX and write no file.
When the design improves this test fails, and its CTest entry is switched to the check above.

With --expect-run-failure: the design is certified but the simulator cannot finish the run today;
`ptsim run` must exit 1, write the run file, and every run's status message must match REGEX (the
certificate still valid). When the simulator improves this test fails likewise.
Exit code 77 (CTest SKIP_RETURN_CODE) if h5py or numpy is missing.
"""

import argparse
import math
import os
import re
import subprocess
import sys
import tempfile

try:
    import h5py
    import numpy as np
except ImportError as e:
    print(f"skipped: {e} (run with /usr/bin/python3)")
    sys.exit(77)

EXIT_FAILURE = 1  # engine/cli/exit_codes.hpp: kExitFailure
INTEGRATION_ERROR_RTOLS = 100  # the integration error of t allowed, in units of rtol T (above)
DEFAULT_RTOL = 1e-12           # engine/simulation/simulator.hpp: IntegratorSettings::rtol


def text(value):
    return value.decode() if isinstance(value, bytes) else str(value)


def rtol_of(yaml_text):
    match = re.search(r"^\s+rtol:\s*([0-9.eE+-]+)", yaml_text, re.M)
    return float(match.group(1)) if match else DEFAULT_RTOL


def rate_error(design_attrs):
    """The certificate's settling-rate error of the gains the simulator integrates (the
    exported pair's when the integrated one was not computed separately)."""
    for key in ("settling_rate_error_integrated", "settling_rate_error"):
        if key in design_attrs:
            return float(design_attrs[key])
    raise AssertionError("/design has no settling_rate_error")


integration_rtols = INTEGRATION_ERROR_RTOLS  # --integration-rtols


def check_settling(t_s, bound, T, eps, rtol, where):
    tol = eps * T / (1 - eps) + bound + integration_rtols * rtol * T
    err = abs(t_s - T)
    assert math.isfinite(t_s) and err <= tol, \
        f"{where}: settling time {t_s!r}, |t_s - T| = {err:.3e} > tol {tol:.3e} (T = {T})"
    return err


def labels_given(yaml_text):
    """The plant label keys the scenario gives (their lists are checked by the loader tests)."""
    return sorted(k for k in ("state_names", "state_units", "input_names", "input_units")
                  if re.search(rf"^\s+{k}:", yaml_text, re.M))


def run(cmd):
    return subprocess.run(cmd, capture_output=True, text=True, timeout=600)


def check_run(ptsim, scenario, tmp):
    out = os.path.join(tmp, "run.h5")
    res = run([ptsim, "run", "--quiet", scenario, "-o", out])
    assert res.returncode == 0, f"ptsim run exited {res.returncode}: {res.stderr}"
    with h5py.File(out, "r") as f:
        yaml_text = text(f["scenario"].attrs["yaml"])
        design = f["design"].attrs
        assert int(design["valid"]) == 1, "design certificate not valid"
        T, eps, rtol = float(design["T"]), rate_error(design), rtol_of(yaml_text)
        assert sorted(f["plant"].attrs.keys()) == labels_given(yaml_text), \
            f"/plant attributes {sorted(f['plant'].attrs.keys())}"
        for key, g in f["runs"].items():
            a = g.attrs
            assert text(a["status"]) == "settled", f"run {key}: {text(a['status'])}"
            err = check_settling(float(a["settling_time"]), float(a["settling_time_error_bound"]),
                                 T, eps, rtol, f"run {key}")
            assert float(a["final_residual"]) == 0.0, f"run {key}: final_residual {a['final_residual']}"
            t, x = g["t"][()], g["x"][()]
            after = t > float(a["settling_time"])
            assert after.any() and not np.any(x[after]), f"run {key}: x != 0 after t_s"
            print(f"run {key}: t_s - T = {float(a['settling_time']) - T:+.2e} "
                  f"(|.| {err:.2e}), rate error {eps:.1e}, max|u| {float(a['max_abs_u']):.4g}")


def check_sweep(ptsim, scenario, tmp):
    out = os.path.join(tmp, "sweep.h5")
    res = run([ptsim, "sweep", "--quiet", "--threads", "1", scenario, "-o", out])
    assert res.returncode == 0, f"ptsim sweep exited {res.returncode}: {res.stderr}"
    with h5py.File(out, "r") as f:
        rtol = rtol_of(text(f["scenario"].attrs["yaml"]))
        rows = f["runs"][: int(f["runs"].attrs["rows_written"])]
        assert len(rows) == int(f["cells"].attrs["total_runs"]), "sweep incomplete"
        cell_T, cell_design = f["cells/T"][()], f["cells/design"][()]
        for row in rows:
            c = int(row["cell"])
            design = f["designs"][str(int(cell_design[c]))].attrs
            assert int(design["valid"]) == 1, f"cell {c}: design not valid"
            assert int(row["status"]) == 0, f"sweep run {row['index']}: status {row['status']}"
            check_settling(float(row["settling_time"]), float(row["settling_time_error_bound"]),
                           float(cell_T[c]), rate_error(design), rtol, f"sweep run {row['index']}")
        print(f"sweep: {len(rows)} runs settled at their cell's T")


def run_expecting_failure(ptsim, scenario, tmp):
    """`ptsim run` of a plant that fails today: exit 1 (the documented exit code of a failed
    computation); returns the completed process and the output path."""
    out = os.path.join(tmp, "run.h5")
    res = run([ptsim, "run", "--quiet", scenario, "-o", out])
    assert res.returncode == EXIT_FAILURE, \
        f"ptsim run exited {res.returncode}, expected the documented failure {EXIT_FAILURE} " \
        f"(if the plant now settles, switch this CTest entry to the settling check): " \
        f"{res.stderr}{res.stdout}"
    return res, out


def check_expected_failure(ptsim, scenario, tmp, pattern):
    res, out = run_expecting_failure(ptsim, scenario, tmp)
    assert re.search(pattern, res.stderr), f"message {res.stderr!r} does not match {pattern!r}"
    assert not os.path.exists(out), "a run file was written"
    print(f"expected failure: {res.stderr.strip()}")


def check_expected_run_failure(ptsim, scenario, tmp, pattern):
    _, out = run_expecting_failure(ptsim, scenario, tmp)
    assert os.path.exists(out), "no run file was written"
    with h5py.File(out, "r") as f:
        assert int(f["design"].attrs["valid"]) == 1, "the design certificate is not valid"
        runs = [f["runs"][k] for k in f["runs"]]
        assert runs, "no runs in the file"
        for r in runs:
            message = text(r.attrs["message"])
            assert re.search(pattern, message), f"run message {message!r} does not match {pattern!r}"
            print(f"expected run failure: {message}")


def main():
    p = argparse.ArgumentParser()
    p.add_argument("--ptsim", required=True)
    p.add_argument("scenario")
    p.add_argument("--expect-failure", metavar="REGEX")
    p.add_argument("--expect-run-failure", metavar="REGEX")
    p.add_argument("--integration-rtols", type=float, default=INTEGRATION_ERROR_RTOLS)
    args = p.parse_args()
    global integration_rtols
    integration_rtols = args.integration_rtols
    with tempfile.TemporaryDirectory(prefix="ptsim_plant_library_") as tmp:
        try:
            if args.expect_failure:
                check_expected_failure(args.ptsim, args.scenario, tmp, args.expect_failure)
            elif args.expect_run_failure:
                check_expected_run_failure(args.ptsim, args.scenario, tmp, args.expect_run_failure)
            else:
                check_run(args.ptsim, args.scenario, tmp)
                check_sweep(args.ptsim, args.scenario, tmp)
        except AssertionError as e:
            print(f"{args.scenario}: FAILED: {e}", file=sys.stderr)
            return 1
    print("ok")
    return 0


if __name__ == "__main__":
    sys.exit(main())
