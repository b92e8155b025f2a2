"""examples/fit_face.py: the face's pose, expression and shape fitted to 2-D landmarks
with scipy.optimize.least_squares and the model's analytic Jacobian."""

import importlib.util
import os
import subprocess
import sys

import numpy as np
from scipy.optimize import approx_fprime

ROOT = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
EXAMPLE = os.path.join(ROOT, "examples", "fit_face.py")


def load_example():
    spec = importlib.util.spec_from_file_location("fit_face", EXAMPLE)
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def test_the_fit_recovers_the_pose_and_the_landmarks(face):
    example = load_example()
    out = example.fit(seed=0, face=face)
    assert out["result"].success
    # Down to the noise (0.3 px), from a frontal start 12 degrees and 40 mm away.
    assert out["rms_px"] < 0.4
    assert out["rotation_error_deg"] < 1.0
    assert out["translation_error_mm"] < 3.0
    assert out["landmark_error_mm"] < 3.0
    assert out["result"].njev < 30


def test_the_examples_jacobian_equals_finite_differences(face):
    example = load_example()
    out = example.fit(seed=1, face=face)
    problem, q = out["problem"], out["truth"] + 0.01
    J = problem.jac(q)
    numeric = np.array([approx_fprime(q, lambda x: problem.residuals(x)[k], 1e-6)
                        for k in range(len(problem.residuals(q)))])
    np.testing.assert_allclose(J, numeric, rtol=1e-4, atol=1e-3)


def test_the_example_runs_as_a_script(cache):
    env = dict(os.environ, DAGC_CACHE_DIR=cache)
    r = subprocess.run([sys.executable, EXAMPLE], capture_output=True, text=True, env=env,
                       timeout=300)
    assert r.returncode == 0, r.stderr
    assert "reprojection RMS" in r.stdout and "nose_length" in r.stdout
