"""Cutting kernels out of the program: culling, staging and scheduling.

A kernel is one generated C++ function for one *output set* (every normal node, or the
nodes of one `lod`), with or without the Jacobian, in one *mode*:

- ``all``       computes everything (Evaluate, EvaluateSparse, EvaluateLod);
- ``evaluate``  computes only what depends on a global or local parameter and reads the
                static values from the Prepared buffer (EvaluatePrepared);
- ``prepare``   computes the static values that `evaluate` reads (Prepare).

Culling: only the roots the output set reaches are computed, and only the values their
stores reach (positions, Jacobian entries when wanted, scratch entries other units read).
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
            "HUGE_VAL"}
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
    count: int = 0
    var: str = "i"
    head: list = field(default_factory=list)


@dataclass
class Table:
    name: str
    ctype: str               # "double" or "int"
    rows: list               # list of numbers, or list of lists (2-D)
    comment: str = ""


@dataclass
class KernelSpec:
    name: str
    mode: str                # all | evaluate | prepare
    jac: bool
    sparse: bool = False     # a run-time `bool sparse`: dense or CSR Jacobian
    lod: Optional[int] = None
    comment: str = ""
    # prepare: only the static values these kernels read (their Kernel.reads); all if None
    serves: Optional[list] = None


@dataclass
class Kernel:
    spec: KernelSpec
    args: str
    preamble: list
    items: list
    ops: int
    roots: set = field(default_factory=set)     # roots this kernel computes
    reads: tuple = (set(), {})                  # evaluate: Prepared values read, see below
    distance: tuple = (0, 0, 0)                 # see KernelBuilder._measure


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
                 struct: str, source: SourceText):
        self.prog = prog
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
        self.read_flat: set = set()      # evaluate: shared static values read from Prepared
        self.read_loop: dict = {}        # evaluate: loop id -> per-node static values read
        self.prep_flat = self.prep_loop = None
        if spec.serves is not None:      # prepare: what those kernels read
            self.prep_flat = set().union(*(k.reads[0] for k in spec.serves))
            self.prep_loop = {}
            for k in spec.serves:
                for X, vs in k.reads[1].items():
                    self.prep_loop.setdefault(X, set()).update(vs)
        self.flat_order: list = []
        self.distance = [0, 0, 0]      # operand uses; distance scheduled, in creation order
        self.params = prog.model.num_params
        model = prog.model
        if spec.lod is None:
            order = list(model.outputs)
        else:
            order = [model.outputs[i] for i in model.lods[spec.lod].nodes]
        self.out_map: dict = {}
        self.dups: list = []
        for idx, r in enumerate(order):
            if r in self.out_map:
                self.dups.append((self.out_map[r], idx))
            else:
                self.out_map[r] = idx
        self.rows = 3 * len(order)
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
                self.read_flat.add(v)
                name = self.scope.take(g.hint.get(v, self._param_hint(v)))
                lines.append(f"const double {name} = prep[kPrepFlat + {slot}];")
                self.uses_prep = True
            elif op == "param":
                name = self.scope.take(self._param_hint(v))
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
        """Prepare: the shared static values first read in unit `ui` that it stores."""
        vs = self.staging.flat_first.get(ui, [])
        return vs if self.prep_flat is None else [v for v in vs if v in self.prep_flat]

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

    def flat_unit(self, ui: int, u: FlatUnit) -> None:
        prog = self.prog
        root, val = u.root, u.val
        lay = prog.layouts[root]
        stores = []
        jac_stores = []      # (value, dense index, CSR index)
        if self.mode != "prepare" and root in self.out_map:
            n = self.out_map[root]
            for a in range(3):
                stores.append((val[a].v, f"positions[{3 * n + a}]"))
            if self.spec.jac:
                entries = [(a, p) for a in range(3) for p in val[a].d]
                values = [d for a in range(3) for d in val[a].d.values()]
                P = self.params
                for k, (a, p) in enumerate(entries):
                    jac_stores.append((values[k], (3 * n + a) * P + p, self.row_start[3 * n] + k
                                       if self.spec.sparse else None))
        if root in prog.materialized:
            off = prog.scratch_off[root]
            arr = "prep" if self.mode == "prepare" else "scratch"
            self.uses_prep = self.uses_prep or arr == "prep"
            stores += self._scratch_stores(lay, node_values(val),
                                           lambda k: f"{arr}[{off + k}]")
        if self.mode == "prepare":
            for v in self._prepared_flat(ui):
                stores.append((v, f"prep[kPrepFlat + {self.staging.flat_slot[v]}]"))
                self.uses_prep = True
        if self.mode != "prepare":
            # Computed here, or by its readers when nothing is stored for it.
            self.roots.add(root)
        if not stores:
            return
        lines = self.flat_defs(self._order([v for v, _ in stores] +
                                           [v for v, _, _ in jac_stores]), ui)
        lines += [f"{t} = {self.fexpr(v)};" for v, t in stores]
        if self.mode != "prepare" and root in self.out_map and self.spec.jac:
            first = 3 * self.out_map[root] * self.params
            lines += self._jac_lines("jacobian", first, [(self.fexpr(v), d, c)
                                                         for v, d, c in jac_stores], entries)
        self.items.append(Item(self._comments([root]), lines))

    def _jac_lines(self, arr: str, first: int, stores: list, entries: list) -> list:
        """The Jacobian stores of one node, [(value text, dense index, CSR index)] into
        `arr`: dense, also the structural zeros of its rows (from `arr + first`); with the
        layout chosen at run time, CSR or dense."""
        dense = [f"{arr}[{d}] = {x};" for x, d, _ in stores]
        dense += _zero_lines(arr, first, zero_runs(entries, self.params))
        self.uses_jacobian = self.uses_jacobian or bool(dense)
        if not self.spec.sparse or not dense:
            return dense
        return (["if (sparse) {"] + [f"  {arr}[{c}] = {x};" for x, _, c in stores] +
                ["} else {"] + ["  " + x for x in dense] + ["}"])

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
        names = [nodes[r].name for r in roots]
        if count:
            shown = ", ".join(names[:3]) + (", ..., " + names[-1] if len(names) > 4 else
                                             "".join(", " + x for x in names[3:]))
            out.append(cpp_comment(f"{count} x {strip_indices(names[0])}: {shown}", 75))
        else:
            out.append(cpp_comment(names[0], 75))
        return out

    # -- loops -------------------------------------------------------------------
    def loop_unit(self, ui: int, u: LoopUnit, needed: set) -> None:
        body = u.body
        prog = self.prog
        members = body.members
        if self.mode == "prepare" and self._prepared_flat(ui):
            # Shared static values that the loop of EvaluatePrepared reads.
            stores = [(v, f"prep[kPrepFlat + {self.staging.flat_slot[v]}]")
                      for v in self._prepared_flat(ui)]
            self.uses_prep = True
            lines = self.flat_defs([v for v, _ in stores], ui)
            lines += [f"{t} = {self.fexpr(v)};" for v, t in stores]
            self.items.append(Item(["Shared static values that EvaluatePrepared reads."], lines))
        idx = [m for m, r in enumerate(members) if r in needed]
        if not idx:
            return
        with_out = [m for m in idx if members[m] in self.out_map] if self.mode != "prepare" else []
        without = [m for m in idx if members[m] not in self.out_map] if self.mode != "prepare" else idx
        X = u.id
        self._base_tables(u)
        full = len(idx) == len(members) and (not with_out or not without)
        for part, out in ((with_out, True), (without, False)):
            if part:
                self._loop(ui, u, part, out, full)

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

    def _loop(self, ui: int, u: LoopUnit, part: list, with_out: bool, full: bool) -> None:
        body, prog, X = u.body, self.prog, u.id
        bg = body.g
        mode = self.mode
        spec = self.spec
        res = body.result
        lay = body.layout
        stores = []          # (body value, target)
        jac_stores = []      # (body value, dense offset, CSR offset)
        if with_out:
            for a in range(3):
                stores.append((res[a].v, f"pos[{a}]"))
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
            keep = None if self.prep_loop is None else self.prep_loop.get(X, set())
            stores += [(v, f"pb[{s}]") for v, s in slots.items() if keep is None or v in keep]
        if not stores and not jac_stores:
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
        for r in self._order([v for v, _ in stores] + [v for v, _, _ in jac_stores]):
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
                    self.read_loop.setdefault(X, set()).add(v)
                    boundary.append(v)
                else:
                    stack.append((v, True))
                    for a in reversed(bg.args[v]):
                        if a not in seen:
                            stack.append((a, False))
                    continue
                seen.add(v)
        # 2. Invariants: flat values defined before the loop.
        pre = self.flat_defs(sorted(invs), ui)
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
        self.ops += len(order) * len(part)
        # The stores, after the values. The Jacobian's: dense, the node's 3 rows with their
        # structural zeros; with the layout chosen at run time, CSR or dense.
        lines += [f"{t} = {text[v]};" for v, t in stores]
        if with_out and spec.jac:
            lines += self._jac_lines("jac", 0, [(text[v], d, c) for v, d, c in jac_stores],
                                     entries)

        var = "i"
        head = []
        count = len(part)
        if not full:
            tname = f"kLoop{X}{'In' if with_out else 'For'}{self._set_name()}"
            self.tables[tname] = Table(tname, "int", part, "iterations of this output set")
            var = "j"
            head.append(f"const int i = {tname}[j];")
        if uses_tab:
            head.append(f"const double* const k = kLoop{X}Consts[i];")
        if with_out:
            if spec.lod is None:
                head.append(f"const int n = kLoop{X}Node[i];")
            else:
                rname = f"kLoop{X}In{self._set_name()}Rows"
                self.tables[rname] = Table(rname, "int",
                                           [self.out_map[body.members[m]] for m in part],
                                           "rows of the output set")
                head.append(f"const int n = {rname}[{var}];")
            head.append("double* const pos = positions + 3 * n;")
            if spec.jac and self.params:
                P3 = 3 * self.params
                if spec.sparse:
                    head.append(f"double* const jac = jacobian + (sparse ? "
                                f"{self.struct}::kJacobianRowStart[3 * n] : {P3} * n);")
                else:
                    head.append(f"double* const jac = jacobian + {P3} * n;")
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
        self.items.append(Item(self._comments([body.members[m] for m in part], len(part)),
                               lines, loop=True,
                               count=count, var=var, head=head))
        self.roots.update(body.members[m] for m in part)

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

    def _set_name(self) -> str:
        return "All" if self.spec.lod is None else f"Lod{self.spec.lod}"

    # -- driver --------------------------------------------------------------------
    def build(self) -> Kernel:
        prog = self.prog
        needed = self._needed()
        for ui, u in enumerate(prog.units):
            if isinstance(u, FlatUnit):
                if u.root in needed:
                    self.flat_unit(ui, u)
            else:
                self.loop_unit(ui, u, needed)
        return self._finish()

    def _needed(self) -> set:
        prog = self.prog
        if self.mode == "prepare":
            return set(prog.layouts)
        needed = set(self.out_map)
        stack = list(needed)
        clusters = prog.plan.clusters
        while stack:
            r = stack.pop()
            for m in clusters[r].reads:
                if m not in needed:
                    needed.add(m)
                    stack.append(m)
        return needed

    def _finish(self) -> Kernel:
        spec = self.spec
        pre = []
        if self.uses_scratch:
            size = self.prog.scratch_size
            if size <= STACK_DOUBLES:
                pre.append(f"double scratch[{size}];")
            else:
                pre.append(f"std::unique_ptr<double[]> scratch_storage(new double[{size}]);")
                pre.append("double* const scratch = scratch_storage.get();")
        post = []
        for src, dst in self.dups:
            post.append(f"std::copy_n(positions + {3 * src}, 3, positions + {3 * dst});")
            if spec.jac and self.params:
                P = self.params
                post.append(f"std::copy_n(jacobian + {3 * src * P}, {3 * P}, "
                            f"jacobian + {3 * dst * P});")
        if post:
            self.items.append(Item(["Nodes listed more than once in this output set."], post))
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
        self._measure(self.g, self.flat_order)
        k = Kernel(spec, args, pre, self.items, self.ops, self.roots,
                   reads=(self.read_flat, self.read_loop))
        k.distance = tuple(self.distance)
        return k
