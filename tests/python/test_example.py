"""tools/examples/python_tolerance_study.py runs end to end and its numbers are what Theorem 1
and the integrator's accuracy predict."""
import os
import subprocess
import sys

import pandas as pd


def test_tolerance_study_example(source_dir, tmp_path):
    script = os.path.join(source_dir, "tools", "examples", "python_tolerance_study.py")
    done = subprocess.run([sys.executable, script, "-o", str(tmp_path), "--runs-per-cell", "10"],
                          capture_output=True, text=True, timeout=600)
    assert done.returncode == 0, done.stderr
    assert os.path.getsize(tmp_path / "tolerance_study.png") > 10000  # a drawn figure, not empty
    table = pd.read_csv(tmp_path / "tolerance_study.csv", index_col="rtol")
    assert list(table.index) == [1e-12, 1e-10, 1e-8, 1e-6]
    assert (table["count"] == 10).all() and (table["settled"] == 10).all()
    # Theorem 1: the nominal loop settles at exactly T; what remains is the integration error,
    # proportional to rtol: measured here at most 2 to 23 rtol T over ||x0|| in [1e-3, 1e3]
    # (README's accuracy table: 5 rtol T for the paper's x0). 100 rtol T bounds it with margin,
    # while a settling time off by a sampling step or a wrong T (errors >= 1e-3) fails it.
    for rtol, row in table.iterrows():
        assert row["max"] <= 100 * rtol * 1.5 + 1e-12, (rtol, row["max"])
