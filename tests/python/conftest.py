"""Shared fixtures of the Python tests: the ptsim program and the source tree (given by CTest
through the environment: PTSIM_EXECUTABLE, PTSIM_SOURCE_DIR; PYTHONPATH holds build/python)."""
import os
import subprocess

import h5py
import numpy as np
import pytest


@pytest.fixture(scope="session")
def ptsim_exe():
    path = os.environ.get("PTSIM_EXECUTABLE")
    assert path and os.access(path, os.X_OK), "PTSIM_EXECUTABLE must name the built ptsim program"
    return path


@pytest.fixture(scope="session")
def source_dir():
    path = os.environ.get("PTSIM_SOURCE_DIR")
    assert path and os.path.isdir(os.path.join(path, "scenarios")), "PTSIM_SOURCE_DIR must name the source tree"
    return path


def run_cli(exe, *args, check=True):
    """Runs `ptsim ARGS...`; returns the CompletedProcess (text output)."""
    done = subprocess.run([exe, *args], capture_output=True, text=True, timeout=600)
    if check:
        assert done.returncode == 0, "ptsim %s failed (%d): %s" % (" ".join(args), done.returncode, done.stderr)
    return done


def same(a, b):
    """Bitwise equality of two values read from HDF5 or returned by ptsim (NaN equals NaN, same
    shape and dtype kind); strings compare as text."""
    if isinstance(a, bytes):
        a = a.decode()
    if isinstance(b, bytes):
        b = b.decode()
    if isinstance(a, str) or isinstance(b, str):
        return a == b
    a, b = np.asarray(a), np.asarray(b)
    if a.shape != b.shape:
        return False
    if a.dtype.kind == "f" or b.dtype.kind == "f":
        a64, b64 = a.astype(np.float64), b.astype(np.float64)
        # Bitwise: the same IEEE bit patterns (so -0.0 differs from 0.0, NaN equals NaN).
        return np.array_equal(a64.view(np.uint64), b64.view(np.uint64))
    return np.array_equal(a, b)


def h5_tree(path, skip=()):
    """{object path: (value, {attribute: value})} of every dataset and group of a file."""
    out = {}

    def visit(name, obj):
        if any(name == s or name.startswith(s + "/") for s in skip):
            return
        value = obj[()] if isinstance(obj, h5py.Dataset) else None
        out[name] = (value, dict(obj.attrs))

    with h5py.File(path, "r") as f:
        out["/"] = (None, dict(f.attrs))
        f.visititems(visit)
    return out
