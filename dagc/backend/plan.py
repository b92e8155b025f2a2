"""Grouping the model's nodes into clusters, loop groups and a unit order (IR level).

A *root* is a node whose value is needed in more than one place: every normal node (it
is an output) and every ghost read by two or more nodes. Every other live ghost has
exactly one reader and is *private* to it; a root with its private ancestors is a
*cluster* (an in-tree: the chain of layer versions of one surface node, for example).
A cluster is computed in one go, its intermediate values in registers.

Clusters with the same *signature* — the same dependency kinds wired the same way, the
scalar expressions of the same shape, only constants and the roots they read differing
— form a group. A group of at least LOOP_MIN clusters becomes one loop over constant
tables (the nodes of one `for` loop, the pose over every node), a group of output nodes
of moving frames one of FRAME_LOOP_MIN; smaller ones are emitted straight-line. Groups
are split by *level* so that no iteration reads a value of the same loop, and the units
(loops and straight-line clusters) are put in an order in which every root is computed
before it is read, preferring source order.
"""

from __future__ import annotations

import heapq
from collections import defaultdict
from dataclasses import dataclass, field

from .. import ir
from .structure import param_sets

# Groups of fewer clusters are straight-line code: a loop of four iterations or fewer
# saves little code and costs its tables, its counter and the constants it cannot fold.
LOOP_MIN = 5
# ...except for the nodes of moving frames (frames.py): each is a point of its frames
# with a derivative per joint above it and per parameter of their angles (some 150
# operations and 75 Jacobian entries a node on the glove's hand), so that two of them
# in a loop are half the code, for a table row each.
FRAME_LOOP_MIN = 2
# A loop_min of this: no loops at all (Options.loop_min 0).
NEVER = 1 << 62

_EMPTY: tuple = ()


@dataclass
class Cluster:
    root: int
    tree: list            # node ids, post-order, root last
    reads: list           # roots read from outside the tree, sorted
    sig: int = -1


@dataclass
class Unit:
    """A loop over `members` (roots with equal signatures) or one straight-line cluster."""
    members: list
    looped: bool
    key: int = 0          # source-order priority
    loop_min: int = LOOP_MIN   # the smallest part of it that is still a loop


@dataclass
class Plan:
    model: ir.Model
    inputs: list          # node -> its node inputs (direct, then through scalars)
    scalar_refs: list     # scalar -> nodes it reads through `comp`
    live: list            # node -> needed by an output
    is_root: list
    owner: list           # node -> root of its cluster (-1: dead)
    clusters: dict        # root -> Cluster
    out_pos: dict         # node -> position in model.outputs
    constant: list = field(default_factory=list)   # node -> depends on no parameter
    units: list = field(default_factory=list)
    report: dict = field(default_factory=dict)


def scalar_refs(model: ir.Model) -> list:
    """For each scalar, the nodes it reads through `comp` (first-use order)."""
    refs = [_EMPTY] * len(model.scalars)
    for sid, s in enumerate(model.scalars):
        if s.op == "comp":
            refs[sid] = (s.args[0],)
        elif s.op in ("const", "param"):
            continue
        else:
            acc = _EMPTY
            for a in s.args:
                r = refs[a]
                if r:
                    if not acc:
                        acc = r
                    else:
                        acc = acc + tuple(n for n in r if n not in acc)
            refs[sid] = acc
    return refs


def constant_nodes(model: ir.Model) -> list:
    """For each node: True when it depends on no parameter (its position is a constant)."""
    scalars = model.scalars
    param_free: dict = {}
    const = [False] * len(model.nodes)

    def free(sid: int) -> bool:
        stack = [sid]
        while stack:
            s = stack[-1]
            if s in param_free:
                stack.pop()
                continue
            sc = scalars[s]
            if sc.op == "const":
                param_free[s] = True
            elif sc.op == "param":
                param_free[s] = False
            elif sc.op == "comp":
                param_free[s] = const[sc.args[0]]
            else:
                todo = [a for a in sc.args if a not in param_free]
                if todo:
                    stack.extend(todo)
                    continue
                param_free[s] = all(param_free[a] for a in sc.args)
            stack.pop()
        return param_free[sid]

    for n, node in enumerate(model.nodes):      # topological: inputs come first
        dep = node.dep
        const[n] = all(const[m] for m in dep.node_inputs()) and \
            all(free(s) for s in dep.scalar_inputs())
    return const


def node_inputs(model: ir.Model, refs: list) -> list:
    out = []
    for node in model.nodes:
        dep = node.dep
        ins = list(dict.fromkeys(dep.node_inputs()))
        for sid in dep.scalar_inputs():
            for n in refs[sid]:
                if n not in ins:
                    ins.append(n)
        out.append(ins)
    return out


class _Shapes:
    """Interned structural shapes of scalar expressions (constants abstracted)."""

    def __init__(self, model: ir.Model, refs: list):
        self.model = model
        self.refs = refs
        self.intern: dict = {}
        self.glob: dict = {}

    def _id(self, key) -> int:
        v = self.intern.get(key)
        if v is None:
            v = self.intern[key] = len(self.intern)
        return v

    def global_shape(self, sid: int) -> int:
        """Shape of a scalar that reads no node (iterative: operands have smaller ids)."""
        memo = self.glob
        if sid in memo:
            return memo[sid]
        stack = [sid]
        scalars = self.model.scalars
        while stack:
            s = stack[-1]
            if s in memo:
                stack.pop()
                continue
            sc = scalars[s]
            if sc.op == "const":
                memo[s] = self._id(("const",))
                stack.pop()
                continue
            if sc.op == "param":
                memo[s] = self._id(("param", sc.args[0]))
                stack.pop()
                continue
            missing = [a for a in sc.args if a not in memo]
            if missing:
                stack.extend(missing)
                continue
            memo[s] = self._id((sc.op, *[memo[a] for a in sc.args]))
            stack.pop()
        return memo[sid]

    def shape(self, sid: int, treepos: dict, local: dict) -> int:
        """Shape in a cluster: a node read through `comp` is its tree position or 'X'."""
        if not self.refs[sid]:
            return self.global_shape(sid)
        if sid in local:
            return local[sid]
        sc = self.model.scalars[sid]
        if sc.op == "comp":
            n, axis = sc.args
            r = self._id(("comp", axis, treepos.get(n, "X")))
        else:
            r = self._id((sc.op, *[self.shape(a, treepos, local) for a in sc.args]))
        local[sid] = r
        return r


def make_plan(model: ir.Model, loop_min: int = LOOP_MIN, frames=None) -> Plan:
    """`frames` (frames.analyse): a node alone in its cluster that is lowered as
    `o + A c` of a moving frame has the signature of that frame, whatever dependency
    made it: every such node of a frame (a finger segment's surface) is one loop."""
    nodes = model.nodes
    n_nodes = len(nodes)
    refs = scalar_refs(model)
    inputs = node_inputs(model, refs)
    out_pos = {n: i for i, n in enumerate(model.outputs)}

    live = [False] * n_nodes
    for n in model.outputs:
        live[n] = True
    for n in range(n_nodes - 1, -1, -1):      # nodes are topologically sorted
        if live[n]:
            for m in inputs[n]:
                live[m] = True
    consumers = [0] * n_nodes
    for n in range(n_nodes):
        if live[n]:
            for m in inputs[n]:
                consumers[m] += 1
    is_root = [live[n] and (nodes[n].normal or consumers[n] != 1) for n in range(n_nodes)]

    # Clusters: each root with its private ancestors, in post-order.
    owner = [-1] * n_nodes
    clusters: dict = {}
    shapes = _Shapes(model, refs)
    columns = param_sets(model)
    sig_ids: dict = {}
    framed = set()          # signatures of output nodes of moving frames (FRAME_LOOP_MIN)
    for r in range(n_nodes):
        if not is_root[r]:
            continue
        tree = []
        stack = [(r, 0)]
        while stack:
            n, i = stack.pop()
            ins = inputs[n]
            while i < len(ins) and is_root[ins[i]]:
                i += 1
            if i < len(ins):
                stack.append((n, i + 1))
                stack.append((ins[i], 0))
            else:
                tree.append(n)
                owner[n] = r
        treepos = {n: i for i, n in enumerate(tree)}
        reads = sorted({m for n in tree for m in inputs[n] if is_root[m]})
        local: dict = {}
        dep_sigs = []
        glob = shapes.glob
        for n in tree:
            dep = nodes[n].dep
            sc = dep.scalar_inputs()
            sig_sc = []
            for s in sc:
                g = glob.get(s) if not refs[s] else None
                sig_sc.append(g if g is not None else shapes.shape(s, treepos, local))
            # The operand counts follow from the kind and these two (dagc/deps.py).
            dep_sigs.append((
                dep.kind, tuple(treepos.get(m, "X") for m in dep.node_inputs()),
                tuple(sig_sc)))
        blend = frames.blend_of(r) if frames is not None and len(tree) == 1 else None
        placed = frames.of(r) if frames is not None and len(tree) == 1 else None
        if blend is not None:
            key = (nodes[r].normal, "blend", tuple(fid for fid, _, _ in blend[0]))
        elif placed is not None:
            key = (nodes[r].normal, "frame", placed[0])
        else:
            key = (nodes[r].normal, tuple(dep_sigs))
        sig = sig_ids.get(key)
        if sig is None:
            sig = sig_ids[key] = len(sig_ids)
        clusters[r] = Cluster(r, tree, reads, sig)
        if nodes[r].normal and (blend is not None or placed is not None):
            framed.add(sig)

    # Groups by (signature, level): the level keeps readers and read apart.
    level: dict = {}
    groups: dict = defaultdict(list)
    for r, c in clusters.items():           # roots in node (topological) order
        lv = 0
        for m in c.reads:
            if clusters[m].sig == c.sig:
                lv = max(lv, level[m] + 1)
        level[r] = lv
        groups[(c.sig, lv)].append(r)

    constant = constant_nodes(model)
    units = []
    # Why roots stay straight-line code, in words: reason -> number of roots.
    why = {"constant": 0, "alone": 0, "few": 0, "least": set()}
    for (sig, _), members in groups.items():
        least = min(loop_min, FRAME_LOOP_MIN) if sig in framed and loop_min < NEVER \
            else loop_min
        # Constant nodes fold away in straight-line code; a loop would store them.
        if len(members) >= least and not constant[members[0]]:
            # A part of a moving frame's loop is a loop of its own only when it is as
            # large as any loop must be (loop_min), not the frames' smaller minimum: the
            # hand's finger segments split into parts of 2 and 6 took 36 loops instead
            # of 25 and evaluated 30 % slower; their pattern is the union of 8 nodes'.
            parts = _by_columns(members, columns, nodes, max(least, loop_min))
            for part in parts:
                units.append(Unit(part, True, part[0], least))
        else:
            units.extend(Unit([r], False, r) for r in members)
            reason = "constant" if constant[members[0]] else \
                "alone" if len(members) == 1 else "few"
            why[reason] += len(members)
            if reason == "few":
                why["least"].add(least)

    plan = Plan(model, inputs, refs, live, is_root, owner, clusters, out_pos, constant)
    plan.units = order_units(plan, units)
    plan.report = {
        "roots": len(clusters),
        "signatures": len(sig_ids),
        "loops": sum(1 for u in plan.units if u.looped),
        "looped_roots": sum(len(u.members) for u in plan.units if u.looped),
        "straight_line_roots": sum(1 for u in plan.units if not u.looped),
        "straight_line_why": why,
        "loop_min": loop_min,
    }
    return plan


def _by_columns(members: list, columns: list, nodes, least: int) -> list:
    """A loop's members share one layout, so the Jacobian's pattern of each is the
    union of theirs: output nodes that can depend on different parameters (the points of
    a link, and of the next link past a joint whose axis passes through them) become
    loops of their own when each is still large enough to be one; else one loop."""
    if not nodes[members[0]].normal:
        return [members]
    parts: dict = {}
    for r in members:
        parts.setdefault(columns[r], []).append(r)
    if len(parts) == 1 or any(len(p) < least for p in parts.values()):
        return [members]
    return list(parts.values())


def order_units(plan: Plan, units: list) -> list:
    """A topological order of units (Kahn), earliest source position first. A loop that
    would close a cycle between loops is emitted as straight-line clusters instead."""
    units = list(units)
    while True:
        unit_of = {}
        for i, u in enumerate(units):
            for r in u.members:
                unit_of[r] = i
        deps = [set() for _ in units]
        users = [[] for _ in units]
        for i, u in enumerate(units):
            for r in u.members:
                for m in plan.clusters[r].reads:
                    j = unit_of[m]
                    if j != i and j not in deps[i]:
                        deps[i].add(j)
                        users[j].append(i)
        indeg = [len(d) for d in deps]
        heap = [(u.key, i) for i, u in enumerate(units) if indeg[i] == 0]
        heapq.heapify(heap)
        order = []
        while heap:
            _, i = heapq.heappop(heap)
            order.append(i)
            for j in users[i]:
                indeg[j] -= 1
                if indeg[j] == 0:
                    heapq.heappush(heap, (units[j].key, j))
        if len(order) == len(units):
            return [units[i] for i in order]
        done = set(order)
        stuck = min((i for i in range(len(units)) if i not in done and units[i].looped),
                    key=lambda i: units[i].key)
        u = units.pop(stuck)
        units.extend(Unit([r], False, r) for r in u.members)
