"""Property tests of the back end on random models (tests/backend/randmodel.py).

- the generated C++ equals the reference evaluator on every entry point;
- the passes never change results: CSE off, folding off, no loops, another schedule;
- every SSA value is defined before its use and used after its definition;
- culling keeps exactly the roots that each output set reaches.
"""

from __future__ import annotations

import random
import shutil

import numpy as np
import pytest

import harness
from dagc.backend import Options, kir, printer
from dagc.backend.emit import Emitter
from dagc.backend.plan import node_inputs, scalar_refs
from dagc.evaluate import evaluate
from randmodel import random_model

SEEDS = list(range(8))
needs_cxx = pytest.mark.skipif(shutil.which(harness.CXX) is None, reason="no C++ compiler")


def random_qs(model, count: int, seed: int) -> list:
    rng = random.Random(seed)
    out = [[p.default for p in model.params]]
    for _ in range(count):
        out.append([p.default + rng.uniform(-0.4, 0.4) for p in model.params])
    return out


def check_against_reference(model, results, qs, tol=1e-9):
    N, P = len(model.outputs), model.num_params
    for q, r in zip(qs, results):
        pos, J = evaluate(model, q)
        pos, J = pos.ravel(), J
        assert harness.close(r["P0"][0], pos, tol), "Evaluate without Jacobian"
        assert harness.close(r["P"][0], pos, tol), "Evaluate positions"
        assert harness.close(r["J"][0].reshape(3 * N, P), J, tol), "Evaluate Jacobian"
        assert harness.close(r["SP0"][0], pos, tol), "EvaluateSparse without Jacobian"
        dense = harness.dense_from_sparse(3 * N, P, *r["pattern"], r["S"][0])
        assert harness.close(dense, J, tol), "EvaluateSparse"
        assert harness.close(r["RP0"][0], pos, tol), "EvaluatePrepared without Jacobian"
        assert harness.close(r["RP"][0], pos, tol), "EvaluatePrepared positions"
        assert harness.close(r["RJ"][0].reshape(3 * N, P), J, tol), "EvaluatePrepared Jacobian"
        for li, lod in enumerate(model.lods):
            lp, lj = evaluate(model, q, lod.name)
            assert harness.close(r["LP0"][li], lp.ravel(), tol), f"lod {lod.name} positions"
            assert harness.close(r["LP"][li], lp.ravel(), tol), f"lod {lod.name}"
            assert harness.close(r["LJ"][li].reshape(lj.shape), lj, tol), f"lod {lod.name} J"


@needs_cxx
@pytest.mark.parametrize("seed", SEEDS)
def test_generated_code_matches_reference(seed, tmp_path):
    model = random_model(seed)
    exe = harness.build(model, str(tmp_path), opt="-O0")
    qs = random_qs(model, 3, seed)
    check_against_reference(model, harness.run(exe, qs), qs)


VARIANTS = {
    "no-cse": Options(cse=False),
    "no-fold": Options(fold=False),
    "no-loops": Options(loop_min=0),
    "reverse-schedule": Options(schedule="reverse"),
    "no-schedule": Options(schedule="none"),
    "no-seeds": Options(seeds=False),
    "no-frames": Options(frames=False),
    "streamed": Options(stream_bytes=0),       # non-temporal stores of the Jacobian
}


@needs_cxx
@pytest.mark.parametrize("seed", SEEDS[:3])
def test_passes_never_change_results(seed, tmp_path):
    model = random_model(seed)
    qs = random_qs(model, 2, seed + 100)
    base = harness.run(harness.build(model, str(tmp_path / "base"), opt="-O0"), qs)
    for name, opts in VARIANTS.items():
        exe = harness.build(model, str(tmp_path / name), opt="-O0", options=opts)
        other = harness.run(exe, qs)
        for a, b in zip(base, other):
            for key in ("P0", "P", "J", "RP", "RJ"):
                # Identical arithmetic, only shared, folded or reordered: equal to rounding.
                assert harness.close(a[key][0], b[key][0], 1e-13), f"{name}: {key}"
        check_against_reference(model, other, qs)


# -- static checks of the kernels (on the kernel IR) -----------------------------------

def _check_kernel(k):
    """Every name a statement uses is an argument, a constant of the file (kFoo) or
    defined before it in an enclosing scope; every SSA value defined is used; no name is
    defined twice in one function."""
    fn = k.function
    args = {name for _, name in fn.args}
    uses: dict = {}
    last_use: dict = {}      # name -> how many SSA values were defined at its last use
    ssa_defs = []

    def use(names, scope, where):
        for t in names:
            if t.startswith("k") and t[1:2].isupper():
                continue      # tables and constants of the file
            assert t in scope, f"{fn.name}: {t!r} used before its definition: {where}"
            uses[t] = uses.get(t, 0) + 1
            last_use[t] = len(ssa_defs)

    def define(name, scope, ssa):
        assert name not in scope, f"{fn.name}: {name!r} defined twice in one scope"
        scope.add(name)
        if ssa:
            ssa_defs.append((name, len(ssa_defs)))

    def visit(stmts, scope):
        for s in stmts:
            if isinstance(s, kir.Def):
                use(s.symbols(), scope, s)
                define(s.name, scope, s.ctype == "const double")
            elif isinstance(s, kir.Buffer):
                define(s.name, scope, False)
            elif isinstance(s, kir.If):
                inner = set(scope)
                if s.init is not None:
                    use(s.init.symbols(), scope, s)
                    inner.add(s.init.name)
                use(kir.expr_symbols(s.test), inner, s)
                visit(s.then, set(inner))
                visit(s.otherwise, set(inner))
            elif isinstance(s, kir.For):
                use(kir.expr_symbols(s.count), scope, s)
                visit(s.body, set(scope) | {s.var})
            elif isinstance(s, kir.Block):
                visit(s.body, scope)
            else:
                use(s.symbols(), scope, s)

    visit(fn.body, set(args))
    # A value is used after its definition (names repeat across loops: compare positions).
    unused = [n for n, at in ssa_defs if last_use.get(n, -1) <= at]
    assert not unused, f"{fn.name}: values defined but never used: {unused[:5]}"
    # Every argument the body reads is named, the others are not.
    text = printer.function(fn)
    for ctype, name in fn.args:
        assert (f"{ctype} {name}" in text) == (name in fn.symbols()), (fn.name, name)
    # A guarded straight-line node: the guard reads its row of kFlatRow.
    for s in fn.statements():
        if isinstance(s, kir.If) and s.init is not None:
            assert s.init.name == "n" and printer.expr(s.init.value).startswith("kFlatRow[set]")


def reachable_roots(model, plan, output_nodes) -> set:
    """Roots an output set needs, computed independently of the back end's culling."""
    refs = scalar_refs(model)
    inputs = node_inputs(model, refs)
    seen = set(output_nodes)
    stack = list(output_nodes)
    while stack:
        n = stack.pop()
        for m in inputs[n]:
            if m not in seen:
                seen.add(m)
                stack.append(m)
    return {n for n in seen if n in plan.clusters}


@pytest.mark.parametrize("seed", SEEDS + [100, 101, 102])
def test_ssa_defined_before_use_and_culling_exact(seed):
    model = random_model(seed, mesh=10 + seed % 7)
    em = Emitter(model)
    em.build()
    plan = em.prog.plan
    for name, k in em.kernels.items():
        _check_kernel(k)
        if k.spec.mode == "prepare":
            continue
        sets = [list(model.outputs)] + [[model.outputs[i] for i in lod.nodes]
                                        for lod in model.lods]
        for s, outs in enumerate(sets[:len(k.roots_by_set)]):   # lods: if it serves them
            expected = reachable_roots(model, plan, outs)
            roots = k.roots_by_set[s]
            if k.spec.mode == "all":
                assert roots == expected, (name, s)
            else:   # EvaluatePrepared skips what Prepare computed entirely
                assert roots <= expected, (name, s)


def test_face_size_kernels_are_well_formed():
    """The same static checks on a model with loops, scratch storage and staging."""
    from randmodel import Builder  # noqa: F401
    model = random_model(7, mesh=60)
    em = Emitter(model)
    em.build()
    assert em.prog.loops, "expected loops"
    for k in em.kernels.values():
        _check_kernel(k)


@pytest.mark.parametrize("seed", [3, 7])
def test_streamed_kernels_are_well_formed(seed):
    """With non-temporal stores: the same checks, every Jacobian entry of a node stored
    exactly once (in pairs, the structural zeros as 0.0), and one fence per kernel."""
    model = random_model(seed, mesh=40)
    em = Emitter(model, options=Options(stream_bytes=0))
    em.build()
    P3 = 3 * model.num_params
    for k in em.kernels.values():
        _check_kernel(k)
        stmts = list(k.function.statements())
        streams = [s for s in stmts if isinstance(s, kir.Stream)]
        if not (k.spec.jac and k.spec.mode != "prepare"):
            assert not streams, k.spec.name
            continue
        assert k.streams and isinstance(k.function.body[-1], kir.Fence)
        assert sum(isinstance(s, kir.Fence) for s in stmts) == 1
        assert not any(isinstance(s, kir.ZeroFill) for s in stmts)
        assert not any(isinstance(s, kir.Store) and
                       printer.expr(s.target).startswith(("jac[", "jacobian[")) for s in stmts)
        # each block of streamed stores: pairs at 0, 2, 4, ... then one single when odd
        for s in stmts:
            blocks = [s.then, s.otherwise] if isinstance(s, kir.If) else []
            for block in blocks:
                run = [x for x in block if isinstance(x, kir.Stream)]
                if not run:
                    continue
                starts = [x.offset for x in run]
                assert starts == list(range(starts[0], starts[0] + 2 * len(run), 2)), starts
                assert all(len(x.values) == 2 for x in run[:-1])


def test_small_models_do_not_stream():
    model = random_model(3, mesh=40)
    em = Emitter(model)       # default: only a Jacobian past 8 MiB is streamed
    em.build()
    assert not any(k.streams for k in em.kernels.values())
    text = em.context()
    assert not text["stream"]


def split_model():
    """A loop whose members read roots of different Jacobian layouts: it must split."""
    from dagc import ir
    from randmodel import Builder
    b = Builder("split")
    p0 = b.param("a", "local", 0.3)
    p1 = b.param("b", "static", -0.2)
    roots = []
    for i in range(12):
        base = b.node(f"base[{i}]", ir.Dep("fixed", c=(i * 0.1, 1.0, -0.5)))
        s = b.s("mul", p0 if i % 3 else p1, b.c(0.5 + i))
        roots.append(b.node(f"g[{i}]", ir.Dep("add_vector", terms=((1.0, base),),
                                               vectors=((s, (1.0, 0.5, 0.0)),))))
    for i in range(12):      # two readers each: g[i] are roots
        b.node(f"u[{i}]", ir.Dep("linear", terms=((2.0, roots[i]),), c=(0.0, 1.0, 0.0)),
               normal=True)
        b.node(f"v[{i}]", ir.Dep("scale", p=roots[i], s=b.s("add", p0, b.c(1.0)),
                                 center=(b.c(0.0), b.c(0.0), b.c(0.0))), normal=True)
    m = b.finish()
    m.lods = [ir.Lod("some", [0, 3, 5, 8, 13])]
    return m


@needs_cxx
def test_loops_split_where_layouts_differ(tmp_path):
    model = split_model()
    em = Emitter(model)
    em.build()
    sizes = sorted(len(u.body.members) for u in em.prog.loops)
    assert len(sizes) >= 3, sizes            # u, v each split by the layout of g
    for k in em.kernels.values():
        _check_kernel(k)
    exe = harness.build(model, str(tmp_path), opt="-O0")
    qs = random_qs(model, 2, 5)
    check_against_reference(model, harness.run(exe, qs), qs)


@needs_cxx
@pytest.mark.parametrize("seed", [3, 7])
def test_lods_repeated_overlapping_and_scattered(seed, tmp_path):
    """Lods sharing the kernels of every node: overlapping, in any order, a node listed
    twice (its rows copied), nodes read by other nodes of the lod."""
    from dagc import ir
    model = random_model(seed, mesh=12)
    n = len(model.outputs)
    rng = random.Random(seed)
    a = sorted(rng.sample(range(n), max(2, n // 2)))
    b = sorted(rng.sample(range(n), max(2, n // 3)), reverse=True)
    model.lods = [ir.Lod("half", a + [a[0]]), ir.Lod("third", b), ir.Lod("one", [n - 1])]
    exe = harness.build(model, str(tmp_path), opt="-O1")
    qs = random_qs(model, 2, seed)
    check_against_reference(model, harness.run(exe, qs), qs)
    em = Emitter(model)
    em.build()
    for k in em.kernels.values():
        _check_kernel(k)
