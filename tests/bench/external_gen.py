#!/usr/bin/env python3
"""Builds a model from its IR in SymForce or CasADi and has the package generate its
C/C++ code for the positions and the full Jacobian, the way a user of that package would:

    external_gen.py casadi|symforce|symforce_per_node IR.json OUTDIR NAME

Writes, in OUTDIR:
  casadi:   NAME.c, NAME.h   (casadi.CodeGenerator; function NAME(q) -> positions, J^T)
  symforce: NAME.h           (symforce.codegen.Codegen, C++; sym::NAME(q, &positions, &J^T))
and NAME.stats.json with the phases' times. The Jacobian is the package's own
differentiation (casadi.jacobian, sf.Matrix.jacobian); both write it transposed
(P x 3N, column-major), which is the (3N x P) row-major layout of dagc's Evaluate.

symforce_per_node: the same SymForce code generation, with the Jacobian by the chain
rule over the DAG (ir_symbolic.build_positions_and_jacobian): SymForce's jacobian of
each scalar operation and each node's formula in its operands, chained forward, instead
of sf.Matrix.jacobian of the flattened positions (which on a frame chain differentiates
every path from an output to the parameters apart: on models/hand it does not finish
within 8 GB).

Run by tests/bench/run under a memory and a time cap, in the bench venv.
"""
import json
import os
import resource
import sys
import time

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
from ir_symbolic import build_positions, build_positions_and_jacobian  # noqa: E402


def gen_casadi(ir, outdir, name, stats):
    import casadi as ca

    class Ops:
        sin, cos, tan = ca.sin, ca.cos, ca.tan
        asin, acos, atan = ca.asin, ca.acos, ca.atan
        exp, log, sqrt, fabs = ca.exp, ca.log, ca.sqrt, ca.fabs
        atan2, fmod, fmin, fmax = ca.atan2, ca.fmod, ca.fmin, ca.fmax

        @staticmethod
        def pow(a, b):
            return a ** b

        @staticmethod
        def const(v):
            return float(v)

    nparams = len(ir["params"])
    t0 = time.perf_counter()
    q = ca.SX.sym("q", nparams)
    qs = [q[i] for i in range(nparams)]
    pos = build_positions(ir, qs, Ops)
    p = ca.vertcat(*[ca.SX(x) if isinstance(x, float) else x for x in pos])
    stats["build_s"] = time.perf_counter() - t0
    t0 = time.perf_counter()
    jac = ca.jacobian(p, q)
    stats["jacobian_s"] = time.perf_counter() - t0
    t0 = time.perf_counter()
    f = ca.Function(name, [q], [p, ca.densify(jac.T)], ["q"], ["positions", "jacobian_t"])
    cg = ca.CodeGenerator(name + ".c", {"with_header": True})
    cg.add(f)
    cg.generate(outdir + os.sep)
    stats["codegen_s"] = time.perf_counter() - t0
    stats["files"] = [name + ".c", name + ".h"]


def gen_symforce(ir, outdir, name, stats, per_node=False):
    import symforce

    import symforce.symbolic as sf
    from symforce.codegen import Codegen, CppConfig
    from symforce.values import Values

    class Ops:
        sin, cos, tan = sf.sin, sf.cos, sf.tan
        asin, acos, atan = sf.asin, sf.acos, sf.atan
        exp, log, sqrt, fabs = sf.exp, sf.log, sf.sqrt, sf.Abs
        atan2, fmod, fmin, fmax = sf.atan2, sf.Mod, sf.Min, sf.Max

        @staticmethod
        def pow(a, b):
            return a ** b

        @staticmethod
        def const(v):
            return float(v)

    nparams = len(ir["params"])
    t0 = time.perf_counter()
    q = sf.Matrix(nparams, 1).symbolic("q")
    qs = [q[i] for i in range(nparams)]
    if per_node:
        count = [0]

        def symbols(n):
            count[0] += n
            return [sf.Symbol(f"_x{count[0] - n + k}") for k in range(n)]

        def jacobian(exprs, syms):
            return [[sf.S(e).diff(x) for x in syms] for e in exprs]

        def subs(e, at):
            return sf.S(e).subs(at)

        def add_all(terms):
            return sf.Add(*[sf.S(t) for t in terms])

        def progress(done, total):
            if done % 25 == 0 or done == total:
                print(f"per-node Jacobian: {done} of {total} nodes after "
                      f"{time.perf_counter() - t0:.0f} s, {time.process_time():.0f} s CPU, "
                      f"peak {resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024:.0f} MB",
                      file=sys.stderr, flush=True)

        pos, rows = build_positions_and_jacobian(ir, qs, Ops, symbols, jacobian, subs, add_all,
                                                 progress=progress)
        p = sf.Matrix(len(pos), 1, [sf.S(x) for x in pos])
        jac = sf.Matrix.zeros(len(pos), nparams)
        for r, d in enumerate(rows):
            for c, e in d.items():
                jac[r, c] = sf.S(e)
        stats["build_s"] = time.perf_counter() - t0
        stats["jacobian"] = "per node (chained)"
    else:
        pos = build_positions(ir, qs, Ops)
        p = sf.Matrix(len(pos), 1, [sf.S(x) for x in pos])
        stats["build_s"] = time.perf_counter() - t0
        t0 = time.perf_counter()
        jac = p.jacobian(q)
    stats["jacobian_s"] = time.perf_counter() - t0
    t0 = time.perf_counter()
    cg = Codegen(
        inputs=Values(q=q),
        outputs=Values(positions=p, jacobian_t=jac.T),
        config=CppConfig(),
        name=name,
        return_key=None,
    )
    cg.generate_function(output_dir=outdir, skip_directory_nesting=True)
    stats["codegen_s"] = time.perf_counter() - t0
    stats["files"] = sorted(f for f in os.listdir(outdir) if f.endswith((".h", ".cc")))


def main():
    if len(sys.argv) != 5 or sys.argv[1] not in ("casadi", "symforce", "symforce_per_node"):
        sys.exit(__doc__)
    tool, ir_path, outdir, name = sys.argv[1:]
    with open(ir_path) as f:
        ir = json.load(f)
    os.makedirs(outdir, exist_ok=True)
    stats = {"tool": tool}
    t0 = time.perf_counter()
    if tool == "casadi":
        gen_casadi(ir, outdir, name, stats)
    else:
        gen_symforce(ir, outdir, name, stats, per_node=tool == "symforce_per_node")
    stats["total_s"] = time.perf_counter() - t0
    with open(os.path.join(outdir, name + ".stats.json"), "w") as f:
        json.dump(stats, f, indent=1)


if __name__ == "__main__":
    main()
