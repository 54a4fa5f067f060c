"""Sweep scenarios of the Python tests, as dicts (the schema of scenarios/README.md)."""

OSCILLATOR = {
    "plant": {"A": [[0, 1], [-1, 0]], "B": [[0], [1]]},
    "T": 1.0,
    "design": {"K0": [[1, 0]], "Gd": [[2, 0], [0, 1]], "X": [[1, -2], [-2, 5.5]],
               "K": [[-5.5, -3]]},
    "controller": {"kind": "ct"},
    "initial_states": [[0.2, 0]],
    "horizon": 1.5,
    "seed": 7,
}


def grid_sweep(runs_per_cell=4, **changes):
    """2 controllers (ct, fxt) x 2 noise amplitudes (0, 1e-3): 4 cells, 3 epsilons."""
    s = dict(OSCILLATOR)
    s.update({
        "name": "python_test_sweep",
        "noise": {"kind": "random", "amplitude": 1.0e-3, "period": 0.01},
        "integrator": {"rtol": 1.0e-9, "max_steps": 50000},
        "output": {"epsilons": [1.0e-2, 1.0e-4, 2.5e-6], "final_window": 0.25,
                   "keep_samples": False},
        "sweep": {"runs_per_cell": runs_per_cell,
                  "initial_state": {"direction": "sphere", "norm": "euclidean",
                                    "magnitude": {"kind": "log_uniform", "min": 1.0e-2,
                                                  "max": 1.0e2}},
                  "grid": {"controller": ["ct", "fxt"], "noise_amplitude": [0, 1.0e-3]},
                  "histogram_bins": 10},
    })
    s.update(changes)
    return s


def failing_sweep():
    """A sweep whose runs hit the step limit: solver_failure with a message in /messages."""
    s = grid_sweep(runs_per_cell=2)
    s["integrator"] = {"rtol": 1.0e-9, "max_steps": 5}
    s["sweep"] = dict(s["sweep"], grid={"controller": ["ct"]})
    return s


def long_sweep(runs_per_cell):
    """One cell of noisy continuous runs (noise 1e-3 held 1e-2: ~9 ms of CPU per run on an idle
    core), long enough to be interrupted. Noise-free runs take the rotating frame (~30 us each):
    a sweep of them ends before a signal sent on its first progress line can arrive."""
    s = grid_sweep(runs_per_cell=runs_per_cell)
    s["sweep"] = dict(s["sweep"], grid={"controller": ["ct"]})
    return s
