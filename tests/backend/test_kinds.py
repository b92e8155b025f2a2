"""The dependency kinds (dagc/deps.py) and the three evaluators held to them.

- every kind's descriptor: its JSON, its operand order and its view agree;
- the C++ interpreter (build/bin/dag-eval on the IR) equals the reference evaluator on
  random models with every kind, and on the hand-kept fixture tests/runtime/data/
  all_kinds.json, which must have a node of every kind;
- the benchmark's symbolic walk (tests/bench/ir_symbolic.py) equals it too;
- singular inputs (spec/ir.md): for every kind, a singular input of its own (a zero
  rotation axis) and a not computable node it reads are reported by `dagc eval` and give
  NaN in the interpreter and in the generated code; so does a zero quaternion.
"""

from __future__ import annotations

import json
import math
import os
import random
import subprocess
import sys

import numpy as np
import pytest

import harness
from dagc import deps, ir
from dagc.diagnostics import DagError
from dagc.evaluate import evaluate
from randmodel import Builder, quat_matrix, random_dep, random_model

ROOT = os.path.normpath(os.path.join(os.path.dirname(__file__), "..", ".."))
DAG_EVAL = os.path.join(ROOT, "build", "bin", "dag-eval")
ALL_KINDS = os.path.join(ROOT, "tests", "runtime", "data", "all_kinds.json")


def _interpreter(tmp_path) -> str:
    """tests/backend/interp_driver.cc built against the runtime's core (build/lib)."""
    lib = os.path.join(ROOT, "build", "lib", "libdag_core.a")
    assert os.path.exists(lib), f"{lib} is missing: build the project first (tools/setup)"
    exe = str(tmp_path / "interp_driver")
    subprocess.run([harness.CXX, "-std=c++17", "-O1", "-I", os.path.join(ROOT, "runtime",
                                                                         "include"),
                    os.path.join(os.path.dirname(__file__), "interp_driver.cc"), lib,
                    "-o", exe], check=True)
    return exe


def dag_eval(model: ir.Model, q: list, tmp_path, name: str = "m"):
    """The interpreter's positions (N x 3) and Jacobian (3N x P) and whether they are
    finite: dag-eval's exit status, which reports a result that is not (status 1)."""
    assert os.path.exists(DAG_EVAL), f"{DAG_EVAL} is missing: build the project first " \
                                     "(tools/setup)"
    path = tmp_path / f"{name}.json"
    path.write_text(model.dumps())
    cmd = [DAG_EVAL, "--model", str(path)]
    for p, v in zip(model.params, q):
        cmd += ["--set", f"{p.name}={v!r}"]
    r = subprocess.run(cmd, capture_output=True, text=True)
    exe = tmp_path / "interp_driver"
    exe = str(exe) if exe.exists() else _interpreter(tmp_path)
    text = f"1\n{' '.join(repr(float(x)) for x in q)}\n"
    out = subprocess.run([exe, str(path)], input=text, capture_output=True, text=True,
                         check=True).stdout.split("\n")
    pos = np.array([float(x) for x in out[0].split()[1:]]).reshape(-1, 3)
    jac = np.array([float(x) for x in out[1].split()[1:]]).reshape(3 * len(pos),
                                                                   model.num_params)
    if r.returncode == 0:     # dag-eval printed the same numbers as JSON
        got = json.loads(r.stdout)
        assert np.array_equal(np.array(got["positions"], dtype=float).ravel(), pos.ravel())
    return pos, jac, r.returncode


def _tuples(v):
    return tuple(_tuples(x) for x in v) if isinstance(v, (list, tuple)) else v


def test_every_kind_round_trips_through_its_json_and_operand_order():
    rng = random.Random(1)
    for name, spec in deps.KINDS.items():
        b = Builder("k")
        for i in range(3):
            b.param(f"p{i}", "global", 0.1 * i)
        b.node("a", ir.Dep("fixed", c=(1.0, 2.0, 3.0)))
        b.node("b", ir.Dep("fixed", c=(0.0, 1.0, 0.0)))
        dep = random_dep(b, rng, name, lambda: rng.randrange(2),
                         lambda: b.s("param", rng.randrange(3)))
        assert ir.Dep.from_json(json.loads(json.dumps(dep.to_json()))) == dep, name
        nodes, scalars, numbers = dep.operands()
        o = spec.view(nodes, scalars, numbers)
        again = ir.Dep(name, **{f: _tuples(v) for f, v in o._asdict().items()})
        assert again == dep, name
        assert set(dep.to_json()) == {"kind"} | {f.name for f in spec.fields}, name


def perturbed(model: ir.Model, seed: int) -> list:
    rng = random.Random(seed)
    return [p.default + rng.uniform(-0.3, 0.3) for p in model.params]


@pytest.mark.parametrize("seed", range(6))
def test_interpreter_matches_the_reference_on_every_kind(seed, tmp_path):
    model = random_model(seed)
    kinds = {n.dep.kind for n in model.nodes}
    q = perturbed(model, seed)
    pos, jac = evaluate(model, q)
    ipos, ijac, status = dag_eval(model, q, tmp_path)
    assert status == 0
    assert harness.close(ipos, pos, 1e-9), sorted(kinds)
    assert harness.close(ijac, jac, 1e-9), sorted(kinds)


def test_all_kinds_fixture_has_every_kind_and_matches_the_reference(tmp_path):
    with open(ALL_KINDS) as f:
        model = ir.Model.from_json(json.load(f))
    assert {n.dep.kind for n in model.nodes} == set(deps.KINDS), \
        "tests/runtime/data/all_kinds.json lacks a kind of dagc/deps.py"
    q = [p.default for p in model.params]
    pos, jac = evaluate(model, q)
    ipos, ijac, status = dag_eval(model, q, tmp_path)
    assert status == 0
    assert harness.close(ipos, pos, 1e-12) and harness.close(ijac, jac, 1e-12)


def test_symbolic_walk_of_the_benchmark_matches_the_reference():
    sys.path.insert(0, os.path.join(ROOT, "tests", "bench"))
    from ir_symbolic import FloatOps, build_positions
    for seed in range(6):
        model = random_model(seed)
        q = perturbed(model, seed)
        got = build_positions(json.loads(model.dumps()), q, FloatOps)
        assert harness.close(got, evaluate(model, q)[0].ravel(), 1e-12), seed


# -- singular inputs --------------------------------------------------------------------

def _base() -> tuple:
    """A model with a global parameter `a` and a fixed node; returns (builder, a)."""
    b = Builder("singular")
    a = b.param("a", "global", 0.5)
    b.param("b", "local", 0.25)
    b.node("o", ir.Dep("fixed", c=(1.0, 2.0, 3.0)), line=1)
    return b, a


def _structural_operands(b, spec) -> dict:
    """A node operand (0, 1, 0) and a centre (0, 0, 0), for the fields the kind has."""
    out = {}
    names = {f.name for f in spec.fields}
    if "p" in names:
        out["p"] = b.node("unit_y", ir.Dep("fixed", c=(0.0, 1.0, 0.0)), line=1)
    if "center" in names:
        out["center"] = (b.c(0.0),) * 3
    return out


def _singular_cases():
    """(label, model, message of dagc eval): a kind's own singular input, for every kind
    that has one; a not computable node read by a node of every kind; a zero quaternion.
    The singular parameter values are the defaults."""
    cases = []
    rng = random.Random(7)
    for name, spec in deps.KINDS.items():
        for f in spec.fields:
            if not f.nonzero:
                continue
            # The field's vector is (a - 0.5) * (1, 2, 3): zero at a = 0.5; or, with
            # structural zeros, (a - 0.5, 0, 0), whose 0 / |v| the back end simplifies.
            for shape in ("full", "structural-zeros"):
                b, a = _base()
                d = b.s("sub", a, b.c(0.5))
                zero = tuple(b.s("mul", d, b.c(float(i + 1))) if shape == "full" or i == 0
                             else b.c(0.0) for i in range(f.size))
                dep = random_dep(b, rng, name, lambda: 0, lambda: b.s("add", a, b.c(0.1)))
                fields = {g.name: getattr(dep, g.name) for g in spec.fields}
                fields[f.name] = zero
                if shape != "full":
                    # and a point with structural zeros about a centre of zeros: the
                    # issue-25 frame(origin: 0, x: (s - 1, 0, 0)).rotate_x(a) whose y
                    # point was (0, 0.9553, NaN) in C++
                    fields.update(_structural_operands(b, spec))
                b.node("x", ir.Dep(name, **fields), normal=True, line=2)
                label = f"{name}.{f.name}" + ("" if shape == "full" else f".{shape}")
                cases.append((label, b.finish(), "zero length"))
    for name, axis in [(k, "full") for k in deps.KINDS] + \
            [(k, "structural-zeros") for k in deps.KINDS]:
        # Every kind reading a node that is not computable (a rotation about a zero axis,
        # (d, d, d) or (d, 0, 0)).
        b, a = _base()
        d = b.s("sub", a, b.c(0.5))
        zero = b.c(0.0)
        p = 0 if axis == "full" else b.node("unit_y", ir.Dep("fixed", c=(0.0, 1.0, 0.0)),
                                            line=1)
        bad = b.node("bad", ir.Dep("rotate", p=p,
                                   axis=(d, d, d) if axis == "full" else (d, zero, zero),
                                   angle=b.s("add", a, a), center=(b.c(0.0),) * 3), line=2)
        reads = [b.comp(bad, 0), b.comp(bad, 1)]
        dep = random_dep(b, rng, name, lambda: bad,
                         lambda: b.s("add", rng.choice(reads), b.s("param", 1)))
        if name == "fixed":
            continue            # reads nothing
        b.node("x", dep, normal=True, line=3)
        label = f"reads-nan.{name}" + ("" if axis == "full" else f".{axis}")
        cases.append((label, b.finish(), "rotation axis has zero length"))
    # A zero quaternion: the pose's matrix divides by w^2 + x^2 + y^2 + z^2.
    b, a = _base()
    d = b.s("sub", a, b.c(0.5))
    R = quat_matrix(b, [d, d, d, d])
    b.node("x", ir.Dep("transform", p=0, R=tuple(R), t=(b.c(0.0),) * 3), normal=True,
           line=2)
    cases.append(("zero-quaternion", b.finish(), "division by zero"))
    return cases


@pytest.mark.parametrize("label,model,message", _singular_cases(),
                         ids=[c[0] for c in _singular_cases()])
def test_singular_inputs_are_not_computable_in_every_evaluator(label, model, message,
                                                              tmp_path):
    q = [p.default for p in model.params]
    # dagc eval: an error at the node.
    with pytest.raises(DagError) as e:
        evaluate(model, q)
    text = str(e.value)
    assert "cannot be evaluated" in text and message in text, text
    x = len(model.outputs) - 1                # the last normal node reads the singular one
    # The interpreter: NaN, and dag-eval says the model is not finite.
    ipos, ijac, status = dag_eval(model, q, tmp_path)
    assert status == 1
    nan = np.isnan(ipos[x])
    if label.startswith("reads-nan"):
        assert nan.any(), ipos[x]     # the coordinates that read the singular node
    else:
        assert nan.all(), ipos[x]
    # The generated code: the same coordinates NaN, the others equal (the driver prints
    # every entry point's results).
    exe = harness.build(model, str(tmp_path / "gen"), opt="-O1")
    r = harness.run(exe, [q])[0]
    for key in ("P0", "P", "SP0", "SP", "RP0", "RP"):
        got = r[key][0].reshape(-1, 3)[x]
        assert np.array_equal(np.isnan(got), nan), (key, got, ipos[x])
        assert harness.close(got[~nan], ipos[x][~nan], 1e-12), (key, got, ipos[x])
    # Nearby, every evaluator agrees again.
    q2 = [v + 0.01 for v in q]
    pos, jac = evaluate(model, q2)
    ipos, ijac, status = dag_eval(model, q2, tmp_path, "near")
    assert status == 0 and harness.close(ipos, pos, 1e-9) and harness.close(ijac, jac, 1e-8)
    r = harness.run(exe, [q2])[0]
    assert harness.close(r["P"][0], pos.ravel(), 1e-9)
    assert harness.close(r["J"][0].reshape(jac.shape), jac, 1e-8)
    assert math.isfinite(float(np.sum(pos)))
