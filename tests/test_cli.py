"""The command line: version, help, the wall-law table, exit codes."""

import json
import math
import subprocess
import sys

import pytest
from scipy.integrate import quad

from antig import __version__
from antig.cli import main


def run(*args):
    return subprocess.run(
        [sys.executable, "-m", "antig", *args], capture_output=True, text=True, timeout=120
    )


def test_version_and_help():
    out = run("--version")
    assert out.returncode == 0 and out.stdout.strip() == f"antig {__version__}"
    out = run("--help")
    assert out.returncode == 0 and "walls" in out.stdout and "example" in out.stdout.lower()
    out = run("walls", "--help")
    assert out.returncode == 0 and "--stretch" in out.stdout and "example" in out.stdout.lower()


def _seed_aorta_mmHg(lam, B):
    # independent: adaptive quadrature of the tube integrand, seed aorta and A = 0.8
    r1, r2, A = 1.47, 1.47 + 0.164, 0.8
    R1 = lam * r1
    lam2 = math.sqrt(R1**2 + r2**2 - r1**2) / r2
    f = lambda l: (1 + l * l) / l**3 * math.exp(A * (l * l + l**-2 - 2))  # noqa: E731
    return B * quad(f, lam2, lam, epsabs=0, epsrel=1e-12)[0] / 1333.22387415


def test_walls_table_json(capsys):
    assert main(["walls", "--json", "--stretch", "1.1", "1.2", "1.5", "2.0"]) == 0
    rows = json.loads(capsys.readouterr().out)
    assert [r["stretch"] for r in rows] == [1.1, 1.2, 1.5, 2.0]
    for r in rows:
        assert r["p_printed_mmHg"] == pytest.approx(_seed_aorta_mmHg(r["stretch"], 11.35e4), rel=1e-9)
        assert r["p_si_mmHg"] == pytest.approx(_seed_aorta_mmHg(r["stretch"], 11.35e5), rel=1e-9)


def test_walls_table_text():
    out = run("walls")
    assert out.returncode == 0
    assert "1.100" in out.stdout and "2.000" in out.stdout and "mmHg" in out.stdout


def test_bad_input_exit_code_2_without_traceback():
    out = run("walls", "--stretch", "-1")
    assert out.returncode == 2
    assert "error" in out.stderr and "Traceback" not in out.stderr
    out = run("nonsense")
    assert out.returncode == 2 and "Traceback" not in out.stderr
