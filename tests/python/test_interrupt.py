"""ptsim.sweep stops cleanly on Ctrl-C (SIGINT): the child process raises KeyboardInterrupt
within seconds, the file holds whole chunks and the statistics (marked incomplete), and
resume=True completes it to the same rows as an uninterrupted `ptsim sweep` (bitwise)."""
import json
import os
import signal
import subprocess
import sys
import textwrap
import time

import h5py
import numpy as np

import ptsim
from conftest import run_cli, same
import sweeps

# One cell of noisy runs: ~2.7 s on two idle cores, so the signal sent at a tenth of the runs
# arrives ~2.4 s before the end even on a machine several times faster (1,500 noise-free runs
# finished in 50 ms, before the signal: CI failed on it).
RUNS = 600
CHUNK = 10
# Seconds the sweep may take to stop after SIGINT: the workers abandon their unit at once
# (runner.hpp) and the writer's progress callback polls the signal every ~200 ms; 30 s only
# guards against a hang on a loaded machine.
STOP_TIMEOUT = 30

CHILD = textwrap.dedent("""
    import signal, sys
    signal.signal(signal.SIGINT, signal.default_int_handler)  # even if the parent ignores it
    sys.path.insert(0, {tests!r})
    import ptsim, sweeps
    try:
        ptsim.sweep(sweeps.long_sweep({runs}), {path!r}, threads=2, chunk_size={chunk},
                    progress_interval=0.05)
    except KeyboardInterrupt:
        print("KeyboardInterrupt", flush=True)
        sys.exit(3)
    print("finished", flush=True)
""")


def test_sweep_is_interruptible_and_resumable(tmp_path, ptsim_exe):
    path = str(tmp_path / "interrupted.h5")
    code = CHILD.format(tests=os.path.dirname(__file__), runs=RUNS, path=path, chunk=CHUNK)
    child = subprocess.Popen([sys.executable, "-c", code], stdout=subprocess.PIPE,
                             stderr=subprocess.PIPE, text=True)
    # Wait for a progress line showing a tenth of the runs computed (so that whole chunks have
    # been written: the count includes runs of chunks not yet handed to the writer), then Ctrl-C.
    done = 0
    while done < RUNS // 10:
        line = child.stderr.readline()
        assert line.startswith("ptsim sweep: "), (line, child.stderr.read())
        done = int(line.split()[2].split("/")[0])
    child.send_signal(signal.SIGINT)
    sent = time.monotonic()
    out, err = child.communicate(timeout=STOP_TIMEOUT)
    assert time.monotonic() - sent < STOP_TIMEOUT
    assert child.returncode == 3 and out.strip() == "KeyboardInterrupt", (out, err)
    assert "interrupted with" in err and "resume=True" in err

    with h5py.File(path, "r") as f:
        rows = int(f["runs"].attrs["rows_written"])
        assert 0 < rows < RUNS and rows % CHUNK == 0  # whole chunks only
        assert int(f["cells/statistics"].attrs["complete"]) == 0
        assert int(f["cells/statistics/runs"][0]) == rows
    runs, cells = ptsim.read_sweep(path)
    assert len(runs) == rows and cells["runs"].iloc[0] == rows

    ptsim.sweep(sweeps.long_sweep(RUNS), path, threads=2, chunk_size=CHUNK, resume=True, quiet=True)
    text = str(tmp_path / "scenario.yaml")
    with open(text, "w") as f:
        json.dump(sweeps.long_sweep(RUNS), f)
    whole = str(tmp_path / "whole.h5")
    run_cli(ptsim_exe, "sweep", text, "-o", whole, "-q")
    with h5py.File(path, "r") as fa, h5py.File(whole, "r") as fb:
        a, b = fa["runs"][:], fb["runs"][:]
        assert int(fa["cells/statistics"].attrs["complete"]) == 1
        assert int(fa["scenario"].attrs["resume_count"]) == 1
    a = a[np.argsort(a["index"])]
    b = b[np.argsort(b["index"])]
    assert np.array_equal(a["index"], np.arange(RUNS))
    for name in a.dtype.names:
        assert same(a[name], b[name]), name
