"""The SSA graph: folding, simplification, hash-consing, and derivatives of every op."""

import math
import random

import pytest

from dagc.backend.ssa import (ARITY, Dual, Graph, dparam, dual_op, evaluate_graph,
                              STAGE_DYNAMIC, STAGE_STATIC)


def graph(n=3):
    return Graph([STAGE_DYNAMIC] * n)


def test_constants_fold():
    g = graph()
    assert g.is_const(g.add(g.const(2.0), g.const(3.0)), 5.0)
    assert g.is_const(g.op("sin", g.const(0.0)), 0.0)
    # Not finite: kept as an operation rather than folded to inf.
    v = g.div(g.const(1.0), g.const(0.0))
    assert g.ops[v] == "div"


@pytest.mark.parametrize("build,expect", [
    (lambda g, x: g.mul(x, g.const(1.0)), "x"),
    (lambda g, x: g.mul(g.const(1.0), x), "x"),
    (lambda g, x: g.add(x, g.const(0.0)), "x"),
    (lambda g, x: g.sub(x, g.const(0.0)), "x"),
    (lambda g, x: g.neg(g.neg(x)), "x"),
    (lambda g, x: g.div(x, g.const(1.0)), "x"),
    (lambda g, x: g.mul(x, g.const(0.0)), 0.0),
    (lambda g, x: g.sub(x, x), 0.0),
    (lambda g, x: g.op("pow", x, g.const(1.0)), "x"),
    (lambda g, x: g.op("pow", x, g.const(0.0)), 1.0),
])
def test_identities(build, expect):
    g = graph()
    x = g.param(0)
    r = build(g, x)
    if expect == "x":
        assert r == x
    else:
        assert g.is_const(r, expect)


def test_hash_consing_and_commutativity():
    g = graph()
    x, y = g.param(0), g.param(1)
    assert g.mul(x, y) == g.mul(y, x)
    assert g.add(g.mul(x, y), x) == g.add(x, g.mul(y, x))
    assert g.report["cse"] >= 2
    assert g.sub(x, y) != g.sub(y, x)


def test_no_cse_no_fold_switches():
    g = Graph([STAGE_DYNAMIC] * 2, fold=False, cse=False)
    x = g.param(0)
    a, b = g.mul(x, g.const(1.0)), g.mul(x, g.const(1.0))
    assert a != b and g.ops[a] == "mul"


def test_signs_move_outwards():
    g = graph()
    x, y, z = g.param(0), g.param(1), g.param(2)
    r = g.add(z, g.mul(g.neg(x), y))            # z + (-x) y  ->  z - x y
    assert g.ops[r] == "sub"
    r = g.mul(g.neg(x), g.neg(y))               # (-x)(-y) -> x y
    assert g.ops[r] == "mul"


def test_stages():
    g = Graph([STAGE_STATIC, STAGE_DYNAMIC])
    s, d = g.param(0), g.param(1)
    assert g.stage[g.mul(s, g.const(2.0))] == STAGE_STATIC
    assert g.stage[g.mul(s, d)] == STAGE_DYNAMIC
    assert g.stage[g.const(3.0)] == 0


def test_table_columns_fold_per_row():
    g = Graph([STAGE_DYNAMIC], rows=3)
    a = g.table([1.0, 2.0, 3.0])
    b = g.table([2.0, 2.0, 2.0])                 # every row equal: a constant
    assert g.is_const(b, 2.0)
    c = g.mul(a, b)
    assert g.ops[c] == "tab" and list(g.column(c)) == [2.0, 4.0, 6.0]
    assert g.stage[g.mul(c, g.param(0))] == STAGE_DYNAMIC


def _numeric(op, xs, i, h=1e-6):
    from dagc.backend.ssa import SCALAR_FN
    lo, hi = list(xs), list(xs)
    lo[i] -= h
    hi[i] += h
    return (SCALAR_FN[op](*hi) - SCALAR_FN[op](*lo)) / (2 * h)


POINTS = {
    "asin": [0.3], "acos": [-0.4], "log": [1.7], "sqrt": [2.3], "pow": [1.3, 2.7],
    "mod": [2.9, 0.7], "atan2": [0.4, -1.2], "min": [0.3, 0.9], "max": [0.3, 0.9],
    "abs": [-0.8], "tan": [0.4],
}


@pytest.mark.parametrize("op", [o for o in ARITY if ARITY[o] <= 2 and o not in ("sign", "trunc")])
def test_derivative_of_every_op(op):
    """d op / d q by the chain rule equals the numerical derivative."""
    n = ARITY[op]
    g = graph(n)
    xs = POINTS.get(op, [0.7, -0.35][:n])
    args = [dparam(g, i) for i in range(n)]
    r = dual_op(g, op, args)
    vals = evaluate_graph(g, xs)
    for i in range(n):
        d = vals[r.d[i]] if i in r.d else 0.0
        assert d == pytest.approx(_numeric(op, xs, i), rel=1e-6, abs=1e-8), (op, i)


def test_derivatives_are_sparse():
    """Only parameters a value depends on get a derivative; zeros are never made."""
    g = graph()
    x, y = dparam(g, 0), dparam(g, 1)
    r = dual_op(g, "mul", [x, dual_op(g, "sin", [y])])
    assert set(r.d) == {0, 1}
    c = Dual(g.const(2.0))
    assert set(dual_op(g, "mul", [c, x]).d) == {0}
    assert dual_op(g, "sub", [x, x]).d == {}


def test_random_expressions_against_numbers():
    rng = random.Random(3)
    for trial in range(50):
        g = graph()
        leaves = [dparam(g, i) for i in range(3)]
        vals = [rng.uniform(0.5, 1.5) for _ in range(3)]
        pool = list(leaves)
        for _ in range(10):
            op = rng.choice(["add", "sub", "mul", "div", "sin", "cos", "exp", "sqrt"])
            a = rng.choice(pool)
            if ARITY[op] == 2:
                b = rng.choice(pool)
                if op == "div":
                    b = dual_op(g, "add", [dual_op(g, "mul", [b, b]), Dual(g.const(1.0))])
                pool.append(dual_op(g, op, [a, b]))
            else:
                if op == "sqrt":
                    a = dual_op(g, "add", [dual_op(g, "mul", [a, a]), Dual(g.const(1.0))])
                pool.append(dual_op(g, op, [a]))
        r = pool[-1]
        out = evaluate_graph(g, vals)

        def f(v):
            return evaluate_graph(g, v)[r.v]
        for i in range(3):
            lo, hi = list(vals), list(vals)
            lo[i] -= 1e-6
            hi[i] += 1e-6
            num = (f(hi) - f(lo)) / 2e-6
            got = out[r.d[i]] if i in r.d else 0.0
            assert got == pytest.approx(num, rel=1e-5, abs=1e-7)
