"""Shared helpers of the dagc tests."""
import math
import os
import subprocess
import sys
import textwrap

import numpy as np

from dagc.evaluate import evaluate
from dagc.frontend import load_model

ROOT = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
ACCEPTANCE = os.path.normpath(os.path.join(ROOT, "..", "shared", "acceptance"))
DAGC = os.path.join(ROOT, ".venv", "bin", "dagc")


def write(tmp_path, text, name="m.dag"):
    p = tmp_path / name
    p.write_text(textwrap.dedent(text))
    return str(p)


def model_from(tmp_path, text, name="m.dag"):
    return load_model(write(tmp_path, text, name))


def run_dagc(*args, cwd=None):
    return subprocess.run([DAGC, *args], capture_output=True, text=True, cwd=cwd)


def finite_difference_jacobian(model, q, h=1e-6):
    q = np.asarray(q, dtype=float)
    cols = []
    for j in range(len(q)):
        a = q.copy(); a[j] += h
        b = q.copy(); b[j] -= h
        pa, _ = evaluate(model, a)
        pb, _ = evaluate(model, b)
        cols.append(((pa - pb) / (2 * h)).reshape(-1))
    return np.array(cols).T


def defaults(model):
    return [p.default for p in model.params]


def check_fd(m, q):
    """The Jacobian dagc evaluates at q agrees with central finite differences."""
    _, jac = evaluate(m, q)
    fd = finite_difference_jacobian(m, q)
    assert np.max(np.abs(jac - fd) / np.maximum(1, np.abs(fd))) < 1e-6


def rot(axis, angle):
    """The right-handed rotation about `axis` by `angle` (Rodrigues), independent of dagc."""
    k = np.asarray(axis, float) / np.linalg.norm(axis)
    K = np.array([[0, -k[2], k[1]], [k[2], 0, -k[0]], [-k[1], k[0], 0]])
    return np.eye(3) + math.sin(angle) * K + (1 - math.cos(angle)) * K @ K


def kinds(m):
    """How many nodes of each dependency kind the model has."""
    out = {}
    for n in m.nodes:
        out[n.dep.kind] = out.get(n.dep.kind, 0) + 1
    return out
