"""ptsim.run: the same runs as `ptsim run` (bitwise: every dataset and attribute of /runs/<i>),
from a file, a YAML string or a dict; samples as (K x n) numpy views; bad input raises
ValueError with the scenario loader's message."""
import os

import h5py
import numpy as np
import pytest

import ptsim
from conftest import run_cli, same, h5_tree

# Scenarios covering the loop variants: nominal (continuous, ct), measurement noise (random,
# seeded per run), input delay (the predictor y is stored), sampled control.
SCENARIOS = [
    "oscillator_nominal.yaml",
    "oscillator_noise_x0_0.2.yaml",
    "oscillator_delay_nominal_x0_0.2.yaml",
    "oscillator_sampled_consistent.yaml",
]

RUN_FIELDS = ["x0", "seed", "status", "message", "settling_time", "settling_time_error_bound",
              "settling_time_error_estimate",
              "arrival_times", "exit_times", "epsilons", "epsilon_settling_times",
              "final_residual", "max_abs_u", "steps", "rhs_evaluations", "events",
              "reinitializations"]
SAMPLES = ["t", "x", "x_measured", "u", "r", "y"]


def cli_run_file(exe, scenario, tmp_path):
    out = str(tmp_path / "cli.h5")
    run_cli(exe, "run", scenario, "-o", out, "-q")
    return out


def assert_runs_equal_file(runs, path):
    with h5py.File(path, "r") as f:
        assert len(runs) == len(f["runs"])
        for run in runs:
            g = f["runs"][str(run.index)]
            assert set(g.attrs) == set(RUN_FIELDS)
            for name in RUN_FIELDS:
                assert same(getattr(run, name), g.attrs[name]), (run.index, name)
            for name in SAMPLES:
                if name in g:
                    assert same(getattr(run, name), g[name][()]), (run.index, name)
                else:  # absent dataset: an empty array in Python (y without delay)
                    assert getattr(run, name).size == 0, (run.index, name)


@pytest.mark.parametrize("name", SCENARIOS)
def test_run_equals_cli_run_file_bitwise(ptsim_exe, source_dir, tmp_path, name):
    scenario = os.path.join(source_dir, "scenarios", name)
    runs = ptsim.run(scenario)
    assert_runs_equal_file(runs, cli_run_file(ptsim_exe, scenario, tmp_path))


def test_output_file_equals_cli_file(ptsim_exe, source_dir, tmp_path):
    """output=path writes the run file of `ptsim run`: every dataset and attribute equal except
    the provenance (creation time, command line)."""
    scenario = os.path.join(source_dir, "scenarios", "oscillator_nominal_many.yaml")
    mine = str(tmp_path / "module.h5")
    runs = ptsim.run(scenario, output=mine)
    cli = cli_run_file(ptsim_exe, scenario, tmp_path)
    a, b = h5_tree(mine), h5_tree(cli)
    assert set(a) == set(b)
    for key in a:
        (va, attrs_a), (vb, attrs_b) = a[key], b[key]
        assert (va is None) == (vb is None), key
        if va is not None:
            if va.dtype.names:  # /summary: compare column by column
                assert va.dtype == vb.dtype, key
                for col in va.dtype.names:
                    assert same(va[col], vb[col]), (key, col)
            else:
                assert same(va, vb), key
        provenance = {"created_utc", "command_line"} if key == "scenario" else set()
        assert set(attrs_a) == set(attrs_b), key
        for attr in set(attrs_a) - provenance:
            assert same(attrs_a[attr], attrs_b[attr]) if not isinstance(attrs_a[attr], np.ndarray) or attrs_a[attr].dtype.kind != "O" \
                else list(attrs_a[attr]) == list(attrs_b[attr]), (key, attr)
    assert_runs_equal_file(runs, mine)


def test_nominal_run_settles_at_T(source_dir):
    """Independent ground truth, Theorem 1: the nominal loop settles at exactly T = 1. Tolerance:
    the reported extrapolation bound plus the integration error, about rtol T = 1e-12
    (run_result.hpp; README's accuracy table measures 5e-12 T), so 1e-10 is generous."""
    run, = ptsim.run(os.path.join(source_dir, "scenarios", "oscillator_nominal.yaml"))
    assert run.status == "settled"
    assert abs(run.settling_time - 1.0) <= run.settling_time_error_bound + 1e-10
    # Samples: rows are samples (K x n), every 0.001 over [0, 2]; after T the state is zero to
    # machine precision relative to ||x0|| = 0.2 (the paper's claim, ~1e-16).
    assert run.x.shape == (2001, 2) and run.u.shape == (2001, 1) and run.t.shape == (2001,)
    # x(0) is rebuilt from the polar coordinates (||x||_d and the unit vector): within a few
    # ulp of x0 (ulp(0.2) = 2.8e-17), so 1e-16.
    assert np.abs(run.x[0] - [0.2, 0.0]).max() <= 1e-16
    assert np.abs(run.x[run.t > 1.0 + 1e-9]).max() < 1e-14
    assert run.x.flags["C_CONTIGUOUS"] and not run.x.flags["OWNDATA"]  # a view, no copy


def oscillator_dict(**changes):
    scenario = {
        "name": "oscillator_nominal",
        "plant": {"A": np.array([[0.0, 1.0], [-1.0, 0.0]]), "B": [[0], [1]]},
        "T": 1.0,
        "design": {"K0": [[1, 0]], "Gd": [[2, 0], [0, 1]], "X": [[1, -2], [-2, 5.5]],
                   "K": [[-5.5, -3]]},
        "controller": {"kind": "ct"},
        "initial_states": [[0.2, 0]],
        "horizon": 2.0,
        "output": {"sample_period": 0.001, "epsilons": [1.0e-3, 1.0e-6, 1.0e-9]},
        "seed": 1,
    }
    scenario.update(changes)
    return scenario


def test_dict_and_yaml_string_give_the_file_runs(source_dir):
    path = os.path.join(source_dir, "scenarios", "oscillator_nominal.yaml")
    from_file, = ptsim.run(path)
    from_dict, = ptsim.run(oscillator_dict())
    with open(path) as f:
        from_text, = ptsim.run(f.read())
    for other in (from_dict, from_text):
        for name in RUN_FIELDS + SAMPLES:
            assert same(getattr(other, name), getattr(from_file, name)), name


@pytest.mark.parametrize("scenario,message", [
    (oscillator_dict(horizon=-1.0), r"horizon: .*expected"),
    (oscillator_dict(controler={"kind": "ct"}), r"controler"),
    (oscillator_dict(plant={"A": [[0, 1], [-1, 0]], "B": [0, 1]}), r"plant\.B: .*expected 2xm"),
    (oscillator_dict(horizon=float("nan")), r"horizon: expected a finite number"),
    (oscillator_dict(initial_states=[[0.2, 0, 1]]), r"initial_states"),
    ("plant: {A: [[0, 1], [-1, 0]]", r"\(syntax\)"),
    ("no_such_file.yaml", r"^no_such_file.yaml: cannot open"),
])
def test_bad_scenario_raises_value_error(scenario, message):
    with pytest.raises(ValueError, match=message):
        ptsim.run(scenario)


def test_bad_scenario_types():
    with pytest.raises(TypeError, match="scenario must be"):
        ptsim.run(42)
    with pytest.raises(TypeError, match="holds a"):
        ptsim.run(oscillator_dict(horizon=object()))


def test_run_and_sweep_outputs_are_guarded_as_on_the_command_line(source_dir, tmp_path):
    """The writers of ptsim.run and ptsim.sweep use the command line's output guard
    (engine/cli/output_guard.hpp): an existing output is kept unless force=True (the file is
    bitwise untouched), the scenario file itself is never an output, and with force=True the
    file is replaced by the new one."""
    scenario = os.path.join(source_dir, "scenarios", "oscillator_nominal.yaml")
    out = tmp_path / "run.h5"
    out.write_bytes(b"an earlier result")
    with pytest.raises(ValueError, match="--force|force"):
        ptsim.run(scenario, output=str(out))
    assert out.read_bytes() == b"an earlier result"
    ptsim.run(scenario, output=str(out), force=True)
    with h5py.File(out, "r") as f:
        assert f.attrs["format"] == "ptsim run file"
    copy = tmp_path / "scenario.yaml"
    copy.write_bytes(open(scenario, "rb").read())
    with pytest.raises(ValueError, match="scenario.yaml"):
        ptsim.run(str(copy), output=str(copy), force=True)
    assert copy.read_bytes() == open(scenario, "rb").read()

    import sweeps
    sweep_out = tmp_path / "sweep.h5"
    sweep_out.write_bytes(b"an earlier sweep")
    with pytest.raises(ValueError, match="force"):
        ptsim.sweep(sweeps.grid_sweep(runs_per_cell=1), str(sweep_out), quiet=True)
    assert sweep_out.read_bytes() == b"an earlier sweep"
    ptsim.sweep(sweeps.grid_sweep(runs_per_cell=1), str(sweep_out), quiet=True, force=True)
    with h5py.File(sweep_out, "r") as f:
        assert f.attrs["format"] == "ptsim sweep file"
