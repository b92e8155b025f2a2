"""Cutting kernels out of the program: culling, staging and scheduling.

A kernel is one generated C++ function, built as kernel IR (kir.py: definitions, stores,
loops; printed by printer.py), with or without the Jacobian, in one *mode* (`Mode`):

- ``all``       computes everything (Evaluate, EvaluateSparse, EvaluateLod of a model
                without static parameters);
- ``evaluate``  computes only what depends on a global or local parameter and reads the
                static values from the Prepared buffer (EvaluatePrepared; with Prepare into
                a local buffer also Evaluate, EvaluateSparse and EvaluateLod);
- ``prepare``   computes the static values that `evaluate` reads (Prepare).

Every kernel serves every *output set* (`OutputSets`: all normal nodes, then the nodes of
each `lod`); when the model has lods the set is a run-time argument.
Culling: only the roots the output set reaches are computed — a loop runs the iterations
the set needs (from tables), a straight-line node is skipped when the set does not need
it — and only the values their stores reach (positions, Jacobian entries when wanted,
scratch entries other units read). A value that several straight-line nodes or loops
share is computed for every set.
Streamed stores: when the model's dense Jacobian is larger than `Options.stream_bytes`
(it cannot stay in the caches), each node's Jacobian entries are written in pairs with
`StreamPair` (non-temporal stores, which skip the read for ownership of ordinary stores,
and half as many store instructions as one per entry), and the kernel ends with
`StreamFence`.
Scheduling: units run in the program's order (every root before its readers, source
order otherwise), loop iterations in output order; inside a unit the values are ordered
depth-first from the stores (a value right before its first use, each node's results
written together) or in creation order (a value with its derivatives), whichever keeps
definitions closer to their uses.

The pieces: `FlatCode` (the flat graph's values as definitions, named in the kernel's
scope), `StraightLineCode` (a Block per straight-line node), `LoopCode` (a Block per loop:
its stores, the body's schedule, its head), `LoopTables` (the constant tables the loops
read), `jacobian_stores` (a node's Jacobian: dense with its zeros, CSR, streamed), and
`KernelBuilder`, which runs the units in order and makes the Function.
"""

from __future__ import annotations

import os
import re
from dataclasses import dataclass, field
from typing import Optional

from . import kir
from .kir import Block, Cmp, Cond, Def, If, Int, Member, Num, Store, Sym, add, at, mul
from .lower import node_values
from .names import Scope, cpp_comment, strip_indices
from .program import FlatUnit, LoopUnit, Program
from .ssa import STAGE_DYNAMIC, STAGE_STATIC

# Names the generated functions use themselves; model names never take them.
RESERVED = {"q", "positions", "jacobian", "scratch", "scratch_storage", "prep", "prepared",
            "i", "j", "n", "k", "sparse", "std", "pos", "jac", "jo", "out", "pb", "t",
            "StreamOne", "StreamPair", "StreamFence", "HUGE_VAL"}
_LOCAL_PATTERN = re.compile(r"^(in|ps|jac)\d+$|^k[A-Z]|^t\d+$")

# A static per-node value of at most this many operations (from tables and shared static
# values) is recomputed by EvaluatePrepared: loading it from Prepared costs as much.
RECOMPUTE_MAX = 4

# Local buffers (scratch storage, Evaluate's Prepared values) up to this many doubles live
# on the stack, larger ones on the heap.
STACK_DOUBLES = 2048

# The kernels' arguments.
Q, POSITIONS, JACOBIAN, SPARSE, SET = (Sym("q"), Sym("positions"), Sym("jacobian"),
                                      Sym("sparse"), Sym("set"))
PREP, SCRATCH = Sym("prep"), Sym("scratch")
N = Sym("n")


def zero_runs(entries: list, params: int) -> list:
    """The structural zeros of a node's dense Jacobian block (3 rows of `params`), as runs
    (offset, length) from the block's first entry.

    >>> zero_runs([(0, 1), (0, 2), (2, 0)], 3)
    [(0, 1), (3, 3), (7, 2)]
    """
    nonzero = {a * params + p for a, p in entries}
    runs = []
    for d in range(3 * params):
        if d in nonzero:
            continue
        if runs and sum(runs[-1]) == d:
            runs[-1] = (runs[-1][0], runs[-1][1] + 1)
        else:
            runs.append((d, 1))
    return runs


def _stream(base: kir.Expr, first: int, values: list) -> list:
    """Non-temporal stores of `values` to `base + first` onwards, in pairs."""
    out = [kir.Stream(base, first + o, (values[o], values[o + 1]))
           for o in range(0, len(values) - 1, 2)]
    if len(values) % 2:
        out.append(kir.Stream(base, first + len(values) - 1, (values[-1],)))
    return out


def _spread(g, order: list) -> int:
    """Sum over operand uses of the statements between definition and use."""
    at_ = {v: i for i, v in enumerate(order)}
    total = 0
    for v in order:
        i = at_[v]
        for a in g.args[v]:
            j = at_.get(a)
            if j is not None:
                total += i - j
    return total


class KernelScope(Scope):
    def take(self, hint: str) -> str:
        if hint == "t":
            k = self.count.get("t", -1)
            while True:
                k += 1
                cand = f"t{k}"
                if cand not in self.used:
                    self.count["t"] = k
                    self.used.add(cand)
                    return cand
        if _LOCAL_PATTERN.match(hint):
            hint = "v_" + hint
        return super().take(hint)

    def child(self) -> "KernelScope":
        s = KernelScope()
        s.used = set(self.used)
        s.count = dict(self.count)
        return s


@dataclass
class Table:
    name: str
    ctype: str               # "double", "int" or "const int*" (rows: C++ names)
    rows: list               # list of numbers, or list of lists (2-D)
    comment: str = ""


@dataclass
class KernelSpec:
    name: str
    mode: str                # all | evaluate | prepare
    jac: bool
    sparse: bool = False     # a run-time `bool sparse`: dense or CSR Jacobian
    comment: str = ""
    lods: bool = True        # serves the lods' output sets too (else every node only)


@dataclass
class Kernel:
    spec: KernelSpec
    function: kir.Function
    ops: int                                    # operations for every node (set 0)
    roots: set = field(default_factory=set)     # roots computed for every node (set 0)
    distance: tuple = (0, 0, 0)                 # see KernelBuilder._measure
    ops_by_set: list = field(default_factory=list)     # operations per output set
    roots_by_set: list = field(default_factory=list)   # roots computed per output set
    streams: bool = False                              # writes with StreamPair


def dense_jacobian_bytes(model) -> int:
    """The size of the model's dense Jacobian, (3 * nodes) x params doubles."""
    return 3 * len(model.outputs) * model.num_params * 8


def streams_jacobian(prog: Program) -> bool:
    """Whether the model's Jacobian kernels write with non-temporal stores (its dense
    Jacobian is larger than Options.stream_bytes)."""
    limit = prog.options.stream_bytes if prog.options is not None else -1
    return limit >= 0 and dense_jacobian_bytes(prog.model) > limit


class OutputSets:
    """The output sets: every normal node (set 0, `kSetAll`), then the nodes of each lod
    (`kSetLod0`, ...). Per set: each node's row (its first occurrence; later ones are
    copies, `dups`) and the roots it needs (its nodes and everything they read)."""

    SKIP = -2       # kFlatRow: not computed in this set
    INPUT = -1      # kFlatRow, kLoop3Rows: computed for other nodes only

    def __init__(self, prog: Program):
        model = prog.model
        orders = [list(model.outputs)]
        orders += [[model.outputs[i] for i in lod.nodes] for lod in model.lods]
        self.count = len(orders)
        self.sizes = [len(o) for o in orders]
        self.rows: list = []         # per set: root -> row
        self.dups: list = []         # per set: [(row, row of a repeated node)]
        self.needed: list = []       # per set: roots computed
        clusters = prog.plan.clusters
        for order in orders:
            rows, dups = {}, []
            for idx, r in enumerate(order):
                if r in rows:
                    dups.append((rows[r], idx))
                else:
                    rows[r] = idx
            needed = set(rows)
            stack = list(needed)
            while stack:
                for m in clusters[stack.pop()].reads:
                    if m not in needed:
                        needed.add(m)
                        stack.append(m)
            self.rows.append(rows)
            self.dups.append(dups)
            self.needed.append(needed)

    def every_node(self) -> "OutputSets":
        """The sets of a kernel that serves every node only."""
        one = object.__new__(OutputSets)
        one.count, one.sizes = 1, self.sizes[:1]
        one.rows, one.dups, one.needed = self.rows[:1], self.dups[:1], self.needed[:1]
        return one

    @property
    def multi(self) -> bool:
        """Whether the kernels take the set as an argument (the model has lods)."""
        return self.count > 1

    @staticmethod
    def name(s: int) -> str:
        return "kSetAll" if s == 0 else f"kSetLod{s - 1}"


class Staging:
    """Where the static values live in the Prepared buffer (shared by the kernels)."""

    def __init__(self):
        self.flat_slot: dict = {}        # flat value -> slot
        self.flat_first: dict = {}       # unit index -> flat values first read there
        self.loop_slots: dict = {}       # loop id -> {body value: slot}
        self.frozen = False

    def flat(self, v: int, ui: int) -> int:
        s = self.flat_slot.get(v)
        if s is None:
            assert not self.frozen, "staging slot requested after Prepare was laid out"
            s = self.flat_slot[v] = len(self.flat_slot)
            self.flat_first.setdefault(ui, []).append(v)
        return s

    def loop(self, loop_id: int, v: int) -> int:
        slots = self.loop_slots.setdefault(loop_id, {})
        s = slots.get(v)
        if s is None:
            assert not self.frozen, "staging slot requested after Prepare was laid out"
            s = slots[v] = len(slots)
        return s


class SourceText:
    """Quotes `.dag` lines in comments (`file:line  text`), the text from the IR
    (ir.Model.lines): the generated code is a function of the IR alone."""

    def __init__(self, model):
        self.text = model.lines
        self.main = os.path.basename(model.source) if model.source else model.name + ".dag"

    def quote(self, file: str, line: int) -> str:
        name = file or self.main
        text = " ".join(self.text.get((file, line), "").split())
        head = f"{name}:{line}"
        return cpp_comment(f"{head}  {text}" if text else head, 75)


# -- where a kernel's values come from and go to ------------------------------------------

class Mode:
    """What one kernel mode computes, reads and stores (module docstring: `all`,
    `evaluate`, `prepare`)."""

    def __init__(self, name: str, jac: bool):
        self.name = name
        self.jac = jac

    def boundary(self, g, v: int) -> bool:
        """EvaluatePrepared reads a static value from Prepared instead of computing it."""
        return (self.name == "evaluate" and g.stage[v] == STAGE_STATIC
                and g.ops[v] not in ("const", "load"))

    def stored_array(self, stage: int) -> kir.Sym:
        """Where a stored node entry of this stage is read from (the Prepared copy holds
        the static ones)."""
        if self.name == "all" or (self.name == "evaluate" and stage == STAGE_DYNAMIC):
            return SCRATCH
        return PREP

    def stores_entry(self, k: int, stage: int) -> bool:
        """Whether this kernel writes entry `k` (layout order) of a stored node."""
        if k >= 3 and not self.jac:
            return False
        if self.name == "prepare":
            return stage <= STAGE_STATIC
        return self.name == "all" or stage == STAGE_DYNAMIC


def jacobian_stores(stores: list, base: kir.Expr, first: int, params: int, entries: list,
                    sparse: bool, stream: bool) -> list:
    """The Jacobian stores of one node, [(value, dense index, CSR index)] into `base`:
    dense, also the structural zeros of its rows (from `base + first`); with the layout
    chosen at run time (`sparse`), CSR or dense; streamed in pairs when `stream`."""
    P3 = 3 * params
    if stream and P3:
        # the node's entries in pairs, streamed (dense: its 3 rows with their zeros)
        row = [Num(0.0)] * P3
        for x, d, _ in stores:
            row[d - first] = x
        dense = _stream(base, first, row)
        low = min((c for _, _, c in stores), default=0)
        csr = _stream(base, low, [x for x, _, _ in sorted(stores, key=lambda s: s[2])])
    else:
        dense = [Store(at(base, d), x) for x, d, _ in stores]
        dense += [kir.ZeroFill(base, first + o, n) for o, n in zero_runs(entries, params)]
        csr = [Store(at(base, c), x) for x, _, c in stores]
    if not sparse or not dense:
        return dense
    return [If(SPARSE, tuple(csr), tuple(dense))]


class FlatCode:
    """The values of the model's one flat graph as definitions in one kernel: each
    defined once, right before its first use, named in the kernel's scope."""

    def __init__(self, builder: "KernelBuilder"):
        self.b = builder
        self.g = builder.prog.g
        self.scope = KernelScope(RESERVED)
        self.value: dict = {}            # flat value -> kir.Sym of its definition
        self.order: list = []            # values defined (operations), in order
        self.ops = 0                     # operations defined so far

    def expr(self, v: int) -> kir.Expr:
        g = self.g
        if g.ops[v] == "const":
            return Num(g.args[v][0])
        return self.value[v]

    def leaf(self, v: int) -> bool:
        """Read, not computed: a parameter, a stored entry, a value from Prepared."""
        return self.b.mode.boundary(self.g, v) or self.g.ops[v] in ("param", "load")

    def defs(self, roots: list, ui: int) -> list:
        """Definitions of the flat values `roots` need, each before its first use."""
        g = self.g
        done = self.value
        # 1. What is needed, depth-first from the roots (leaves: parameters, loads and,
        #    in EvaluatePrepared, the static values read from Prepared).
        order = []
        seen = set()
        for r in roots:
            stack = [(r, False)]
            while stack:
                v, expanded = stack.pop()
                if v in done or v in seen:
                    continue
                if g.ops[v] == "const":
                    continue
                if expanded or self.leaf(v):
                    seen.add(v)
                    order.append(v)
                    continue
                stack.append((v, True))
                for a in reversed(g.args[v]):
                    if a not in done and a not in seen:
                        stack.append((a, False))
        # 2. The schedule: depth-first or creation order, whichever keeps values closer
        #    to their uses.
        order = self.b.choose(g, order)
        # 3. The definitions.
        return [self._define(v, ui) for v in order]

    def _define(self, v: int, ui: int) -> Def:
        g, b = self.g, self.b
        op = g.ops[v]
        if not self.leaf(v):
            self.order.append(v)
            self.ops += 1
            name = self.scope.take(g.hint.get(v, "t"))
            value = kir.Call(op, tuple(self.expr(a) for a in g.args[v]))
        elif b.mode.boundary(g, v):
            name = self.scope.take(g.hint.get(v, self._param_hint(v)))
            value = at(PREP, add(Sym("kPrepFlat"), b.staging.flat(v, ui)))
        elif op == "param":
            # q_rot_0 = q[4]: named apart from the temporaries t0, t1, ...
            name = self.scope.take("q_" + self._param_hint(v))
            value = at(Q, g.args[v][0])
        else:
            _, root, k = g.args[v][0]
            name = self.scope.take(g.hint.get(v, "t"))
            value = at(b.mode.stored_array(g.stage[v]), b.prog.scratch_off[root] + k)
        self.value[v] = Sym(name)
        return Def("const double", name, value)

    def _param_hint(self, v: int) -> str:
        g = self.g
        if g.ops[v] == "param":
            return self.b.prog.flat.param_names[g.args[v][0]]
        return "t"


class LoopTables:
    """The constant tables of the loops (shared by every kernel): per-iteration constants,
    output rows, scratch offsets, and with lods the iterations and rows of each set."""

    def __init__(self, prog: Program, sets: OutputSets, tables: dict):
        self.prog = prog
        self.sets = sets
        self.t = tables

    def base(self, u: LoopUnit) -> None:
        body, prog, X, t = u.body, self.prog, u.id, self.t
        bg = body.g
        if bg.columns and f"kLoop{X}Consts" not in t:
            rows = [list(r) for r in zip(*[c.tolist() for c in bg.columns])]
            t[f"kLoop{X}Consts"] = Table(f"kLoop{X}Consts", "double", rows)
        if prog.model.nodes[body.members[0]].normal and f"kLoop{X}Node" not in t:
            t[f"kLoop{X}Node"] = Table(f"kLoop{X}Node", "int",
                                       [prog.plan.out_pos[r] for r in body.members],
                                       "output index of each iteration's node")
        if body.members[0] in prog.materialized and f"kLoop{X}Scratch" not in t:
            t[f"kLoop{X}Scratch"] = Table(f"kLoop{X}Scratch", "int",
                                          [prog.scratch_off[r] for r in body.members],
                                          "where each iteration stores its node")
        if body.ext and f"kLoop{X}Reads" not in t:
            rows = [[prog.scratch_off[slot[m]] for slot in body.ext]
                    for m in range(len(body.members))]
            t[f"kLoop{X}Reads"] = Table(f"kLoop{X}Reads", "int", rows,
                                        "where each iteration reads its input nodes")

    def sets_of(self, u: LoopUnit, parts: list, with_out: bool) -> bool:
        """With lods: how many iterations each output set runs (kLoop3Count: a prefix of
        the members, which program.py orders so) or, when a set's are not a prefix, which
        (kLoop3Iters; True returned); for a loop of normal nodes, their output rows
        (kLoop3Rows; -1: computed for other nodes only)."""
        X, members, sets, t = u.id, u.body.members, self.sets, self.t
        name = f"kLoop{X}Count"
        lists = any(p != list(range(len(p))) for p in parts)
        if name not in t:
            t[name] = Table(name, "int", [len(p) for p in parts],
                            "iterations per output set (every node, then each lod)")
            if lists:
                ptrs = []
                for s, p in enumerate(parts):
                    if not p:
                        ptrs.append("nullptr")
                    else:
                        ptrs.append(f"kLoop{X}Iters{s}")
                        t[ptrs[-1]] = Table(ptrs[-1], "int", p, f"iterations of set {s}")
                t[f"kLoop{X}Iters"] = Table(f"kLoop{X}Iters", "const int*", ptrs)
        rname = f"kLoop{X}Rows"
        if with_out and rname not in t:
            ptrs = []
            for s, p in enumerate(parts):
                if not p:
                    ptrs.append("nullptr")
                elif s == 0:
                    ptrs.append(f"kLoop{X}Node")
                else:
                    ptrs.append(f"kLoop{X}Lod{s - 1}Rows")
                    t[ptrs[-1]] = Table(ptrs[-1], "int",
                                        [sets.rows[s].get(members[m], OutputSets.INPUT)
                                         for m in p], f"rows of lod {s - 1}")
            t[rname] = Table(rname, "const int*", ptrs)
        return lists

    def flat_rows(self) -> None:
        """kFlatRow[set][u]: each straight-line node's row in each output set (-1: computed
        for other nodes only, -2: not computed)."""
        if "kFlatRow" in self.t:
            return
        sets = self.sets
        flat = [u.root for u in self.prog.units if isinstance(u, FlatUnit)]
        rows = [[sets.rows[s].get(r, OutputSets.INPUT if r in sets.needed[s] else
                                  OutputSets.SKIP) for r in flat] for s in range(sets.count)]
        self.t["kFlatRow"] = Table(
            "kFlatRow", "int", rows, "per output set and straight-line node: its row (-1: "
            "computed for other nodes only, -2: not computed)")


@dataclass
class LoopStores:
    """What one loop stores per iteration (body values and where)."""
    out: list = field(default_factory=list)      # (value, axis): positions
    jac: list = field(default_factory=list)      # (value, dense offset, CSR offset)
    entries: list = field(default_factory=list)  # (axis, param) of the Jacobian stores
    scratch: list = field(default_factory=list)  # (value, k): entry k of the node, at `out`
    prepared: list = field(default_factory=list)  # (value, slot): Prepare's, at `pb`
    with_out: bool = False                       # the iterations are output nodes
    input_only: bool = False                     # ...but in some set only read by others
    pointers: list = field(default_factory=list)  # `pos`, `jac`: the iteration's output

    def values(self) -> list:
        return ([v for v, _ in self.out] + [v for v, _ in self.scratch] +
                [v for v, _ in self.prepared] + [v for v, _, _ in self.jac])


@dataclass
class BodyCode:
    """A loop body's schedule: the operations in order, the leaves as expressions."""
    order: list
    leaf: dict          # body value -> kir expression (constants, tables, loads, invariants)
    invariants: list    # flat values the body reads (computed before the loop)
    inv_values: list    # the body's values that refer to them
    reads: dict         # `in0`/`ps0` -> (array, slot): input nodes read through pointers
    boundary: list      # static values read from Prepared (EvaluatePrepared)
    tables: bool        # reads its row of per-iteration constants `k`


class StraightLineCode:
    """A kernel's straight-line nodes: each a Block computing one node (with lods,
    guarded by its row in kFlatRow[set]); the values it shares with other units first."""

    def __init__(self, builder: "KernelBuilder"):
        self.b = builder
        self.owner: dict = {}          # multi: flat value -> flat unit using it only, or "*"

    def emit(self, ui: int, u: FlatUnit, fi: int) -> None:
        """A straight-line node. With lods, its row comes from kFlatRow[set] and the block
        is skipped in the sets that do not need it; the values it shares with other units
        are computed before that test."""
        b = self.b
        prog, sets, spec, flat = b.prog, b.sets, b.spec, b.flat
        root, val = u.root, u.val
        need = [s for s in range(sets.count) if root in sets.needed[s]]
        output = spec.mode != "prepare" and root in b.out_map
        # In some set computed only for the nodes that read it: its outputs are conditional.
        input_only = output and any(root not in sets.rows[s] for s in need)
        guard = self._guard(fi, output, input_only, len(need) < sets.count)
        out_stores, jac_stores, entries = self._output_stores(root, val) if output else \
            ([], [], [])
        stores = []          # (value, target): scratch
        if root in prog.materialized:
            off = prog.scratch_off[root]
            arr = PREP if spec.mode == "prepare" else SCRATCH
            lay = prog.layouts[root]
            stores += [(v, at(arr, off + k)) for k, v in enumerate(node_values(val))
                       if b.mode.stores_entry(k, lay.stages[k])]
        free = []            # prepare: shared static values, stored for every set
        if spec.mode == "prepare":
            free = [(v, at(PREP, add(Sym("kPrepFlat"), b.staging.flat_slot[v])))
                    for v in b.staging.flat_first.get(ui, [])]
        else:
            # Computed here, or by its readers when nothing is stored for it.
            b.roots.add(root)
            for s in need:
                b.roots_by_set[s].add(root)
        if not stores and not out_stores and not free:
            return
        roots = [v for v, _ in out_stores + stores] + [v for v, _, _ in jac_stores]
        every = range(sets.count)
        pre = b._defs([v for v, _ in free], ui, every)
        pre += [Store(t, flat.expr(v)) for v, t in free]
        if guard is not None:
            pre += b._defs(self._shared_from(roots), ui, every)
        body = b._defs(b._order(roots), ui, need)
        body += [Store(t, flat.expr(v)) for v, t in stores]
        out = [Store(t, flat.expr(v)) for v, t in out_stores]
        if output and spec.jac:
            out += self._jacobian(root, [(flat.expr(v), d, c) for v, d, c in jac_stores],
                                  entries)
        if input_only and b.multi:
            out = [If(Cmp(">=", N, Int(0)), tuple(out))]
        body += out
        if guard is not None and body:
            stmts = pre + [If(guard.test, tuple(body), init=guard.init)]
        else:
            stmts = pre + body
        b.blocks.append(Block(tuple(b._comments([root])), tuple(stmts)))

    def _guard(self, fi: int, output: bool, input_only: bool, skipped: bool):
        """With lods, the test around straight-line node `fi` (None without): its row
        `n` of kFlatRow[set] when it is an output, or whether the set computes it."""
        b = self.b
        if not b.multi or not (output or skipped):
            return None
        b.loop_tables.flat_rows()
        row = at("kFlatRow", SET, fi)
        if output:
            test = Cmp("!=", N, Int(OutputSets.SKIP)) if input_only else Cmp(">=", N, Int(0))
            return If(test, (), init=Def("const int", "n", row))
        return If(Cmp("!=", row, Int(OutputSets.SKIP)), ())

    def _output_stores(self, root: int, val: list) -> tuple:
        """The node's positions [(value, target)] and Jacobian entries [(value, dense
        offset, CSR offset)] with their (axis, param): at its row `n` (with lods, the
        offsets from its first entry `jac`), else at its constant row."""
        b = self.b
        P = b.params
        n = None if b.multi else b.out_map[root]
        out = [(val[a].v, at(POSITIONS, add(mul(3, N), a) if b.multi else 3 * n + a))
               for a in range(3)]
        jac, entries = [], []
        if b.spec.jac:
            entries = [(a, p) for a in range(3) for p in val[a].d]
            values = [d for a in range(3) for d in val[a].d.values()]
            for k, (a, p) in enumerate(entries):
                if b.multi:
                    jac.append((values[k], a * P + p, k))
                else:
                    jac.append((values[k], (3 * n + a) * P + p,
                                b.row_start[3 * n] + k if b.spec.sparse else None))
        return out, jac, entries

    def _jacobian(self, root: int, stores: list, entries: list) -> list:
        """The Jacobian stores of the node: through `jac` with lods, else at its row."""
        b = self.b
        P = b.params
        if b.multi:
            return ([b._jac_pointer()] if P else []) + jacobian_stores(
                stores, Sym("jac"), 0, P, entries, b.spec.sparse, b.stream)
        first = 3 * b.out_map[root] * P
        return jacobian_stores(stores, JACOBIAN, first, P, entries, b.spec.sparse, b.stream)

    def _shared_from(self, roots: list) -> list:
        """The values other units share that `roots` need (through values of their own):
        computed before the test that skips the node."""
        b = self.b
        g, out, seen = b.g, [], set()
        stack = list(roots)
        while stack:
            v = stack.pop()
            if v in seen or v in b.flat.value or g.ops[v] == "const":
                continue
            seen.add(v)
            if self.owner.get(v) == "*":
                out.append(v)
            elif not b.flat.leaf(v):
                stack.extend(g.args[v])
        return sorted(out)

    def owners(self) -> None:
        """Which flat values only one straight-line node uses (computed where it is, and
        only for the sets that need it) and which are shared ("*": computed for every
        set): loop invariants and Prepare's shared static values are shared."""
        b = self.b
        g, prog = b.g, b.prog
        owner = self.owner
        leaf = b.flat.leaf

        def share(v):
            stack = [v]
            while stack:
                x = stack.pop()
                if owner.get(x) == "*" or g.ops[x] == "const":
                    continue
                owner[x] = "*"
                if not leaf(x):
                    stack.extend(g.args[x])

        def claim(roots, who):
            stack = list(roots)
            while stack:
                x = stack.pop()
                if g.ops[x] == "const":
                    continue
                o = owner.get(x)
                if o is None:
                    owner[x] = who
                    if not leaf(x):
                        stack.extend(g.args[x])
                elif o != who and o != "*":
                    share(x)

        for ui, u in enumerate(prog.units):
            if isinstance(u, LoopUnit):
                bg = u.body.g
                for v, op in enumerate(bg.ops):
                    if op == "inv":
                        share(bg.args[v][0])
            if b.spec.mode == "prepare":
                for v in b.staging.flat_first.get(ui, []):
                    share(v)
        for ui, u in enumerate(prog.units):
            if isinstance(u, FlatUnit):
                claim(node_values(u.val), ui)


class LoopCode:
    """A kernel's loops: each a Block with the values its iterations share, then a For
    over the members its output sets need, reading per-iteration tables."""

    def __init__(self, builder: "KernelBuilder"):
        self.b = builder

    def emit(self, ui: int, u: LoopUnit) -> None:
        b = self.b
        members = u.body.members
        shared = b.staging.flat_first.get(ui, [])
        if b.spec.mode == "prepare" and shared:
            # Shared static values that the loop of EvaluatePrepared reads.
            stores = [(v, at(PREP, add(Sym("kPrepFlat"), b.staging.flat_slot[v])))
                      for v in shared]
            stmts = b._defs([v for v, _ in stores], ui, range(b.sets.count))
            stmts += [Store(t, b.flat.expr(v)) for v, t in stores]
            b.blocks.append(Block(("Shared static values that EvaluatePrepared reads.",),
                                     tuple(stmts)))
        parts = [[m for m, r in enumerate(members) if r in needed]
                 for needed in b.sets.needed]
        if not any(parts):
            return
        b.loop_tables.base(u)
        self._loop(ui, u, parts)

    def _stores(self, u: LoopUnit, parts: list) -> LoopStores:
        """What each iteration of the loop stores in this kernel."""
        b = self.b
        body, prog, X = u.body, b.prog, u.id
        res, members = body.result, body.members
        st = LoopStores()
        st.with_out = b.spec.mode != "prepare" and members[0] in b.out_map
        # In some set an iteration computes its node for other nodes only: the output
        # stores are conditional.
        st.input_only = st.with_out and any(members[m] not in b.sets.rows[s]
                                            for s, p in enumerate(parts) for m in p)
        if st.with_out:
            st.out = [(res[a].v, a) for a in range(3)]
            if b.spec.jac:
                # `jac` is the node's first entry; the entries are at constant offsets.
                st.entries = [(a, p) for a in range(3) for p in res[a].d]
                values = [d for a in range(3) for d in res[a].d.values()]
                st.jac = [(values[k], a * b.params + p, k)
                          for k, (a, p) in enumerate(st.entries)]
        if members[0] in prog.materialized:
            lay = body.layout
            st.scratch = [(v, k) for k, v in enumerate(node_values(res))
                         if b.mode.stores_entry(k, lay.stages[k])]
        if b.spec.mode == "prepare":
            slots = b.staging.loop_slots.get(X, {})
            st.prepared = list(slots.items())
        return st

    def _schedule(self, u: LoopUnit, roots: list) -> BodyCode:
        """The body's schedule: depth-first from the stores, leaves as expressions."""
        b = self.b
        bg, X = u.body.g, u.id
        leaf: dict = {}
        order: list = []
        invs: set = set()
        inv_values: list = []
        reads: dict = {}
        boundary: list = []
        seen: set = set()
        cost: dict = {}
        tables = False
        for r in roots:
            stack = [(r, False)]
            while stack:
                v, expanded = stack.pop()
                if v in seen:
                    continue
                op = bg.ops[v]
                if expanded:
                    seen.add(v)
                    order.append(v)
                    continue
                if op == "const":
                    leaf[v] = Num(bg.args[v][0])
                elif op == "tab":
                    leaf[v] = at("k", bg.args[v][0])
                    tables = True
                elif op == "inv":
                    invs.add(bg.args[v][0])
                    inv_values.append(v)
                elif op == "load":
                    _, slot, kk = bg.args[v][0]
                    arr = b.mode.stored_array(bg.stage[v])
                    ptr = ("in" if arr is SCRATCH else "ps") + str(slot)
                    reads[ptr] = (arr, slot)
                    leaf[v] = at(ptr, kk)
                elif b.mode.boundary(bg, v) and \
                        self._static_cost(bg, v, cost) > RECOMPUTE_MAX:
                    leaf[v] = at("pb", b.staging.loop(X, v))
                    boundary.append(v)
                else:
                    stack.append((v, True))
                    for a in reversed(bg.args[v]):
                        if a not in seen:
                            stack.append((a, False))
                    continue
                seen.add(v)
        return BodyCode(order, leaf, sorted(invs), inv_values, reads, boundary, tables)

    def _loop(self, ui: int, u: LoopUnit, parts: list) -> None:
        """One loop over the members of `u` that each output set needs (`parts[set]`)."""
        b = self.b
        body, X = u.body, u.id
        bg, members, spec = body.g, body.members, b.spec
        st = self._stores(u, parts)
        if not st.scratch and not st.prepared and not st.out:
            return
        code = self._schedule(u, b._order(st.values()))
        # Invariants: flat values defined before the loop.
        pre = b._defs(code.invariants, ui, range(b.sets.count))
        if pre:
            b.blocks.append(Block(("Shared by every iteration of the loop below.",),
                                     tuple(pre)))
        text = dict(code.leaf)
        for v in code.inv_values:
            text[v] = b.flat.expr(bg.args[v][0])
        order = b.choose(bg, code.order)
        b._measure(bg, order)
        stmts = self._body(u, st, code, order, text)
        for s, p in enumerate(parts):
            b.ops_by_set[s] += len(order) * len(p)
            b.roots_by_set[s].update(members[m] for m in p)
        head, var, count = self._head(u, st, code, parts)
        b.blocks.append(Block(tuple(b._comments(members, len(members))),
                                 (kir.For(var, count, tuple(head + stmts)),)))
        b.roots.update(members[m] for m in parts[0])

    def _body(self, u: LoopUnit, st: LoopStores, code: BodyCode, order: list,
                   text: dict) -> list:
        """The body's definitions, named in the loop's own scope, then its stores."""
        b = self.b
        bg = u.body.g
        scope = b.flat.scope.child()
        stmts = []
        for v in order:
            name = scope.take(bg.hint.get(v, "t"))
            stmts.append(Def("const double", name,
                             kir.Call(bg.ops[v], tuple(text[a] for a in bg.args[v]))))
            text[v] = Sym(name)
        stmts += [Store(at("out", k), text[v]) for v, k in st.scratch]
        stmts += [Store(at("pb", k), text[v]) for v, k in st.prepared]
        if not st.with_out:
            return stmts
        out = [Store(at("pos", a), text[v]) for v, a in st.out]
        pointers = [b._pos_pointer()]
        if b.spec.jac:
            if b.params:
                pointers.append(b._jac_pointer())
            out += jacobian_stores([(text[v], d, c) for v, d, c in st.jac], Sym("jac"), 0,
                                   b.params, st.entries, b.spec.sparse, b.stream)
        st.pointers = pointers
        if st.input_only:
            return stmts + [If(Cmp(">=", N, Int(0)), tuple(pointers + out))]
        return stmts + out

    def _head(self, u: LoopUnit, st: LoopStores, code: BodyCode, parts: list):
        """The loop variable, its count and the definitions at the top of its body: the
        iteration's tables, output row and pointers."""
        b = self.b
        X, members = u.id, u.body.members
        var = "i"
        head = []
        if b.multi:
            count = at(f"kLoop{X}Count", SET)
            if b.loop_tables.sets_of(u, parts, st.with_out):
                var = "j"
                head.append(Def("const int", "i", at(f"kLoop{X}Iters", SET, Sym("j"))))
        else:
            assert len(parts[0]) == len(members)
            count = Int(len(members))
        i = Sym("i")
        if code.tables:
            head.append(Def("const double* const", "k", at(f"kLoop{X}Consts", i)))
        if st.with_out:
            rows = at(f"kLoop{X}Rows", SET, Sym(var)) if b.multi else at(f"kLoop{X}Node", i)
            head.append(Def("const int", "n", rows))
            if not st.input_only:
                head += st.pointers
        for ptr in sorted(code.reads, key=lambda p: (int(p[2:]), p[:2])):
            arr, slot = code.reads[ptr]
            head.append(Def("const double* const", ptr,
                            add(arr, at(f"kLoop{X}Reads", i, slot))))
        if st.scratch:
            arr = PREP if b.spec.mode == "prepare" else SCRATCH
            head.append(Def("double* const", "out", add(arr, at(f"kLoop{X}Scratch", i))))
        stride = mul(Sym(f"kPrepLoop{X}Stride"), i)
        if b.spec.mode == "evaluate" and code.boundary:
            head.append(Def("const double* const", "pb",
                            add(PREP, Sym(f"kPrepLoop{X}"), stride)))
        if st.prepared:
            head.append(Def("double* const", "pb", add(PREP, Sym(f"kPrepLoop{X}"), stride)))
        return head, var, count

    @staticmethod
    def _static_cost(bg, v: int, memo: dict) -> int:
        """Operations of a static per-node value above its leaves (tables, constants,
        shared static values): cheap ones are recomputed rather than stored."""
        stack = [v]
        while stack:
            x = stack[-1]
            if x in memo:
                stack.pop()
                continue
            if bg.ops[x] in ("const", "tab", "inv", "load", "param"):
                memo[x] = 0
                stack.pop()
                continue
            todo = [a for a in bg.args[x] if a not in memo]
            if todo:
                stack.extend(todo)
                continue
            memo[x] = 1 + sum(memo[a] for a in bg.args[x])
            stack.pop()
        return memo[v]


class KernelBuilder:
    """Cuts one kernel (KernelSpec) out of the program: the units in order, each a Block
    of the kernel IR (a straight-line node, or a loop)."""

    def __init__(self, prog: Program, spec: KernelSpec, staging: Staging, tables: dict,
                 struct: str, source: SourceText, sets: Optional[OutputSets] = None):
        self.prog = prog
        self.sets = sets or OutputSets(prog)
        if not spec.lods:
            self.sets = self.sets.every_node()
        self.spec = spec
        self.mode = Mode(spec.mode, spec.jac)
        self.staging = staging
        self.tables = tables
        self.loop_tables = LoopTables(prog, self.sets, tables)
        self.struct = struct
        self.source = source
        self.g = prog.g
        self.flat = FlatCode(self)
        self.blocks: list = []
        self.roots: set = set()
        self.distance = [0, 0, 0]      # operand uses; distance scheduled, in creation order
        self.params = prog.model.num_params
        self.out_map = self.sets.rows[0]            # every node: root -> output index
        self.multi = self.sets.multi
        self.ops_by_set = [0] * self.sets.count
        self.roots_by_set = [set() for _ in range(self.sets.count)]
        self.straight = StraightLineCode(self)
        self.loops = LoopCode(self)
        self.stream = spec.jac and spec.mode != "prepare" and streams_jacobian(prog)
        self.row_start = None
        if spec.sparse:
            self.row_start = [0]
            for cols in prog.row_cols:
                self.row_start.append(self.row_start[-1] + len(cols))

    @property
    def ops(self) -> int:
        """Operations for every node (set 0)."""
        return self.ops_by_set[0]

    def choose(self, g, order: list) -> list:
        opts = self.prog.options
        if opts is not None and opts.schedule == "none":
            return sorted(order)        # the order lowering created the values in
        if opts is not None and opts.schedule != "dfs":
            return order
        created = sorted(order)
        return created if _spread(g, created) < _spread(g, order) else order

    def _defs(self, roots: list, ui: int, sets) -> list:
        """Flat definitions, their operations counted for `sets`."""
        before = self.flat.ops
        out = self.flat.defs(roots, ui)
        for s in sets:
            self.ops_by_set[s] += self.flat.ops - before
        return out

    def _order(self, values: list) -> list:
        opts = self.prog.options
        return values[::-1] if opts is not None and opts.schedule == "reverse" else values


    def _jac_pointer(self) -> Def:
        """`jac`: the first Jacobian entry of output row `n` (dense or CSR)."""
        S = self.struct
        dense = add(JACOBIAN, mul(3, Member(S, "kNumParams"), N))
        if self.spec.sparse:
            csr = add(JACOBIAN, at(Member(S, "kJacobianRowStart"), mul(3, N)))
            return Def("double* const", "jac", Cond(SPARSE, csr, dense))
        return Def("double* const", "jac", dense)



    def _comments(self, roots: list, count: int = 0) -> list:
        prog = self.prog
        nodes = prog.model.nodes
        out = []
        seen = set()
        for n in prog.plan.clusters[roots[0]].tree:
            key = (nodes[n].file, nodes[n].line)
            if key not in seen and nodes[n].line:
                seen.add(key)
                out.append(self.source.quote(*key))
        out_pos = prog.plan.out_pos
        names = [nodes[r].name for r in sorted(roots, key=lambda r: (out_pos.get(r, -1), r))]
        if count:
            shown = ", ".join(names[:3]) + (", ..., " + names[-1] if len(names) > 4 else
                                             "".join(", " + x for x in names[3:]))
            out.append(cpp_comment(f"{count} x {strip_indices(names[0])}: {shown}", 75))
        else:
            out.append(cpp_comment(names[0], 75))
        return out






    @staticmethod
    def _pos_pointer() -> Def:
        return Def("double* const", "pos", add(POSITIONS, mul(3, N)))


    def _measure(self, g, order: list) -> None:
        """Definition-to-use distances (in statements) of a schedule and of creation order,
        for the schedule pass's report."""
        at_ = {v: i for i, v in enumerate(order)}
        created = {v: i for i, v in enumerate(sorted(order))}
        for v in order:
            for a in g.args[v]:
                if a in at_:
                    self.distance[0] += 1
                    self.distance[1] += at_[v] - at_[a]
                    self.distance[2] += created[v] - created[a]


    # -- driver ------------------------------------------------------------------------
    def build(self) -> Kernel:
        prog = self.prog
        if self.multi:
            self.straight.owners()
        fi = 0
        for ui, u in enumerate(prog.units):
            if isinstance(u, FlatUnit):
                if u.root in self.sets.needed[0]:
                    self.straight.emit(ui, u, fi)
                fi += 1
            else:
                self.loops.emit(ui, u)
        return self._finish()

    def _finish(self) -> Kernel:
        spec = self.spec
        body = list(self.blocks)
        used = set()
        for b in body:
            for s in b.walk():
                used.update(s.symbols())
        pre = []
        if "scratch" in used:
            heap = self.prog.scratch_size > STACK_DOUBLES
            pre.append(kir.Buffer("scratch", Sym("kScratchSize"), heap))
        streams = self.stream and "jacobian" in used
        post = [kir.Fence("the streamed stores are complete")] if streams else []
        if spec.mode == "prepare":
            args = [("const double*", "q"), ("double*", "prep")]
        elif spec.mode == "evaluate":
            args = [("const double*", "prep"), ("const double*", "q"), ("double*", "positions")]
        else:
            args = [("const double*", "q"), ("double*", "positions")]
        if spec.jac and spec.mode != "prepare":
            args.append(("double*", "jacobian"))
            if spec.sparse:
                args.append(("bool", "sparse"))
        if self.multi:
            args.append(("int", "set"))
        fn = kir.Function(spec.name, spec.comment, tuple(args), tuple(pre + body + post))
        self._measure(self.g, self.flat.order)
        k = Kernel(spec, fn, self.ops_by_set[0], self.roots, ops_by_set=self.ops_by_set,
                   roots_by_set=self.roots_by_set, streams=streams)
        k.distance = tuple(self.distance)
        return k
