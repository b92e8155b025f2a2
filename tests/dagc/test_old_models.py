"""Models written against earlier versions of the language keep checking and compiling
(issue 24): every file of tests/dagc/old_models goes through `dagc check` and `dagc
compile`, and the positions of each, from `dagc eval` and from the generated C++ built and
run, are the ones worked out by hand below."""
import glob
import json
import os
import subprocess

import numpy as np
import pytest

from dagc.backend.names import camel_case
from helpers import ROOT, run_dagc

OLD = os.path.join(os.path.dirname(os.path.abspath(__file__)), "old_models")
MODELS = sorted(glob.glob(os.path.join(OLD, "*.dag")))
DRIVER = os.path.join(ROOT, "tests", "backend", "driver.cc")


def cube(width):
    # corner i: the bits of i choose -width/2 or +width/2 along x, y, z
    return [[(b * 2 - 1) * width / 2 for b in (i % 2, (i // 2) % 2, i // 4)] for i in range(8)]


# The positions at the defaults, by hand: not from dagc.
EXPECTED = {
    # width 2: the corners are (+-1, +-1, +-1), x from bit 0 of the index
    "cube_2026_12_13.dag": cube(2.0),
    # p: (2, 0, 0) a quarter turn about z; q: (cos pi, sin pi/2, 0); r: the user's L1 norm
    # of (3, -4, 0), which is 7 (the built-in norm would give 5)
    "pi_2026_12_15.dag": [[0, 2, 0], [-1, 1, 0], [7, 0, 0]],
    # the user's true = 1 and false = 0 as numbers; s = 0.5
    "truth_2026_12_13.dag": [[1, 0, 2], [0.5, 0, 0]],
    # (0, 1, 0) turned 90 degrees about x is (0, 0, 1)
    "hinge_degrees_2026_12_13.dag": [[0, 1, 0], [0, 0, 1]],
}


def test_every_old_model_has_expected_positions():
    assert sorted(EXPECTED) == [os.path.basename(m) for m in MODELS]


@pytest.mark.parametrize("path", MODELS, ids=os.path.basename)
def test_old_model_checks_compiles_and_evaluates(path, tmp_path):
    r = run_dagc("check", path)
    assert r.returncode == 0, r.stderr
    assert "error" not in r.stderr
    out = tmp_path / "out"
    r = run_dagc("compile", path, "-o", str(out))
    assert r.returncode == 0, r.stderr
    assert any(f.endswith(".cc") for f in os.listdir(out))
    assert any(f.endswith(".h") for f in os.listdir(out))
    r = run_dagc("eval", path)
    assert r.returncode == 0, r.stderr
    got = np.array(json.loads(r.stdout)["positions"])
    assert np.allclose(got, EXPECTED[os.path.basename(path)], atol=1e-12)


@pytest.mark.parametrize("name", ["pi_2026_12_15.dag", "truth_2026_12_13.dag"])
def test_old_model_generated_code_builds_and_runs(name, tmp_path):
    path = os.path.join(OLD, name)
    out = tmp_path / "out"
    assert run_dagc("compile", path, "-o", str(out)).returncode == 0
    model = json.loads(run_dagc("eval", path).stdout)
    cc = next(os.path.join(out, f) for f in os.listdir(out) if f.endswith(".cc"))
    exe = str(tmp_path / "driver")
    subprocess.run([os.environ.get("CXX", "g++"), "-std=c++17", "-O0", "-I", str(out),
                    f'-DMODEL_HEADER="{model["model"]}.h"',
                    f"-DMODEL_TYPE=dag_models::{camel_case(model['model'])}",
                    DRIVER, cc, "-o", exe], check=True, capture_output=True, text=True)
    q = " ".join(repr(float(x)) for x in model["q"])
    lines = subprocess.run([exe], input=f"1\n{q}\n", capture_output=True, text=True,
                           check=True).stdout.splitlines()
    pos = next(l for l in lines if l.startswith("P "))
    got = np.array([float(v) for v in pos.split()[1:]]).reshape(-1, 3)
    assert np.allclose(got, EXPECTED[name], atol=1e-12)


def test_shadowing_a_built_in_is_a_warning_not_an_error():
    r = run_dagc("check", "pi_2026_12_15.dag", cwd=OLD)
    assert r.returncode == 0
    lines = r.stderr.splitlines()
    at = lines.index("pi_2026_12_15.dag:4:5: warning: 'pi' hides the built-in constant 'pi' "
                     "where this definition is visible")
    assert lines[at + 1] == "let pi = 3.141592653589793;"
    assert lines[at + 2] == "    ^~"
    assert any("warning: 'norm' hides the built-in function 'norm'" in l for l in lines)
