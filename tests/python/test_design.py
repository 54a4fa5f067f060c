"""ptsim.design: the same numbers as `ptsim design --json` (bitwise), Theorem 1's equations
hold for the returned arrays (an independent check of their layout), bad input raises
ValueError with the command line's message."""
import json
import math

import numpy as np
import pytest

import ptsim
from conftest import run_cli, same

MATRICES = ["A", "B", "G0", "Y0", "Gd", "K0", "A0", "X", "Y", "K", "KT", "PT"]

# Plants: the paper's oscillator (n = 2, m = 1), a triple integrator with T = 2, and a
# two-input plant (n = 3, m = 2: two controllability blocks).
PLANTS = [
    ("0 1; -1 0", "0; 1", 1.0),
    ("0 1 0; 0 0 1; 0 0 0", "0; 0; 1", 2.0),
    ("0 1 0; 0 0 0; 1 0 -1", "0 0; 1 0; 0 1", 0.5),
]


def parse(text):
    return np.array([[float(v) for v in row.split()] for row in text.split(";")])


def cli_json(exe, A, B, T):
    done = run_cli(exe, "design", "--A", A, "--B", B, "--T", repr(T), "--json")
    return json.loads(done.stdout)


@pytest.mark.parametrize("A,B,T", PLANTS)
def test_design_equals_cli_json_bitwise(ptsim_exe, A, B, T):
    expected = cli_json(ptsim_exe, A, B, T)
    d = ptsim.design(parse(A), parse(B), T=T)
    for name in MATRICES:
        M = getattr(d, name)
        assert isinstance(M, np.ndarray) and M.dtype == np.float64, name
        # nlohmann::json prints the shortest decimal that reads back to the same double, so
        # json.loads gives the engine's doubles exactly: bitwise equality is the test.
        assert same(M, np.array(expected[name], dtype=float).reshape(M.shape)), name
        assert M.shape == np.array(expected[name]).shape, name
    assert d.T == expected["T"]
    assert d.block_sizes == expected["block_sizes"]
    cert = d.certificate
    assert set(cert) == set(expected["certificate"])
    for key, value in expected["certificate"].items():
        if value is None:  # JSON has no NaN: nlohmann writes null
            assert math.isnan(cert[key]), key
        elif isinstance(value, float):
            assert same(cert[key], value), key
        else:
            assert cert[key] == value, key
    assert cert["valid"] is True and cert["failures"] == []


@pytest.mark.parametrize("A,B,T", PLANTS)
def test_design_satisfies_theorem_1(A, B, T):
    """Independent of the CLI: the arrays satisfy eq. Y_0G_0 (A G0 - G0 A + B Y0 = A, G0 B = 0),
    G_d = I - G0, A0 = A + B K0, K X = Y, K0 (G0 - I) = Y0. Tolerance 1e-9: the residuals of the
    certificate are ~1e-13 for these O(1) plants; 1e-9 leaves room for cond(X) up to ~1e4 while a
    transposed or misplaced array gives O(1) errors."""
    A, B = parse(A), parse(B)
    d = ptsim.design(A, B, T)
    n = A.shape[0]
    tol = 1e-9
    assert np.abs(A @ d.G0 - d.G0 @ A + B @ d.Y0 - A).max() < tol
    assert np.abs(d.G0 @ B).max() < tol
    assert np.abs(d.Gd - (np.eye(n) - d.G0)).max() < tol
    assert np.abs(d.A0 - (A + B @ d.K0)).max() < tol
    assert np.abs(d.K @ d.X - d.Y).max() < tol
    assert np.abs(d.K0 @ (d.G0 - np.eye(n)) - d.Y0).max() < tol
    assert np.linalg.eigvalsh(0.5 * (d.X + d.X.T)).min() > 0  # X > 0 (eq. LMI_Rn)


def cli_error(exe, A, B, T):
    done = run_cli(exe, "design", "--A", A, "--B", B, "--T", repr(T), check=False)
    assert done.returncode == 2, done.stderr
    prefix = "ptsim design: "
    assert done.stderr.startswith(prefix)
    return done.stderr[len(prefix):].strip()


@pytest.mark.parametrize("A,B,T", [
    ("0 1; 0 0", "1; 0", 1.0),        # uncontrollable pair
    ("0 1; -1 0", "0; 1", 0.0),       # T <= 0
    ("0 1; -1 0", "0; 1", -2.0),
    ("0 1 0; 1 0 0", "0; 1", 1.0),    # A not square
    ("0 1; -1 0", "0; 1; 2", 1.0),    # B has the wrong number of rows
    ("0 1; -1 0", "0 0; 1 1", 1.0),   # B not of full column rank
])
def test_bad_input_raises_value_error_with_cli_message(ptsim_exe, A, B, T):
    expected = cli_error(ptsim_exe, A, B, T)
    with pytest.raises(ValueError) as error:
        ptsim.design(parse(A), parse(B), T)
    assert str(error.value) == expected


def test_non_finite_entry_names_the_matrix():
    A = np.array([[0.0, 1.0], [np.nan, 0.0]])
    with pytest.raises(ValueError, match=r"^A: entry \(2, 1\) is nan, expected a finite number$"):
        ptsim.design(A, [[0.0], [1.0]], 1.0)
    with pytest.raises(ValueError, match=r"^B: entry \(1, 1\) is inf"):
        ptsim.design([[0, 1], [-1, 0]], [[np.inf], [1.0]], 1.0)


def test_non_numeric_input_is_a_type_error():
    with pytest.raises(TypeError):
        ptsim.design("0 1; -1 0", [[0], [1]], 1.0)


def test_help_shows_the_docstring():
    assert "Theorem 1" in ptsim.design.__doc__ and "ValueError" in ptsim.design.__doc__
    assert "bitwise" in ptsim.run.__doc__ and "KeyboardInterrupt" in ptsim.sweep.__doc__
