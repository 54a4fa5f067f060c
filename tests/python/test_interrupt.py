"""ptsim.sweep stops cleanly on Ctrl-C (SIGINT): the child process raises KeyboardInterrupt
within seconds, the file holds whole chunks and the statistics (marked incomplete), and
resume=True completes it to the same rows as an uninterrupted `ptsim sweep` (bitwise)."""
import json
import os
import signal
import subprocess
import sys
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

# A child's program: `prelude`, then `call` (one line); it prints KeyboardInterrupt and exits 3
# when Ctrl-C interrupts the call, prints "finished" otherwise.
CHILD_FRAME = """import signal, sys
signal.signal(signal.SIGINT, signal.default_int_handler)  # even if the parent ignores it
%s
try:
    %s
except KeyboardInterrupt:
    print("KeyboardInterrupt", flush=True)
    sys.exit(3)
print("finished", flush=True)
"""
CHILD = CHILD_FRAME % ("sys.path.insert(0, {tests!r})\nimport ptsim, sweeps",
                       "ptsim.sweep(sweeps.long_sweep({runs}), {path!r}, threads=2, "
                       "chunk_size={chunk}, progress_interval=0.05)")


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


# ptsim.run in the middle of one long run (the frozen tv loop of rand04_stiff under held noise over
# a horizon of 50 T, over a minute of CPU: tests/cli/reliability_test.cpp,
# SigintEndsALongRunAtOnceWithItsSamplesWritten):
# Ctrl-C ends the run within the stop request's check of the signal (module.cpp, kSignalCheck:
# 50 ms), the run is in the file with status interrupted, and KeyboardInterrupt is raised.
RUN_CHILD = CHILD_FRAME % (
    "import ptsim\n"
    "text = open({scenario!r}).read().replace('horizon: 2.0\\n', 'horizon: 50.0\\n')\n"
    "assert 'horizon: 50.0' in text\n"
    "text += 'noise: {{kind: random, amplitude: 0.001, period: 0.01}}\\n'\n"
    "print('started', flush=True)",
    "ptsim.run(text, {path!r})")


def test_run_is_interruptible_inside_a_run(tmp_path, source_dir):
    path = str(tmp_path / "run.h5")
    scenario = os.path.join(source_dir, "tests", "data", "random_plant_rand04_stiff.yaml")
    child = subprocess.Popen([sys.executable, "-c", RUN_CHILD.format(scenario=scenario, path=path)],
                             stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    assert child.stdout.readline().strip() == "started"
    deadline = time.monotonic() + 60
    while not os.path.exists(path):  # the file is created once the set-up is done
        assert time.monotonic() < deadline and child.poll() is None, child.stderr.read()
        time.sleep(0.02)
    time.sleep(0.5)  # in the run (t ~ 1 after ~0.3 s; its sub-steps go on for over a minute)
    child.send_signal(signal.SIGINT)
    sent = time.monotonic()
    out, err = child.communicate(timeout=STOP_TIMEOUT)
    # The run had over a minute of CPU left; 5 s leaves room for a loaded machine.
    assert time.monotonic() - sent < 5
    assert child.returncode == 3 and out.strip() == "KeyboardInterrupt", (out, err)
    with h5py.File(path, "r") as f:
        run = f["runs/0"]
        assert run.attrs["status"] in ("interrupted", b"interrupted")
        message = run.attrs["message"]
        message = message.decode() if isinstance(message, bytes) else message
        t_stop = float(message.split("interrupted at t = ")[1])
        assert 0 < t_stop < 50  # the horizon
        # Its samples (sample_period 0.001 from 0) up to t_stop (printed to 6 digits: +-1).
        assert abs(len(run["t"]) - (np.floor(1000 * t_stop) + 1)) <= 1
        assert run["t"][-1] <= t_stop * (1 + 1e-5)
        assert int(f["summary"]["status"][0]) == 4
