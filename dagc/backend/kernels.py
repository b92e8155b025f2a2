"""Cutting kernels out of the program: culling, staging and scheduling.

A kernel is one generated C++ function, with or without the Jacobian, in one *mode*:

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
"""

from __future__ import annotations

import os
import re
from dataclasses import dataclass, field
from typing import Optional

from .lower import AXES, node_values
from .names import Scope, cpp_comment, cpp_double, strip_indices
from .program import FlatUnit, LoopUnit, Program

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

_CALL = {"sin": "std::sin", "cos": "std::cos", "tan": "std::tan", "asin": "std::asin",
         "acos": "std::acos", "atan": "std::atan", "exp": "std::exp", "log": "std::log",
         "sqrt": "std::sqrt", "abs": "std::abs", "trunc": "std::trunc", "pow": "std::pow",
         "mod": "std::fmod", "min": "std::min", "max": "std::max", "atan2": "std::atan2"}
_INFIX = {"add": "+", "sub": "-", "mul": "*", "div": "/"}


def expression(op: str, a: list) -> str:
    """C++ for one operation on operand texts (names, literals, table reads).

    >>> expression("mul", ["a", "0.5"]), expression("atan2", ["y", "x"])
    ('a * 0.5', 'std::atan2(y, x)')
    >>> expression("selle", ["a", "b", "x", "0.0"])
    'a <= b ? x : 0.0'
    """
    if op in _INFIX:
        return f"{a[0]} {_INFIX[op]} {a[1]}"
    if op == "neg":
        return f"-({a[0]})" if a[0].startswith("-") else f"-{a[0]}"
    if op in _CALL:
        return f"{_CALL[op]}({', '.join(a)})"
    if op == "sign":
        return f"{a[0]} > 0.0 ? 1.0 : ({a[0]} < 0.0 ? -1.0 : 0.0)"
    if op == "selle":
        return f"{a[0]} <= {a[1]} ? {a[2]} : {a[3]}"
    if op == "selge":
        return f"{a[0]} >= {a[1]} ? {a[2]} : {a[3]}"
    raise ValueError(f"no C++ for {op!r}")  # pragma: no cover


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


def _zero_lines(arr: str, first: int, runs: list) -> list:
    """Writes the structural zeros of a node's dense Jacobian block (at `arr + first`)."""
    return [f"std::memset({arr}{f' + {first + o}' if first + o else ''}, 0, "
            f"{f'{n} * ' if n > 1 else ''}sizeof(double));" for o, n in runs]


def _stream_lines(arr: str, first: int, values: list) -> list:
    """Non-temporal stores of `values` (C++ texts) to `arr + first` onwards, in pairs."""
    def at(o):
        return f"{arr} + {first + o}" if first + o else arr
    out = [f"StreamPair({at(o)}, {values[o]}, {values[o + 1]});"
           for o in range(0, len(values) - 1, 2)]
    if len(values) % 2:
        out.append(f"StreamOne({at(len(values) - 1)}, {values[-1]});")
    return out


def _indented(lines: list) -> list:
    """Statements one level deeper (every line of a statement laid out on several)."""
    return ["\n".join("  " + x for x in line.split("\n")) for line in lines]


def _spread(g, order: list) -> int:
    """Sum over operand uses of the statements between definition and use."""
    at = {v: i for i, v in enumerate(order)}
    total = 0
    for v in order:
        i = at[v]
        for a in g.args[v]:
            j = at.get(a)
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
class Item:
    comments: list
    lines: list
    loop: bool = False
    count: str = "0"         # loop: its iteration count (C++)
    var: str = "i"
    head: list = field(default_factory=list)
    pre: list = field(default_factory=list)     # straight-line: lines before the guard
    guard: str = ""          # straight-line: `if (...) {` around `lines` (skipped nodes)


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
    args: str
    preamble: list
    items: list
    ops: int                                    # operations for every node (set 0)
    roots: set = field(default_factory=set)     # roots computed for every node (set 0)
    distance: tuple = (0, 0, 0)                 # see KernelBuilder._measure
    ops_by_set: list = field(default_factory=list)     # operations per output set
    roots_by_set: list = field(default_factory=list)   # roots computed per output set
    epilogue: list = field(default_factory=list)       # after the items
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
    """Quotes `.dag` lines in comments (`file:line  text`), text only when readable."""

    def __init__(self, model):
        self.model = model
        self.main = os.path.basename(model.source) if model.source else model.name + ".dag"
        self.base = os.path.dirname(model.inputs[0]) if model.inputs else ""
        self.cache: dict = {}

    def lines(self, file: str) -> list:
        if file not in self.cache:
            path = os.path.join(self.base, file or self.main)
            try:
                with open(path, encoding="utf-8", errors="replace") as f:
                    self.cache[file] = f.read().split("\n")
            except OSError:
                self.cache[file] = []
        return self.cache[file]

    def quote(self, file: str, line: int) -> str:
        name = file or self.main
        text = ""
        src = self.lines(file)
        if 0 < line <= len(src):
            text = " ".join(src[line - 1].split())
        head = f"{name}:{line}"
        return cpp_comment(f"{head}  {text}" if text else head, 75)


class KernelBuilder:
    def __init__(self, prog: Program, spec: KernelSpec, staging: Staging, tables: dict,
                 struct: str, source: SourceText, sets: Optional[OutputSets] = None):
        self.prog = prog
        self.sets = sets or OutputSets(prog)
        if not spec.lods:
            self.sets = self.sets.every_node()
        self.spec = spec
        self.staging = staging
        self.tables = tables
        self.struct = struct
        self.source = source
        self.g = prog.g
        self.mode = spec.mode
        self.scope = KernelScope(RESERVED)
        self.fname: dict = {}            # flat value -> C++ text
        self.items: list = []
        self.ops = 0
        self.uses_scratch = False
        self.uses_jacobian = False
        self.uses_q = False
        self.uses_prep = False
        self.roots: set = set()
        self.flat_order: list = []
        self.distance = [0, 0, 0]      # operand uses; distance scheduled, in creation order
        self.params = prog.model.num_params
        self.out_map = self.sets.rows[0]            # every node: root -> output index
        self.multi = self.sets.multi
        self.ops_by_set = [0] * self.sets.count
        self.roots_by_set = [set() for _ in range(self.sets.count)]
        self.owner: dict = {}          # multi: flat value -> flat unit using it only, or "*"
        self.stream = spec.jac and self.mode != "prepare" and streams_jacobian(prog)
        self.row_start = None
        if spec.sparse:
            self.row_start = [0]
            for cols in prog.row_cols:
                self.row_start.append(self.row_start[-1] + len(cols))

    # -- the flat graph -----------------------------------------------------------
    def _boundary(self, v: int) -> bool:
        return (self.mode == "evaluate" and self.g.stage[v] == 1
                and self.g.ops[v] not in ("const", "load"))

    def fexpr(self, v: int) -> str:
        g = self.g
        if g.ops[v] == "const":
            return cpp_double(g.args[v][0])
        return self.fname[v]

    def flat_defs(self, roots: list, ui: int) -> list:
        """Definitions of the flat values `roots` need, each before its first use."""
        g = self.g
        done = self.fname
        # 1. What is needed, depth-first from the roots (leaves: parameters, loads and,
        #    in EvaluatePrepared, the static values read from Prepared).
        order = []
        leaf = {}
        seen = set()
        for r in roots:
            stack = [(r, False)]
            while stack:
                v, expanded = stack.pop()
                if v in done or v in seen:
                    continue
                op = g.ops[v]
                if op == "const":
                    continue
                if expanded:
                    seen.add(v)
                    order.append(v)
                    continue
                if self._boundary(v) or op in ("param", "load"):
                    seen.add(v)
                    order.append(v)
                    leaf[v] = True
                    continue
                stack.append((v, True))
                for a in reversed(g.args[v]):
                    if a not in done and a not in seen:
                        stack.append((a, False))
        # 2. The schedule: depth-first or creation order, whichever keeps values closer
        #    to their uses.
        order = self._choose(g, order)
        # 3. The definitions.
        lines = []
        for v in order:
            op = g.ops[v]
            if v not in leaf:
                self.flat_order.append(v)
                name = self.scope.take(g.hint.get(v, "t"))
                lines.append(f"const double {name} = "
                             f"{expression(op, [self.fexpr(a) for a in g.args[v]])};")
                self.ops += 1
            elif self._boundary(v):
                slot = self.staging.flat(v, ui)
                name = self.scope.take(g.hint.get(v, self._param_hint(v)))
                lines.append(f"const double {name} = prep[kPrepFlat + {slot}];")
                self.uses_prep = True
            elif op == "param":
                # q_rot_0 = q[4]: named apart from the temporaries t0, t1, ...
                name = self.scope.take("q_" + self._param_hint(v))
                lines.append(f"const double {name} = q[{g.args[v][0]}];")
                self.uses_q = True
            else:
                _, root, k = g.args[v][0]
                name = self.scope.take(g.hint.get(v, "t"))
                lines.append(f"const double {name} = {self._scratch_array(g.stage[v])}"
                             f"[{self.prog.scratch_off[root] + k}];")
            done[v] = name
        return lines

    def _choose(self, g, order: list) -> list:
        opts = self.prog.options
        if opts is not None and opts.schedule == "none":
            return sorted(order)        # the order lowering created the values in
        if opts is not None and opts.schedule != "dfs":
            return order
        created = sorted(order)
        return created if _spread(g, created) < _spread(g, order) else order

    def _param_hint(self, v: int) -> str:
        g = self.g
        if g.ops[v] == "param":
            return self.prog.flat.param_names[g.args[v][0]]
        return "t"

    def _scratch_array(self, stage: int) -> str:
        """Where a stored entry is read from (the Prepared copy holds the static ones)."""
        if self.mode == "all" or (self.mode == "evaluate" and stage == 2):
            self.uses_scratch = True
            return "scratch"
        self.uses_prep = True
        return "prep"

    def _prepared_flat(self, ui: int) -> list:
        """Prepare: the shared static values first read in unit `ui`."""
        return self.staging.flat_first.get(ui, [])

    def _scratch_stores(self, lay, values, target) -> list:
        out = []
        for k, v in enumerate(values):
            if k >= 3 and not self.spec.jac:
                break
            st = lay.stages[k]
            if self.mode == "all" or (self.mode == "evaluate" and st == 2):
                self.uses_scratch = self.uses_scratch or self.mode != "prepare"
                out.append((v, target(k)))
            elif self.mode == "prepare" and st <= 1:
                out.append((v, target(k)))
        return out

    def flat_unit(self, ui: int, u: FlatUnit, fi: int) -> None:
        """A straight-line node. With lods, its row comes from kFlatRow[set] and the block
        is skipped in the sets that do not need it; the values it shares with other units
        are computed before that test."""
        prog, sets, spec = self.prog, self.sets, self.spec
        root, val = u.root, u.val
        lay = prog.layouts[root]
        P = self.params
        need = [s for s in range(sets.count) if root in sets.needed[s]]
        output = self.mode != "prepare" and root in self.out_map
        # In some set computed only for the nodes that read it: its outputs are conditional.
        input_only = output and any(root not in sets.rows[s] for s in need)
        guard = ""
        if self.multi and (output or len(need) < sets.count):
            self._flat_rows()
        if self.multi and output:
            n = "n"
            guard = (f"if (const int n = kFlatRow[set][{fi}]; "
                     f"{'n != -2' if input_only else 'n >= 0'}) {{")
        elif self.multi and len(need) < sets.count:
            guard = f"if (kFlatRow[set][{fi}] != -2) {{"
        elif output:
            n = self.out_map[root]
        out_stores = []      # (value, target): positions
        jac_stores = []      # (value, dense offset, CSR offset)
        entries = []
        if output:
            for a in range(3):
                target = f"positions[3 * n + {a}]" if self.multi else f"positions[{3 * n + a}]"
                out_stores.append((val[a].v, target))
            if spec.jac:
                entries = [(a, p) for a in range(3) for p in val[a].d]
                values = [d for a in range(3) for d in val[a].d.values()]
                for k, (a, p) in enumerate(entries):
                    if self.multi:      # from the node's first entry `jac`
                        jac_stores.append((values[k], a * P + p, k))
                    else:
                        jac_stores.append((values[k], (3 * n + a) * P + p, self.row_start[
                            3 * n] + k if spec.sparse else None))
        stores = []          # (value, target): scratch
        if root in prog.materialized:
            off = prog.scratch_off[root]
            arr = "prep" if self.mode == "prepare" else "scratch"
            self.uses_prep = self.uses_prep or arr == "prep"
            stores += self._scratch_stores(lay, node_values(val),
                                           lambda k: f"{arr}[{off + k}]")
        free = []            # prepare: shared static values, stored for every set
        if self.mode == "prepare":
            for v in self._prepared_flat(ui):
                free.append((v, f"prep[kPrepFlat + {self.staging.flat_slot[v]}]"))
                self.uses_prep = True
        if self.mode != "prepare":
            # Computed here, or by its readers when nothing is stored for it.
            self.roots.add(root)
            for s in need:
                self.roots_by_set[s].add(root)
        if not stores and not out_stores and not free:
            return
        roots = [v for v, _ in out_stores + stores] + [v for v, _, _ in jac_stores]
        before = self.ops
        pre = self.flat_defs([v for v, _ in free], ui)
        pre += [f"{t} = {self.fexpr(v)};" for v, t in free]
        if guard:
            pre += self.flat_defs(self._shared_from(roots), ui)
        self._count(self.ops - before, range(sets.count))
        before = self.ops
        lines = self.flat_defs(self._order(roots), ui)
        self._count(self.ops - before, need)
        lines += [f"{t} = {self.fexpr(v)};" for v, t in stores]
        out = [f"{t} = {self.fexpr(v)};" for v, t in out_stores]
        if output and spec.jac:
            jst = [(self.fexpr(v), d, c) for v, d, c in jac_stores]
            if self.multi:
                if P:
                    out.append(self._jac_pointer())
                out += self._jac_lines("jac", 0, jst, entries)
            else:
                out += self._jac_lines("jacobian", 3 * n * P, jst, entries)
        if input_only and self.multi:
            out = ["if (n >= 0) {"] + _indented(out) + ["}"]
        lines += out
        if guard and not lines:
            guard = ""
        if not guard:
            pre, lines = [], pre + lines
        self.items.append(Item(self._comments([root]), lines, pre=pre, guard=guard))

    def _count(self, ops: int, which) -> None:
        for s in which:
            self.ops_by_set[s] += ops

    def _jac_pointer(self) -> str:
        """`jac`: the first Jacobian entry of output row `n` (dense or CSR)."""
        S = self.struct
        dense = f"jacobian + 3 * {S}::kNumParams * n"
        if self.spec.sparse:
            head = "double* const jac = sparse ? "
            return (f"{head}jacobian + {S}::kJacobianRowStart[3 * n]\n"
                    f"{' ' * (len(head) - 2)}: {dense};")
        return f"double* const jac = {dense};"

    def _shared_from(self, roots: list) -> list:
        """The values other units share that `roots` need (through values of their own):
        computed before the test that skips the node."""
        g, out, seen = self.g, [], set()
        stack = list(roots)
        while stack:
            v = stack.pop()
            if v in seen or v in self.fname or g.ops[v] == "const":
                continue
            seen.add(v)
            if self.owner.get(v) == "*":
                out.append(v)
            elif not self._leaf(v):
                stack.extend(g.args[v])
        return sorted(out)

    def _leaf(self, v: int) -> bool:
        return self._boundary(v) or self.g.ops[v] in ("param", "load")

    def _owners(self) -> None:
        """Which flat values only one straight-line node uses (computed where it is, and
        only for the sets that need it) and which are shared ("*": computed for every
        set): loop invariants and Prepare's shared static values are shared."""
        g, prog = self.g, self.prog
        owner = self.owner

        def share(v):
            stack = [v]
            while stack:
                x = stack.pop()
                if owner.get(x) == "*" or g.ops[x] == "const":
                    continue
                owner[x] = "*"
                if not self._leaf(x):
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
                    if not self._leaf(x):
                        stack.extend(g.args[x])
                elif o != who and o != "*":
                    share(x)

        for ui, u in enumerate(prog.units):
            if isinstance(u, LoopUnit):
                bg = u.body.g
                for v, op in enumerate(bg.ops):
                    if op == "inv":
                        share(bg.args[v][0])
            if self.mode == "prepare":
                for v in self.staging.flat_first.get(ui, []):
                    share(v)
        for ui, u in enumerate(prog.units):
            if isinstance(u, FlatUnit):
                claim(node_values(u.val), ui)

    def _jac_lines(self, arr: str, first: int, stores: list, entries: list) -> list:
        """The Jacobian stores of one node, [(value text, dense index, CSR index)] into
        `arr`: dense, also the structural zeros of its rows (from `arr + first`); with the
        layout chosen at run time, CSR or dense."""
        P3 = 3 * self.params
        if self.stream and P3:
            # the node's entries in pairs, streamed (dense: its 3 rows with their zeros)
            row = ["0.0"] * P3
            for x, d, _ in stores:
                row[d - first] = x
            dense = _stream_lines(arr, first, row)
            base = min((c for _, _, c in stores), default=0)
            csr = _stream_lines(arr, base, [x for x, _, _ in sorted(stores, key=lambda s: s[2])])
        else:
            dense = [f"{arr}[{d}] = {x};" for x, d, _ in stores]
            dense += _zero_lines(arr, first, zero_runs(entries, self.params))
            csr = [f"{arr}[{c}] = {x};" for x, _, c in stores]
        self.uses_jacobian = self.uses_jacobian or bool(dense)
        if not self.spec.sparse or not dense:
            return dense
        return (["if (sparse) {"] + _indented(csr) +
                ["} else {"] + _indented(dense) + ["}"])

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

    # -- loops -------------------------------------------------------------------
    def loop_unit(self, ui: int, u: LoopUnit) -> None:
        body = u.body
        members = body.members
        if self.mode == "prepare" and self._prepared_flat(ui):
            # Shared static values that the loop of EvaluatePrepared reads.
            stores = [(v, f"prep[kPrepFlat + {self.staging.flat_slot[v]}]")
                      for v in self._prepared_flat(ui)]
            self.uses_prep = True
            before = self.ops
            lines = self.flat_defs([v for v, _ in stores], ui)
            self._count(self.ops - before, range(self.sets.count))
            lines += [f"{t} = {self.fexpr(v)};" for v, t in stores]
            self.items.append(Item(["Shared static values that EvaluatePrepared reads."], lines))
        parts = [[m for m, r in enumerate(members) if r in needed]
                 for needed in self.sets.needed]
        if not any(parts):
            return
        self._base_tables(u)
        self._loop(ui, u, parts)

    def _set_tables(self, u: LoopUnit, parts: list, with_out: bool) -> bool:
        """With lods: how many iterations each output set runs (kLoop3Count: a prefix of
        the members, which program.py orders so) or, when a set's are not a prefix, which
        (kLoop3Iters; True returned); for a loop of normal nodes, their output rows
        (kLoop3Rows; -1: computed for other nodes only)."""
        X, members, sets, t = u.id, u.body.members, self.sets, self.tables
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

    def _base_tables(self, u: LoopUnit) -> None:
        body, prog, X = u.body, self.prog, u.id
        bg = body.g
        t = self.tables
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

    def _loop(self, ui: int, u: LoopUnit, parts: list) -> None:
        """One loop over the members of `u` that each output set needs (`parts[set]`)."""
        body, prog, X = u.body, self.prog, u.id
        sets = self.sets
        bg = body.g
        mode = self.mode
        spec = self.spec
        res = body.result
        lay = body.layout
        members = body.members
        with_out = mode != "prepare" and members[0] in self.out_map
        # In some set an iteration computes its node for other nodes only: the output
        # stores are conditional.
        input_only = with_out and any(members[m] not in sets.rows[s]
                                      for s, p in enumerate(parts) for m in p)
        out_stores = []      # (body value, target): positions
        stores = []          # (body value, target): scratch, Prepared
        jac_stores = []      # (body value, dense offset, CSR offset)
        if with_out:
            for a in range(3):
                out_stores.append((res[a].v, f"pos[{a}]"))
            if spec.jac:
                # `jac` is the node's first entry; the entries are at constant offsets.
                entries = [(a, p) for a in range(3) for p in res[a].d]
                values = [d for a in range(3) for d in res[a].d.values()]
                for k, (a, p) in enumerate(entries):
                    jac_stores.append((values[k], a * self.params + p, k))
        materialized = body.members[0] in prog.materialized
        if materialized:
            stores += self._scratch_stores(lay, node_values(res), lambda k: f"out[{k}]")
        if mode == "prepare":
            slots = self.staging.loop_slots.get(X, {})
            stores += [(v, f"pb[{s}]") for v, s in slots.items()]
        if not stores and not out_stores:
            return

        # 1. The body's schedule: depth-first from the stores, leaves as text.
        text: dict = {}          # leaf or boundary value -> C++ text
        order: list = []         # operations to define, in order
        invs: set = set()
        ext_used: dict = {}
        boundary: list = []
        seen: set = set()
        cost: dict = {}
        uses_tab = False
        for r in self._order([v for v, _ in out_stores + stores] +
                             [v for v, _, _ in jac_stores]):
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
                    text[v] = cpp_double(bg.args[v][0])
                elif op == "tab":
                    text[v] = f"k[{bg.args[v][0]}]"
                    uses_tab = True
                elif op == "inv":
                    invs.add(bg.args[v][0])
                elif op == "load":
                    _, slot, kk = bg.args[v][0]
                    arr = self._scratch_array(bg.stage[v])
                    ptr = ("in" if arr == "scratch" else "ps") + str(slot)
                    ext_used[ptr] = (arr, slot)
                    text[v] = f"{ptr}[{kk}]"
                elif mode == "evaluate" and bg.stage[v] == 1 and \
                        self._static_cost(bg, v, cost) > RECOMPUTE_MAX:
                    text[v] = f"pb[{self.staging.loop(X, v)}]"
                    boundary.append(v)
                else:
                    stack.append((v, True))
                    for a in reversed(bg.args[v]):
                        if a not in seen:
                            stack.append((a, False))
                    continue
                seen.add(v)
        # 2. Invariants: flat values defined before the loop.
        before = self.ops
        pre = self.flat_defs(sorted(invs), ui)
        self._count(self.ops - before, range(sets.count))
        if pre:
            self.items.append(Item(["Shared by every iteration of the loop below."], pre))
        for v in seen:
            if bg.ops[v] == "inv":
                text[v] = self.fexpr(bg.args[v][0])
        order = self._choose(bg, order)
        self._measure(bg, order)
        # 3. The body, named in the loop's own scope.
        scope = self.scope.child()
        lines = []
        for v in order:
            nm = scope.take(bg.hint.get(v, "t"))
            lines.append(f"const double {nm} = "
                         f"{expression(bg.ops[v], [text[a] for a in bg.args[v]])};")
            text[v] = nm
        self.ops += len(order) * len(parts[0])
        for s, p in enumerate(parts):
            self.ops_by_set[s] += len(order) * len(p)
            self.roots_by_set[s].update(members[m] for m in p)
        # The stores, after the values. The Jacobian's: dense, the node's 3 rows with their
        # structural zeros; with the layout chosen at run time, CSR or dense.
        lines += [f"{t} = {text[v]};" for v, t in stores]
        pointers = []        # of the output row `n`
        out = []
        if with_out:
            pointers.append("double* const pos = positions + 3 * n;")
            out += [f"{t} = {text[v]};" for v, t in out_stores]
            if spec.jac:
                if self.params:
                    pointers.append(self._jac_pointer())
                out += self._jac_lines("jac", 0, [(text[v], d, c) for v, d, c in jac_stores],
                                       entries)
        if input_only:
            lines += ["if (n >= 0) {"] + _indented(pointers + out) + ["}"]
        else:
            lines += out

        var = "i"
        head = []
        if self.multi:
            count = f"kLoop{X}Count[set]"
            if self._set_tables(u, parts, with_out):
                var = "j"
                head.append(f"const int i = kLoop{X}Iters[set][j];")
        else:
            assert len(parts[0]) == len(members)
            count = str(len(members))
        if uses_tab:
            head.append(f"const double* const k = kLoop{X}Consts[i];")
        if with_out:
            rows = f"kLoop{X}Rows[set][{var}]" if self.multi else f"kLoop{X}Node[i]"
            head.append(f"const int n = {rows};")
            if not input_only:
                head += pointers
        for ptr in sorted(ext_used, key=lambda p: (int(p[2:]), p[:2])):
            arr, slot = ext_used[ptr]
            head.append(f"const double* const {ptr} = {arr} + kLoop{X}Reads[i][{slot}];")
        if materialized and any(t.startswith("out[") for _, t in stores):
            arr = "prep" if mode == "prepare" else "scratch"
            self.uses_prep = self.uses_prep or arr == "prep"
            head.append(f"double* const out = {arr} + kLoop{X}Scratch[i];")
        if mode == "evaluate" and boundary:
            self.uses_prep = True
            head.append(f"const double* const pb = prep + kPrepLoop{X} + "
                        f"{self._stride(X)} * i;")
        if mode == "prepare" and any(t.startswith("pb[") for _, t in stores):
            self.uses_prep = True
            head.append(f"double* const pb = prep + kPrepLoop{X} + {self._stride(X)} * i;")
        self.items.append(Item(self._comments(members, len(members)), lines, loop=True,
                               count=count, var=var, head=head))
        self.roots.update(members[m] for m in parts[0])

    def _measure(self, g, order: list) -> None:
        """Definition-to-use distances (in statements) of a schedule and of creation order,
        for the schedule pass's report."""
        at = {v: i for i, v in enumerate(order)}
        created = {v: i for i, v in enumerate(sorted(order))}
        for v in order:
            for a in g.args[v]:
                if a in at:
                    self.distance[0] += 1
                    self.distance[1] += at[v] - at[a]
                    self.distance[2] += created[v] - created[a]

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

    def _order(self, values: list) -> list:
        opts = self.prog.options
        return values[::-1] if opts is not None and opts.schedule == "reverse" else values

    def _stride(self, X: int) -> str:
        return f"kPrepLoop{X}Stride"

    # -- driver --------------------------------------------------------------------
    def build(self) -> Kernel:
        prog = self.prog
        if self.multi:
            self._owners()
        fi = 0
        for ui, u in enumerate(prog.units):
            if isinstance(u, FlatUnit):
                if u.root in self.sets.needed[0]:
                    self.flat_unit(ui, u, fi)
                fi += 1
            else:
                self.loop_unit(ui, u)
        return self._finish()

    def _flat_rows(self) -> None:
        """kFlatRow[set][u]: each straight-line node's row in each output set (-1: computed
        for other nodes only, -2: not computed)."""
        if "kFlatRow" in self.tables:
            return
        sets = self.sets
        flat = [u.root for u in self.prog.units if isinstance(u, FlatUnit)]
        rows = [[sets.rows[s].get(r, OutputSets.INPUT if r in sets.needed[s] else
                                  OutputSets.SKIP) for r in flat] for s in range(sets.count)]
        self.tables["kFlatRow"] = Table(
            "kFlatRow", "int", rows, "per output set and straight-line node: its row (-1: "
            "computed for other nodes only, -2: not computed)")

    def _finish(self) -> Kernel:
        spec = self.spec
        pre = []
        if self.uses_scratch:
            size = self.prog.scratch_size
            if size <= STACK_DOUBLES:
                pre.append("double scratch[kScratchSize];")
            else:
                pre.append("std::unique_ptr<double[]> scratch_storage(new double[kScratchSize]);")
                pre.append("double* const scratch = scratch_storage.get();")
        q = "q" if self.uses_q else "/*q*/"
        prep = "prep" if self.uses_prep else "/*prep*/"
        if self.mode == "prepare":
            args = f"const double* {q}, double* {prep}"
        elif self.mode == "evaluate":
            args = f"const double* {prep}, const double* {q}, double* positions"
        else:
            args = f"const double* {q}, double* positions"
        if spec.jac and self.mode != "prepare":
            used = self.uses_jacobian
            args += ", double* jacobian" if used else ", double* /*jacobian*/"
            if spec.sparse:
                args += ", bool sparse" if used else ", bool /*sparse*/"
        if self.multi:
            uses_set = any("[set]" in x for it in self.items
                           for x in it.lines + it.head + it.pre + [it.guard, it.count])
            args += ", int set" if uses_set else ", int /*set*/"
        self._measure(self.g, self.flat_order)
        streams = self.stream and self.uses_jacobian
        epilogue = ["StreamFence();  // the streamed stores are complete"] if streams else []
        k = Kernel(spec, args, pre, self.items, self.ops_by_set[0], self.roots,
                   ops_by_set=self.ops_by_set, roots_by_set=self.roots_by_set,
                   epilogue=epilogue, streams=streams)
        k.distance = tuple(self.distance)
        return k
