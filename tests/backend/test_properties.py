"""Property tests of the back end on random models (tests/backend/randmodel.py).

- the generated C++ equals the reference evaluator on every entry point;
- the passes never change results: CSE off, folding off, no loops, another schedule;
- every SSA value is defined before its use and used after its definition;
- culling keeps exactly the roots that each output set reaches.
"""

from __future__ import annotations

import random
import re
import shutil

import numpy as np
import pytest

import harness
from dagc.backend import Options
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


# -- static checks of the kernels ------------------------------------------------------
_DEF = re.compile(r"^(?:const )?(?:double|int)(?:\*)? ?(?:const )?([A-Za-z_]\w*)"
                  r"(?:\[\d+\])? = (.*);$")
_STORE = re.compile(r"^(.+?) = (.*);$")
_NUMBER = re.compile(r"\b\d+(?:\.\d*)?(?:e[+-]?\d+)?\b")
_ALLOWED = {"sparse", "set", "q", "positions", "jacobian", "prep", "scratch", "HUGE_VAL", "i",
            "j"}


def _tokens(expr: str) -> list:
    expr = re.sub(r"(std|[A-Z]\w*)::\w+", "", expr)     # std:: and the struct's members
    expr = _NUMBER.sub("", expr)
    return re.findall(r"[A-Za-z_]\w*", expr)


def _check_kernel(k):
    """Defined before use, used after definition (SSA values), per scope."""
    defined = set(_ALLOWED)
    uses: dict = {}
    ssa_defs = []

    def visit(lines, scope):
        for line in lines:
            line = " ".join(line.split())      # a statement laid out on several lines
            if line in ("if (sparse) {", "} else {", "}", "if (n >= 0) {") or \
                    line.startswith(("std::memset", "std::copy_n", "std::unique_ptr",
                                     "StreamFence();")):
                continue
            stream = re.fullmatch(r"Stream(?:One|Pair)\((.*)\);", line)
            if stream:      # non-temporal stores: its arguments are uses
                for t in _tokens(stream.group(1)):
                    assert t in scope, f"{k.spec.name}: {t!r} used before definition: {line}"
                    uses[t] = uses.get(t, 0) + 1
                continue
            m = _DEF.match(line)
            target = None
            if m:
                name, rhs = m.group(1), m.group(2)
            else:
                s = _STORE.match(line)
                assert s, f"{k.spec.name}: unexpected line {line!r}"
                target, rhs = s.group(1), s.group(2)
                name = None
            for t in _tokens(rhs) + (_tokens(target) if target else []):
                if t.startswith("k") and t[1:2].isupper():
                    continue      # tables and constants of the file
                assert t in scope, f"{k.spec.name}: {t!r} used before its definition: {line}"
                uses[t] = uses.get(t, 0) + 1
            if name:
                scope.add(name)
                if line.startswith("const double "):
                    ssa_defs.append(name)

    if k.preamble:
        for line in k.preamble:
            m = re.match(r"^double (\w+)\[\d+\];$", line) or \
                re.match(r"^double\* const (\w+) = ", line)
            if m:
                defined.add(m.group(1))
    for item in k.items:
        if item.loop:
            inner = set(defined) | {"i", "j"}
            visit(item.head + item.lines, inner)
        else:
            visit(item.pre, defined)
            if item.guard:      # a node skipped in some output sets: its values are its own
                assert re.fullmatch(r"if \((const int n = kFlatRow\[set\]\[\d+\]; n (>= 0|!= -2)"
                                    r"|kFlatRow\[set\]\[\d+\] != -2)\) \{", item.guard), item.guard
                inner = set(defined) | ({"n"} if "const int n" in item.guard else set())
                visit(item.lines, inner)
            else:
                visit(item.lines, defined)
    unused = [n for n in ssa_defs if uses.get(n, 0) == 0]
    assert not unused, f"{k.spec.name}: values defined but never used: {unused[:5]}"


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
        lines = [x.strip() for it in k.items for x in it.lines]
        if not (k.spec.jac and k.spec.mode != "prepare"):
            assert not any(x.startswith("Stream") for x in lines), k.spec.name
            continue
        assert k.streams and k.epilogue == ["StreamFence();  // the streamed stores are complete"]
        assert not any(x.startswith(("jac[", "jacobian[", "std::memset")) for x in lines)
        # each dense block: pairs at 0, 2, 4, ... then one single when 3P is odd
        block = []
        for x in lines + ["} else {"]:
            m = re.match(r"Stream(One|Pair)\((jac|jacobian)(?: \+ (\d+))?, ", x)
            if m:
                block.append((m.group(1), int(m.group(3) or 0)))
            elif block:
                starts = [o for _, o in block]
                assert starts == list(range(starts[0], starts[0] + 2 * len(block), 2)), x
                assert all(kind == "Pair" for kind, _ in block[:-1])
                block = []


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
