"""The IR builder: the elaborated nodes, numbered in a topological order, as ir.Model.

Every NodeVar (a slot's base definition, each layer's version, each invented ghost)
becomes one IR node; the nodes are ordered so that each comes after the nodes it reads (a
depth-first search, which finds the cycles the model may have and reports the first one
with every node on it). The scalars are renumbered in first-use order over the nodes and
deduplicated once node references are resolved to node ids.
"""

from __future__ import annotations

import os
from typing import Callable

from . import ir
from .diagnostics import SOURCES, DagError, Diagnostic, Note
from .nodes import NodeGraph, NodeVar, resolve
from .values import Sc, ScalarTable


class IRBuilder:
    """Numbers the nodes in a topological order (finding cycles) and writes the IR."""

    def __init__(self, name: str, main_path: str, table: ScalarTable, graph: NodeGraph,
                 params: list, triangles: list, landmarks: list, lods: list, inputs: list,
                 rel: Callable[[str], str]):
        """`triangles`: ((slots...), loc); `landmarks`: (name, slot, loc); `lods`: (name,
        [slots], loc); `rel`: a path as the IR records it (relative to the main file)."""
        self.name = name
        self.main_path = main_path
        self.table = table
        self.graph = graph
        self.params = params
        self.triangles = triangles
        self.landmarks = landmarks
        self.lods = lods
        self.inputs = inputs
        self.rel = rel
        self.scalar_refs: dict[int, tuple] = {}
        self.items_refs: dict = {}

    def refs_of_scalar(self, sid: int) -> tuple:
        """Node refs read by a scalar, directly or through its operands (memoised)."""
        memo = self.scalar_refs
        if sid in memo:
            return memo[sid]
        stack = [sid]
        while stack:
            s = stack[-1]
            if s in memo:
                stack.pop()
                continue
            op = self.table.ops[s]
            if op[0] == "comp":
                memo[s] = (op[1],)
                stack.pop()
            elif op[0] in ("const", "param"):
                memo[s] = ()
                stack.pop()
            else:
                pending = [a for a in op[1:] if a not in memo]
                if pending:
                    stack.extend(pending)
                    continue
                acc = []
                seen = set()
                for a in op[1:]:
                    for r in memo[a]:
                        if id(r) not in seen:
                            seen.add(id(r))
                            acc.append(r)
                memo[s] = tuple(acc)
                stack.pop()
        return memo[sid]

    def refs_of_items(self, items) -> tuple:
        """Node refs read by a tuple of scalar items; shared tuples are looked at once."""
        got = self.items_refs.get(id(items))
        if got is None or got[0] is not items:
            acc = []
            for it in items:
                if isinstance(it, Sc):
                    acc.extend(self.refs_of_scalar(it.sid))
            got = (items, tuple(acc))
            self.items_refs[id(items)] = got
        return got[1]

    def dep_refs(self, var: NodeVar) -> list:
        kind, f, p = var.dep
        if kind == "fixed":
            return []
        out = []
        if kind in ("linear", "add_vector"):
            out.extend(r for r, _ in f["terms"])
        if p is not None:
            out.append(p)
        for key in ("axis", "center", "R", "M", "t", "v"):
            items = f.get(key)
            if items:
                out.extend(self.refs_of_items(items))
        for key in ("angle", "s"):
            it = f.get(key)
            if isinstance(it, Sc):
                out.extend(self.refs_of_scalar(it.sid))
        for s, _ in f.get("vectors", ()):
            out.extend(self.refs_of_scalar(s.sid))
        return [resolve(r) for r in out]

    def display(self, var: NodeVar) -> str:
        return var.name

    def build(self) -> ir.Model:
        # Names and normal flags.
        all_vars: list[NodeVar] = []
        outputs_vars: list[NodeVar] = []
        for slot in self.graph.slots:
            final = slot.final()
            slot.base.name = slot.name if final is slot.base else f"{slot.name}@base"
            for var in slot.versions:
                var.name = slot.name if var is final else f"{slot.name}@{var.label}"
            final.normal = slot.normal
            all_vars.append(slot.base)
            all_vars.extend(slot.versions)
            if slot.normal:
                outputs_vars.append(final)
        all_vars.extend(self.graph.invented)

        # Topological order by iterative DFS; a back edge is a cycle.
        order: list[NodeVar] = []
        state: dict[int, int] = {}
        for root in all_vars:
            if state.get(id(root)) == 2:
                continue
            stack = [(root, iter(self.dep_refs(root)))]
            state[id(root)] = 1
            path = [root]
            while stack:
                var, it = stack[-1]
                nxt = next(it, None)
                if nxt is None:
                    stack.pop()
                    path.pop()
                    state[id(var)] = 2
                    order.append(var)
                    continue
                st = state.get(id(nxt), 0)
                if st == 0:
                    state[id(nxt)] = 1
                    stack.append((nxt, iter(self.dep_refs(nxt))))
                    path.append(nxt)
                elif st == 1:
                    k = next(i for i, v in enumerate(path) if v is nxt)
                    cycle = path[k:]
                    raise self.cycle_error(cycle)
        for i, var in enumerate(order):
            var.id = i

        # Scalars, renumbered in first-use order over the nodes, deduplicated after refs
        # are resolved to node ids.
        new_ops: list[ir.Scalar] = []
        new_index: dict[tuple, int] = {}
        remap: dict[int, int] = {}

        def scalar(item) -> int:
            if not isinstance(item, Sc):
                key = ("const", float(item) + 0.0)
                sid = new_index.get(key)
                if sid is None:
                    sid = len(new_ops)
                    new_ops.append(ir.Scalar("const", (key[1],)))
                    new_index[key] = sid
                return sid
            root = item.sid
            if root in remap:
                return remap[root]
            stack = [root]
            while stack:
                s = stack[-1]
                if s in remap:
                    stack.pop()
                    continue
                op = self.table.ops[s]
                if op[0] in ("const", "param", "comp"):
                    if op[0] == "comp":
                        args = (resolve(op[1]).id, op[2])
                    elif op[0] == "const":
                        args = (float(op[1]) + 0.0,)
                    else:
                        args = (op[1],)
                else:
                    pend = [a for a in op[1:] if a not in remap]
                    if pend:
                        stack.extend(pend)
                        continue
                    args = tuple(remap[a] for a in op[1:])
                key = (op[0], *args)
                sid = new_index.get(key)
                if sid is None:
                    sid = len(new_ops)
                    new_ops.append(ir.Scalar(op[0], args))
                    new_index[key] = sid
                remap[s] = sid
                stack.pop()
            return remap[root]

        tuple_memo: dict = {}

        def scalars(items) -> tuple:
            # Many nodes share one tuple (the pose rotation of every node): convert it once.
            got = tuple_memo.get(id(items))
            if got is None or got[0] is not items:
                got = (items, tuple(scalar(x) for x in items))
                tuple_memo[id(items)] = got
            return got[1]

        nodes: list[ir.Node] = []
        for var in order:
            kind, f, p = var.dep
            if kind == "fixed":
                dep = ir.Dep("fixed", c=tuple(float(x) + 0.0 for x in f))
            elif kind == "linear":
                dep = ir.Dep("linear", terms=tuple((float(w), resolve(r).id) for r, w in f["terms"]),
                             c=tuple(f["c"]))
            elif kind == "add_vector":
                dep = ir.Dep("add_vector",
                             terms=tuple((float(w), resolve(r).id) for r, w in f["terms"]),
                             c=tuple(f["c"]),
                             vectors=tuple((scalar(s), tuple(l)) for s, l in f["vectors"]))
            elif kind == "rotate":
                dep = ir.Dep("rotate", p=resolve(p).id,
                             axis=scalars(f["axis"]), angle=scalar(f["angle"]),
                             center=scalars(f["center"]))
            elif kind == "transform":
                dep = ir.Dep("transform", p=resolve(p).id, R=scalars(f["R"]),
                             t=scalars(f["t"]))
            elif kind == "affine":
                dep = ir.Dep("affine", p=resolve(p).id, M=scalars(f["M"]),
                             t=scalars(f["t"]))
            elif kind == "scale":
                dep = ir.Dep("scale", p=resolve(p).id, s=scalar(f["s"]),
                             center=scalars(f["center"]))
            else:
                dep = ir.Dep("expr", v=scalars(f["v"]))
            loc = var.loc
            nodes.append(ir.Node(var.name, var.normal, dep, loc.line, self.rel(loc.file), loc.col))

        out_index = {id(v): i for i, v in enumerate(outputs_vars)}

        def out(slot):
            return out_index[id(slot.final())]

        # The source line of each node, quoted by the generated code's comments (the
        # back end reads no file).
        lines: dict = {}
        for var in order:
            loc = var.loc
            key = (loc.file, loc.line)
            if loc.line > 0 and key not in lines:
                lines[key] = SOURCES.line(loc.file, loc.line)

        model = ir.Model(
            name=self.name,
            source=os.path.basename(self.main_path),
            params=self.params,
            scalars=new_ops,
            nodes=nodes,
            outputs=[v.id for v in outputs_vars],
            triangles=[tuple(out(s) for s in tri) for tri, _ in self.triangles],
            landmarks=[ir.Landmark(n, out(s)) for n, s, _ in self.landmarks],
            lods=[ir.Lod(n, [out(s) for s in slots]) for n, slots, _ in self.lods],
            inputs=list(dict.fromkeys(self.inputs)),
            lines={(self.rel(f), n): text for (f, n), text in lines.items()
                   if text is not None},
        )
        return model

    def cycle_error(self, cycle: list) -> DagError:
        # Start the report at the node defined first in the file.
        def key(v):
            return (v.loc.file != self.main_path, v.loc.line, v.loc.col)
        k = min(range(len(cycle)), key=lambda i: key(cycle[i]))
        cycle = cycle[k:] + cycle[:k]
        # cycle[i] reads cycle[i + 1]
        names = [self.display(v) for v in cycle]
        path = " -> ".join(names + [names[0]])
        notes = [Note(v.loc, f"'{self.display(v)}' is defined here") for v in cycle[1:]]
        return DagError(Diagnostic(cycle[0].loc, f"cycle: {path} (each node depends on the "
                                                 "next)", notes))
