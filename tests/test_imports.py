"""Every public subpackage imports on its own, first, in a fresh interpreter (no import cycles)."""

import subprocess
import sys

import pytest

SUBPACKAGES = ["models", "trajectory", "kinematics", "dynamics", "control", "simulation", "analysis", "plotting", "cli"]


@pytest.mark.parametrize("name", SUBPACKAGES)
def test_subpackage_imports_first(name):
    proc = subprocess.run([sys.executable, "-c", f"import smarthand.{name}"], capture_output=True, text=True)
    assert proc.returncode == 0, proc.stderr


def test_numerics_do_not_import_matplotlib():
    code = "import sys, smarthand.simulation, smarthand.analysis; print('matplotlib' in sys.modules)"
    proc = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True)
    assert proc.stdout.strip() == "False", proc.stderr
