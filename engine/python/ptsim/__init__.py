"""ptsim from Python: the prescribed-time static feedback of Polyakov & Krstic.

    import ptsim
    d = ptsim.design([[0, 1], [-1, 0]], [[0], [1]], T=1.0)      # Theorem 1's gains, certified
    runs = ptsim.run("scenarios/oscillator_nominal.yaml")       # closed-loop runs, numpy arrays
    runs_table, cells = ptsim.read_sweep("study.h5")             # pandas DataFrames

design, run and sweep need the extension module ptsim._core (built by CMake into
build/python/ptsim/; `cmake --install` installs it). read_run, read_sweep and read_trajectory
need only h5py, numpy and pandas (readers.py): with engine/python on PYTHONPATH they read files
on a machine without the build.

Scenarios (run, sweep) are a path to a YAML file, a YAML string, or a dict with the scenario
schema of scenarios/README.md (numpy arrays allowed as matrices and vectors).
Errors: bad input raises ValueError with the message of the command line ("<file>:<line>:<col>:
<key.path>: <what was expected>"); an engine failure raises RuntimeError; Ctrl-C raises
KeyboardInterrupt after stopping cleanly.
"""

import json
import os
import re
import sys

from .readers import (read_run, read_sweep, read_trajectory, read_plant, SweepTables,
                      status_names, epsilon_column)

try:
    from . import _core
except ImportError as _error:  # the readers work without the extension
    _core = None
    _core_error = _error

__all__ = ["design", "run", "sweep", "Design", "Run", "read_run", "read_sweep",
           "read_trajectory", "read_plant", "SweepTables"]


def _require_core():
    if _core is None:
        raise ImportError(
            "ptsim: the extension module ptsim._core is not available (%s); build ptsim "
            "(bash tools/setup) and put build/python on PYTHONPATH, or `cmake --install`. "
            "read_run and read_sweep work without it." % _core_error)
    return _core


class _Fields:
    """Attribute access to a dict of fields (new fields of the engine appear by name)."""

    def __init__(self, fields):
        self.__dict__.update(fields)

    def keys(self):
        return list(self.__dict__.keys())

    def __getitem__(self, name):
        return self.__dict__[name]

    def __repr__(self):
        return "%s(%s)" % (type(self).__name__, ", ".join(self._summary()))

    def _summary(self):
        return self.keys()


class Design(_Fields):
    """A prescribed-time design (Polyakov & Krstic, Theorem 1), as `ptsim design --json`.

    Attributes: A, B, and G0 Y0 Gd K0 A0 X Y K KT PT (numpy arrays: eq. Y_0G_0, the dilation
    generator G_d = I - G0, K0 = Y0 (G0 - I)^-1, A0 = A + B K0, X and Y of eq. LMI_Rn,
    K = Y X^-1, K_T = K d(-ln T), P_T = d(-ln T)^T X^-1 d(-ln T)); T; block_sizes (the
    controllability indices); certificate (dict: residual_* of every equation, lambda_min_* and
    margins of every inequality, valid, failures).
    """

    def _summary(self):
        n, m = self.B.shape
        return ["n=%d" % n, "m=%d" % m, "T=%g" % self.T,
                "valid=%s" % self.certificate["valid"]]


class Run(_Fields):
    """One closed-loop run, with the names of the run file's /runs/<i> (run_file.hpp).

    Samples (numpy arrays, shapes as in the HDF5 file; empty (0,) without samples):
      t (K), x (K x n), x_measured (K x n), u (K x m), r (K) = ||x / ||x0|| ||_d,
      y (K x n, the predictor of an input-delay run; empty when tau = 0).
    Outcome: index, x0, seed, status ('settled', 'not_settled', 'solver_failure',
      'event_limit', 'interrupted': stopped by Ctrl-C at the t of its message), message, settling_time, settling_time_error_bound (the arrival
      extrapolation), settling_time_error_estimate (the error estimate of t_s; NaN if not settled),
      arrival_times, exit_times, epsilons, epsilon_settling_times (NaN where not reached),
      final_residual, max_abs_u, steps, rhs_evaluations, events, reinitializations.
    """

    def _summary(self):
        return ["index=%d" % self.index, "status=%r" % self.status,
                "settling_time=%.12g" % self.settling_time, "samples=%d" % len(self.t)]


def _plain(value):
    """numpy arrays and scalars inside a scenario dict as lists and Python numbers."""
    if hasattr(value, "tolist"):
        return value.tolist()
    raise TypeError("ptsim: a scenario dict holds a %s, expected numbers, strings, booleans, "
                    "lists and dicts" % type(value).__name__)


def _yaml(mapping, indent=""):
    """A scenario dict as YAML text: mappings in block style, lists and scalars in JSON's flow
    style (which is YAML), so that the text stored in output files reads like a scenario file."""
    lines = []
    for key, value in mapping.items():
        key = str(key)
        name = key if re.fullmatch(r"[A-Za-z_][A-Za-z0-9_]*", key) else json.dumps(key)
        if isinstance(value, dict) and value:
            lines.append("%s%s:" % (indent, name))
            lines.append(_yaml(value, indent + "  "))
        else:
            lines.append("%s%s: %s" % (indent, name, json.dumps(value, default=_plain)))
    return "\n".join(lines)


def _source(scenario):
    """(text or path, is_file, name in messages) of a scenario: a path, a YAML string or a dict.
    A str is YAML text if it has a line break, or a ':' and no such file exists."""
    if isinstance(scenario, dict):
        # The scenario loader checks every field as for a file.
        return _yaml(scenario) + "\n", False, "<dict>"
    if isinstance(scenario, os.PathLike):
        path = os.fspath(scenario)
        return path, True, path
    if isinstance(scenario, str):
        if "\n" in scenario or (":" in scenario and not os.path.exists(scenario)):
            return scenario, False, "<string>"
        return scenario, True, scenario
    raise TypeError("ptsim: scenario must be a path, a YAML string or a dict, got %s"
                    % type(scenario).__name__)


def _command_line(function, **arguments):
    return "python: ptsim.%s(%s)" % (
        function, ", ".join("%s=%r" % (k, v) for k, v in arguments.items()))


def design(A, B, T=1.0):
    """The gains of Theorem 1 for the controllable pair (A, B) and prescribed time T > 0.

    A: n x n, B: n x m (full column rank), array-like (a 1-D B is the column n x 1).
    Returns a Design: every matrix of `ptsim design --json` as a numpy array (bitwise the same
    numbers) and the certificate as a dict. A design whose certificate fails is returned with
    certificate['valid'] False and the reasons in certificate['failures'].
    Raises ValueError (bad input: sizes, NaN/Inf, T <= 0, an uncontrollable pair; the message of
    `ptsim design`) or RuntimeError (the semidefinite program found no solution).
    """
    return Design(_require_core().design(A, B, float(T)))


def run(scenario, output=None, force=False):
    """Simulates the closed loop of a scenario for each of its initial states.

    scenario: a path to a YAML file, a YAML string, or a dict with the scenario schema.
    output: if given, also writes the run file of `ptsim run` there (bitwise the same numbers),
    under a temporary name renamed when complete; an existing file is replaced only with
    force=True (as `ptsim run --force`), and never the scenario file itself (ValueError).
    Returns a list of Run objects (t, x, x_measured, u, r as numpy arrays, rows = samples;
    status, settling_time, epsilon_settling_times, steps, ...). The GIL is released while the
    engine integrates; Ctrl-C raises KeyboardInterrupt within a fraction of a second, also in the
    middle of a run (a run file written so far holds every completed run and the interrupted
    one, status 'interrupted', its samples up to the t of its message).
    """
    source, is_file, name = _source(scenario)
    out = "" if output is None else os.fspath(output)
    runs = _require_core().run(source, is_file, name, out, bool(force),
                               _command_line("run", scenario=name,
                                             output=output))
    return [Run(r) for r in runs]


def sweep(scenario, output, threads=None, resume=False, chunk_size=256, quiet=False,
          progress_interval=10.0, force=False):
    """Runs the Monte Carlo sweep of a scenario's `sweep:` block into an HDF5 sweep file.

    As `ptsim sweep SCENARIO -o OUTPUT [-j THREADS] [--resume] [--chunk-size N] [-q]`:
    threads None or 0 = every core; resume: continue OUTPUT (same scenario text) with exactly
    its missing runs; progress on stderr as the command line (quiet: none). The GIL is released
    while the sweep runs. Ctrl-C stops it cleanly: every completed chunk and the statistics are
    in the file (finish with resume=True), then KeyboardInterrupt is raised. An existing OUTPUT
    is replaced only with force=True (as `ptsim sweep --force`; ValueError otherwise).
    Returns the path of the file; read it with read_sweep(path).
    """
    source, is_file, name = _source(scenario)
    path = os.fspath(output)
    _require_core().sweep(source, is_file, name, path, bool(force), int(threads or 0),
                          bool(resume), int(chunk_size), bool(quiet), float(progress_interval),
                          _command_line("sweep", scenario=name, output=path, threads=threads,
                                        resume=resume))
    return path
