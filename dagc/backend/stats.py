"""The figures of `dagc stats`: scalar operations before and after optimisation.

*Before* is the chain rule applied node by node as the paper's DAG evaluates it: every
dependency computes its own scalars and derivatives, with no constant folding, no
simplification and no sharing between nodes (a node's value is still computed once: the
ghost nodes are the model's own common subexpressions). *After* is what the generated
`Evaluate` executes with the Jacobian (loops counted per iteration).
"""

from __future__ import annotations

from .emit import Emitter
from .lower import Dual, FlatLowering, lower_dep
from .names import Names
from .ssa import LEAVES, Graph, STAGE_OF_KIND


class _NaiveLowering(FlatLowering):
    def __init__(self, prog, g):
        super().__init__(prog.plan, g, Names())
        self.prog = prog

    def node(self, n: int) -> list:
        val = self.node_memo.get(n)
        if val is None:
            lay = self.prog.layouts[n]
            loads = [self.g.load(("scratch", n, k), st) for k, st in enumerate(lay.stages)]
            val = [Dual(loads[a]) for a in range(3)]
            P = self.model.num_params
            exp = self.prog.flat.seed_expansion
            for k, (a, p) in enumerate(lay.entries[3:], start=3):
                # the paper's DAG has no seeds: a seed entry stands for its parameters
                for p in (exp[p] if p >= P else (p,)):
                    val[a].d[p] = loads[k]
            self.node_memo[n] = val
        return val


def naive_cluster_ops(prog, root: int) -> int:
    model = prog.model
    g = Graph([STAGE_OF_KIND[p.kind] for p in model.params], fold=False, cse=False)
    low = _NaiveLowering(prog, g)
    low.seeds = False
    for n in prog.plan.clusters[root].tree:
        dep = model.nodes[n].dep
        ins = [low.node(m) for m in dep.node_inputs()]
        sc = [low.scalar(s) for s in dep.scalar_inputs()]
        k = [Dual(g.const(x)) for x in dep.numbers()]
        low.node_memo[n] = lower_dep(g, dep.kind, ins, sc, k)
    val = low.node_memo[root]
    roots = [val[a].v for a in range(3)] + [d for a in range(3) for d in val[a].d.values()]
    seen = set()
    stack = list(roots)
    while stack:
        v = stack.pop()
        if v in seen or g.ops[v] in LEAVES:
            continue
        seen.add(v)
        stack.extend(g.args[v])
    return len(seen)


def stats(model) -> dict:
    em = Emitter(model)
    em.build()
    prog = em.prog
    before = 0
    for u in prog.plan.units:
        before += naive_cluster_ops(prog, u.members[0]) * len(u.members)
    nnz = sum(len(c) for c in prog.row_cols)
    out = {
        "ops_before": before,
        "ops_after": em.stats["ops_after"],
        "ops_positions_only": em.stats["ops_positions"],
        "ops_prepare": em.stats["ops_prepare"],
        "ops_evaluate_prepared": em.stats["ops_prepared_evaluate"],
        "jacobian_nonzeros": nnz,
        "loops": len(prog.loops),
        "scratch_doubles": prog.scratch_size,
        "prepared_doubles": em.prepared_size,
    }
    return out
