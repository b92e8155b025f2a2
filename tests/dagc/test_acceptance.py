"""dagc eval against every acceptance case, and the two cubes against each other."""
import json
import os
import re

import numpy as np
import pytest

from dagc.evaluate import evaluate
from dagc.frontend import load_model

from helpers import ACCEPTANCE, finite_difference_jacobian, run_dagc

CASES = json.load(open(os.path.join(ACCEPTANCE, "cases.json")))


def close(a, b, tol=1e-9):
    a, b = np.asarray(a, float), np.asarray(b, float)
    assert a.shape == b.shape
    return np.all(np.abs(a - b) <= tol * np.maximum(1.0, np.abs(b)))


@pytest.mark.parametrize("case", CASES, ids=lambda c: os.path.basename(c["expected"]))
def test_eval_reproduces_case(case):
    args = ["eval", os.path.join(ACCEPTANCE, case["model"])]
    for s in case["set"]:
        args += ["--set", s]
    r = run_dagc(*args)
    assert r.returncode == 0, r.stderr
    got = json.loads(r.stdout)
    exp = json.load(open(os.path.join(ACCEPTANCE, case["expected"])))
    assert list(got) == ["model", "params", "q", "nodes", "positions", "jacobian"]
    for key in ("model", "params", "nodes"):
        assert got[key] == exp[key]
    for key in ("q", "positions", "jacobian"):
        assert close(got[key], exp[key]), key


@pytest.mark.parametrize("name", sorted(f for f in os.listdir(os.path.join(ACCEPTANCE, "models"))
                                        if f.endswith(".dag")))
def test_jacobian_matches_finite_differences(name):
    m = load_model(os.path.join(ACCEPTANCE, "models", name))
    rng = np.random.default_rng(7)
    for _ in range(3):
        q = []
        for p in m.params:
            lo = p.lo if p.lo is not None else p.default - 1.0
            hi = p.hi if p.hi is not None else p.default + 1.0
            q.append(rng.uniform(lo, hi) if hi > lo else p.default)
        _, jac = evaluate(m, q)
        fd = finite_difference_jacobian(m, q)
        scale = np.maximum(1.0, np.abs(fd))
        assert np.max(np.abs(jac - fd) / scale) < 1e-6


def test_cube_simple_equals_cube_ghost_on_random_parameters():
    a = load_model(os.path.join(ACCEPTANCE, "models", "cube_simple.dag"))
    b = load_model(os.path.join(ACCEPTANCE, "models", "cube_ghost.dag"))
    assert [p.name for p in a.params] == [p.name for p in b.params]
    assert [a.nodes[i].name for i in a.outputs] == [b.nodes[i].name for i in b.outputs]
    assert a.triangles == b.triangles
    rng = np.random.default_rng(1)
    for _ in range(20):
        q = rng.uniform(0.01, 100, size=3)
        pa, ja = evaluate(a, q)
        pb, jb = evaluate(b, q)
        assert np.allclose(pa, pb, rtol=1e-12, atol=1e-12)
        assert np.allclose(ja, jb, rtol=1e-12, atol=1e-12)
    # and they are different DAGs: the ghost cube has its ghost centre node
    assert len(b.nodes) > len(a.nodes)


def test_ir_round_trips_through_json(tmp_path):
    from dagc import ir
    for name in ("pose_patch.dag", "finger.dag"):
        m = load_model(os.path.join(ACCEPTANCE, "models", name))
        again = ir.Model.from_json(json.loads(m.dumps()))
        assert again.dumps() == m.dumps()
        q = [p.default + 0.1 for p in m.params]
        p1, j1 = evaluate(m, q)
        p2, j2 = evaluate(again, q)
        assert np.array_equal(p1, p2) and np.array_equal(j1, j2)


def test_ir_is_deterministic_and_topologically_ordered(tmp_path):
    path = os.path.join(ACCEPTANCE, "models", "pose_patch.dag")
    out1, out2 = tmp_path / "a.json", tmp_path / "b.json"
    assert run_dagc("ir", path, "-o", str(out1)).returncode == 0
    assert run_dagc("ir", path, "-o", str(out2)).returncode == 0
    assert out1.read_bytes() == out2.read_bytes()
    d = json.loads(out1.read_text())
    assert d["format"] == "dagc-ir" and d["version"] == 1
    # every node after what it reads; every scalar after its operands
    for i, s in enumerate(d["scalars"]):
        if s[0] not in ("const", "param", "comp"):
            assert all(a < i for a in s[1:])
    from dagc import ir
    m = ir.Model.from_json(d)
    for i, n in enumerate(m.nodes):
        assert all(k < i for k in n.dep.node_inputs())
        for sid in n.dep.scalar_inputs():
            stack = [sid]
            while stack:
                s = m.scalars[stack.pop()]
                if s.op == "comp":
                    assert s.args[0] < i
                elif s.op not in ("const", "param"):
                    stack.extend(s.args)
