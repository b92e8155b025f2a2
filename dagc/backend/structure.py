"""Which parameters each coordinate of each node of the IR can depend on: the structural
Jacobian columns of its rows.

A node's position is a function of its dependency's operands only, so the parameters a
coordinate can move with are those of the operands it reads, transitively: a `linear`
node's x reads its terms' x; a turn about a constant coordinate axis leaves that
coordinate as it was (a joint about the world's z moves no point's z); a matrix entry
that is the constant 0 reads nothing. The lowering may find more (a joint's origin
placed in a later joint's turn because it lies on that turn's axis carries the later
angle's derivative, which is 0 for every value); the Jacobian's pattern
(`kJacobianNonZeros`, the sparse rows) keeps only these.
"""

from __future__ import annotations

from .. import ir

NONE = frozenset()


def param_sets(model: ir.Model) -> list:
    """For each node, three frozensets (x, y, z) of the parameter indices it reads."""
    return _Structure(model).run()


class _Structure:
    def __init__(self, model: ir.Model):
        self.model = model
        self.nodes: list = [None] * len(model.nodes)      # per node: 3 frozensets
        self.const_pos: list = [None] * len(model.nodes)  # known constant positions
        self.sc: dict = {}                                 # scalar id -> frozenset
        self.sc_value: dict = {}                           # scalar id -> float or None

    def scalar(self, sid: int) -> frozenset:
        scalars = self.model.scalars
        stack = [sid]
        while stack:
            s = stack[-1]
            if s in self.sc:
                stack.pop()
                continue
            sc = scalars[s]
            if sc.op == "const":
                self.sc[s] = NONE
            elif sc.op == "param":
                self.sc[s] = frozenset((sc.args[0],))
            elif sc.op == "comp":
                # nodes come in topological order: a node a scalar reads is done
                self.sc[s] = self.nodes[sc.args[0]][sc.args[1]]
            else:
                todo = [a for a in sc.args if a not in self.sc]
                if todo:
                    stack.extend(todo)
                    continue
                self.sc[s] = NONE.union(*(self.sc[a] for a in sc.args))
            stack.pop()
        return self.sc[sid]

    def value(self, sid: int):
        """The scalar's value when it is a constant of constants (None otherwise)."""
        if sid in self.sc_value:
            return self.sc_value[sid]
        sc = self.model.scalars[sid]
        v = None
        if sc.op == "const":
            v = float(sc.args[0])
        elif sc.op == "comp":
            pos = self.const_pos[sc.args[0]]
            v = None if pos is None else pos[sc.args[1]]
        elif sc.op in ("add", "sub", "mul", "div", "neg"):
            xs = [self.value(a) for a in sc.args]
            if None not in xs:
                if sc.op == "neg":
                    v = -xs[0]
                elif sc.op == "add":
                    v = xs[0] + xs[1]
                elif sc.op == "sub":
                    v = xs[0] - xs[1]
                elif sc.op == "mul":
                    v = xs[0] * xs[1]
                elif xs[1] != 0.0:
                    v = xs[0] / xs[1]
        self.sc_value[sid] = v
        return v

    def run(self) -> list:
        for n, node in enumerate(self.model.nodes):
            self.nodes[n] = self.coordinates(n, node.dep)
        return self.nodes

    def coordinates(self, n: int, dep) -> tuple:
        kind = dep.kind
        ns = self.nodes
        if kind == "fixed":
            self.const_pos[n] = tuple(dep.c)
            return (NONE,) * 3
        if kind in ("linear", "add_vector"):
            out = [NONE.union(*(ns[m][a] for w, m in dep.terms if w != 0.0))
                   for a in range(3)]
            if kind == "add_vector":
                for s, l in dep.vectors:
                    for a in range(3):
                        if l[a] != 0.0:
                            out[a] |= self.scalar(s)
            elif all(self.const_pos[m] is not None for _, m in dep.terms):
                self.const_pos[n] = tuple(
                    sum(w * self.const_pos[m][a] for w, m in dep.terms) + dep.c[a]
                    for a in range(3))
            return tuple(out)
        if kind in ("transform", "affine"):
            M = dep.R if kind == "transform" else dep.M
            out = []
            for a in range(3):
                acc = self.scalar(dep.t[a])
                for j in range(3):
                    if self.value(M[3 * a + j]) != 0.0:
                        acc = acc | self.scalar(M[3 * a + j]) | ns[dep.p][j]
                out.append(acc)
            return tuple(out)
        everything = NONE.union(*ns[dep.p]) if kind in ("rotate", "scale") else NONE
        if kind == "rotate":
            angle = self.scalar(dep.angle)
            rest = everything | angle | NONE.union(*(self.scalar(s) for s in dep.axis)) \
                | NONE.union(*(self.scalar(s) for s in dep.center))
            axis = [self.value(s) for s in dep.axis]
            center = [self.value(s) for s in dep.center]
            out = [rest] * 3
            if None not in axis and None not in center:
                for i in range(3):
                    if axis[i] != 0.0 and all(axis[j] == 0.0 for j in range(3) if j != i):
                        # a turn about a coordinate axis leaves that coordinate
                        out[i] = ns[dep.p][i]
            return tuple(out)
        if kind == "scale":
            s = self.scalar(dep.s)
            return tuple(s | ns[dep.p][a] | self.scalar(dep.center[a]) for a in range(3))
        # expr: each coordinate its own scalar
        return tuple(self.scalar(s) for s in dep.v)
