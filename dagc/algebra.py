"""Expression algebra: folding scalars into the hash-consed scalar table, and vectors in
the most structured form that fits, down to the dependency that computes a node.

Scalars: compile-time numbers are folded (an error where the result is not a finite real
number), `0 * x`, `1 * x`, `x + 0` ... are simplified, and everything else becomes an
entry of the ScalarTable. Vectors (values.py): Affine forms stay affine under sums and
constant scaling; a point mapping stays Pending until a node is made for it; the rest is
three General scalars. `dep_of` maps a vector onto the paper's dependencies.

The `ctx` arguments are where an expression is evaluated (scopes.Ctx); only its `owner`,
the name invented ghosts take, is read here.
"""

from __future__ import annotations

import math

from . import deps
from .diagnostics import Location, error
from .nodes import NodeGraph, NodeVar
from .values import (Affine, FrameV, General, Item, Mat, Pending, Sc, ScalarTable, is_vec,
                     a_type, type_name)

ZERO3 = (0.0, 0.0, 0.0)


def fmt_number(v: float) -> str:
    """A number as messages show it: whole numbers without a point, else %g."""
    return "%d" % v if float(v).is_integer() and abs(v) < 1e15 else "%g" % v


def vconst(c) -> Affine:
    return Affine({}, tuple(float(x) for x in c), [])


def vref(ref) -> Affine:
    """The vector value of a node (a Slot: its final version, or one NodeVar)."""
    return Affine({ref: 1.0})


class Algebra:
    def __init__(self, table: ScalarTable, graph: NodeGraph, params: list):
        self.table = table
        self.graph = graph
        self.params = params               # ir.Param, to name what a scalar depends on
        self.components_memo: dict = {}    # id(vector value) -> (value, its three scalars)
        # Frames (tuples of four Slots) defined from a rigid frame value, and the names
        # of the frames a layer assigns (whose final version may be anything).
        self.rigid_frames: set = set()
        self.layered: set = set()

    def S(self, op, *args) -> Sc:
        return Sc(self.table.add(op, *args))

    def item_sid(self, x: Item) -> int:
        if isinstance(x, Sc):
            return x.sid
        return self.table.add("const", float(x))

    def sop(self, op: str, a: Item, b: Item, loc: Location) -> Item:
        ca, cb = not isinstance(a, Sc), not isinstance(b, Sc)
        if ca and cb:
            return self.const_binop(op, float(a), float(b), loc)
        if op == "add":
            if ca and a == 0.0:
                return b
            if cb and b == 0.0:
                return a
        elif op == "sub":
            if cb and b == 0.0:
                return a
            if ca and a == 0.0:
                return self.sneg(b)
        elif op == "mul":
            if (ca and a == 0.0) or (cb and b == 0.0):
                return 0.0
            if ca and a == 1.0:
                return b
            if cb and b == 1.0:
                return a
            if ca and a == -1.0:
                return self.sneg(b)
            if cb and b == -1.0:
                return self.sneg(a)
        elif op == "div":
            if cb and b == 1.0:
                return a
            if cb and b == 0.0:
                raise error(loc, "division by zero")
            if ca and a == 0.0:
                return 0.0
        elif op == "pow":
            if cb and b == 1.0:
                return a
            if cb and b == 0.0:
                return 1.0
        return self.S(op, self.item_sid(a), self.item_sid(b))

    def sneg(self, a: Item) -> Item:
        if not isinstance(a, Sc):
            return -float(a) + 0.0
        op = self.table.ops[a.sid]
        if op[0] == "neg":
            return Sc(op[1])
        return self.S("neg", a.sid)

    def sfunc(self, name: str, a: Item, loc: Location) -> Item:
        if not isinstance(a, Sc):
            return self.const_func(name, float(a), loc)
        return self.S(name, a.sid)

    def const_binop(self, op, a, b, loc) -> float:
        try:
            if op == "add":
                r = a + b
            elif op == "sub":
                r = a - b
            elif op == "mul":
                r = a * b
            elif op == "div":
                if b == 0.0:
                    raise error(loc, "division by zero")
                r = a / b
            elif op == "mod":
                if b == 0.0:
                    raise error(loc, "'%' by zero")
                r = math.fmod(a, b)
            elif op == "pow":
                if a < 0 and not float(b).is_integer():
                    raise error(loc, f"{fmt_number(a)} ^ {fmt_number(b)} is not a real number")
                if a == 0 and b < 0:
                    raise error(loc, "0 raised to a negative power")
                r = math.pow(a, b)
            elif op == "min":
                r = min(a, b)
            elif op == "max":
                r = max(a, b)
            elif op == "atan2":
                r = math.atan2(a, b)
            else:  # pragma: no cover
                raise AssertionError(op)
        except OverflowError:
            raise error(loc, "the result is not finite (it overflows a double)") from None
        if not math.isfinite(r):
            raise error(loc, "the result is not finite")
        return r + 0.0

    def const_func(self, name, a, loc) -> float:
        if name in ("sin", "cos"):
            quarter = exact_quarter_turn(a)
            if quarter is not None:
                return ((0.0, 1.0, 0.0, -1.0) if name == "sin" else
                        (1.0, 0.0, -1.0, 0.0))[quarter]
        fn = {"sin": math.sin, "cos": math.cos, "tan": math.tan, "asin": math.asin,
              "acos": math.acos, "atan": math.atan, "exp": math.exp, "log": math.log,
              "sqrt": math.sqrt, "abs": abs, "floor": math.floor, "ceil": math.ceil,
              "round": lambda x: math.floor(x + 0.5)}[name]
        try:
            r = float(fn(a))
        except (ValueError, OverflowError):
            raise error(loc, f"{name}({fmt_number(a)}) is not a finite real number") from None
        if not math.isfinite(r):
            raise error(loc, f"{name}({fmt_number(a)}) is not finite")
        return r + 0.0

    # -- compile-time point mappings and frames -------------------------------------

    def point_map(self, kind: str, p, fields: dict, loc: Location):
        """A point mapping (rotate, transform, affine, scale) of p: a constant when p and
        every field are compile-time numbers (the kind's own formula, deps.py, run on
        numbers), else a Pending dependency."""
        if (isinstance(p, Affine) and p.is_const()
                and all(not isinstance(x, Sc) for v in fields.values()
                        for x in (v if isinstance(v, tuple) else (v,)))):
            k = deps.kind(kind)
            ops = {f.name: (p.c if f.name == "p" else fields[f.name]) for f in k.fields}
            return vconst(k.position(_ConstAlgebra(self, loc), k.operands(**ops)))
        return Pending(kind, p, fields)

    def own_axis(self, f: FrameV, axis: tuple, center: tuple, ctx, loc):
        """0, 1 or 2 when the axis is f's own x, y or z axis through f's origin (as
        scalars: `f.axis_x` and `f.o`), else None."""
        if center != self.components(f.o, ctx, loc):
            return None
        for i, q in enumerate((f.x, f.y, f.z)):
            if axis == self.components(self.vadd(q, f.o, ctx, loc, -1.0), ctx, loc):
                return i
        return None

    def turn_local(self, f: FrameV, k: tuple, angle: float, ctx, loc) -> FrameV:
        """A rigid frame turned by a constant angle about the axis through its origin
        with the constant unit direction k in its own coordinates: axis point j moves to
        o + sum_i R[i][j] (e_i) with R = k k^T + (I - k k^T) cos + [k]x sin."""
        c = self.const_func("cos", angle, loc)
        s = self.const_func("sin", angle, loc)
        if c == 1.0 and s == 0.0:
            return f
        skew = ((0.0, -k[2], k[1]), (k[2], 0.0, -k[0]), (-k[1], k[0], 0.0))
        R = [[k[i] * k[j] + ((1.0 if i == j else 0.0) - k[i] * k[j]) * c + skew[i][j] * s
              for j in range(3)] for i in range(3)]
        e = [self.vadd(q, f.o, ctx, loc, -1.0) for q in (f.x, f.y, f.z)]
        pts = []
        for j in range(3):
            acc = f.o
            for i in range(3):
                if R[i][j] != 0.0:
                    term = self.vscale(R[i][j] + 0.0, e[i], ctx, loc)
                    acc = self.vadd(acc, term, ctx, loc)
            pts.append(acc)
        return FrameV(f.o, *pts, rigid=True)

    def turn(self, f: FrameV, i: int, angle: float, ctx, loc) -> FrameV:
        """A rigid frame turned about its own axis i through its origin by a constant
        angle: each moved axis point is a constant combination of f's points (about z:
        x' = o + cos (x - o) + sin (y - o), y' = o - sin (x - o) + cos (y - o)), so a
        chain of constant turns and offsets composes into fixed weights, as a frame
        written with worked-out axis points would be."""
        c = self.const_func("cos", angle, loc)
        s = self.const_func("sin", angle, loc)
        if c == 1.0 and s == 0.0:
            return f
        pts = [f.x, f.y, f.z]
        e = [self.vadd(q, f.o, ctx, loc, -1.0) for q in pts]
        j, k = (i + 1) % 3, (i + 2) % 3
        comb = lambda a, u, b, w: self.vadd(f.o, self.vadd(self.vscale(a, u, ctx, loc),
                                                           self.vscale(b, w, ctx, loc),
                                                           ctx, loc), ctx, loc)
        pts[j] = comb(c, e[j], s, e[k])
        pts[k] = comb(-s, e[j], c, e[k])
        return FrameV(f.o, *pts, rigid=True)

    def frame_of(self, slots: tuple, layer) -> FrameV:
        """The frame value of four Slots (o, x, y, z) as a name or element reads them."""
        rigid = layer is None and tuple(slots) in self.rigid_frames
        return FrameV(*(vref(s.visible(layer)) for s in slots), rigid=rigid)

    def define_frame(self, name: str, slots, value: FrameV) -> None:
        if value.rigid and name not in self.layered:
            self.rigid_frames.add(tuple(slots))

    def peel(self, s: Sc, l: tuple):
        """s * l with constant factors of s moved into l: one shared scalar per parameter."""
        while True:
            op = self.table.ops[s.sid]
            if op[0] == "neg":
                s, l = Sc(op[1]), tuple(-x for x in l)
            elif op[0] == "mul" and self.table.ops[op[1]][0] == "const":
                k = self.table.ops[op[1]][1]
                s, l = Sc(op[2]), tuple(k * x for x in l)
            elif op[0] == "mul" and self.table.ops[op[2]][0] == "const":
                k = self.table.ops[op[2]][1]
                s, l = Sc(op[1]), tuple(k * x for x in l)
            elif op[0] == "div" and self.table.ops[op[2]][0] == "const":
                k = self.table.ops[op[2]][1]
                s, l = Sc(op[1]), tuple(x / k for x in l)
            else:
                return s, tuple(x + 0.0 for x in l)

    def vec_from_items(self, items) -> Affine:
        c = [0.0, 0.0, 0.0]
        terms = []
        for axis, it in enumerate(items):
            if isinstance(it, Sc):
                l = [0.0, 0.0, 0.0]
                l[axis] = 1.0
                terms.append(self.peel(it, tuple(l)))
            else:
                c[axis] = float(it)
        return self.merge_terms(Affine({}, tuple(c), terms))

    def merge_terms(self, v: Affine) -> Affine:
        merged: dict[int, list] = {}
        order = []
        for s, l in v.terms:
            key = s.sid if isinstance(s, Sc) else s
            if key in merged:
                merged[key] = [a + b for a, b in zip(merged[key], l)]
            else:
                merged[key] = list(l)
                order.append(key)
        terms = [(Sc(k), tuple(merged[k])) for k in order if any(x != 0.0 for x in merged[k])]
        lin = {r: w for r, w in v.lin.items() if w != 0.0}
        return Affine(lin, v.c, terms)

    def materialize(self, v, ctx, loc: Location) -> Affine:
        """A vector as an Affine form; Pending and General vectors become invented ghosts.

        A value becomes a node once: a `let` of a rotated point (or frame) used ten times
        reads one ghost node, not ten copies of it."""
        if isinstance(v, Affine):
            return v
        if v.node is not None:
            return vref(v.node)
        var = self.graph.invent(ctx.owner, loc)
        self.define_var(var, v, ctx, loc)
        self.graph.add(var)
        return vref(var)

    def components(self, v, ctx, loc: Location) -> tuple:
        if isinstance(v, General):
            return v.items
        memo = self.components_memo.get(id(v))
        if memo is not None and memo[0] is v:
            return memo[1]
        out = self._components(v, ctx, loc)
        self.components_memo[id(v)] = (v, out)
        return out

    def _components(self, v, ctx, loc: Location) -> tuple:
        v = self.materialize(v, ctx, loc)
        out = []
        for axis in range(3):
            acc: Item = v.c[axis]
            for ref, w in v.lin.items():
                acc = self.sop("add", acc, self.sop("mul", w, self.S("comp", ref, axis), loc), loc)
            for s, l in v.terms:
                if l[axis] != 0.0:
                    acc = self.sop("add", acc, self.sop("mul", s, l[axis], loc), loc)
            out.append(acc)
        return tuple(out)

    def vadd(self, a, b, ctx, loc, sign=1.0):
        if isinstance(a, Pending):
            a = self.materialize(a, ctx, loc)
        if isinstance(b, Pending):
            b = self.materialize(b, ctx, loc)
        if isinstance(a, Affine) and isinstance(b, Affine):
            lin = dict(a.lin)
            for r, w in b.lin.items():
                lin[r] = lin.get(r, 0.0) + sign * w
            c = tuple(x + sign * y + 0.0 for x, y in zip(a.c, b.c))
            terms = list(a.terms) + [(s, tuple(sign * x for x in l)) for s, l in b.terms]
            return self.merge_terms(Affine(lin, c, terms))
        ca, cb = self.components(a, ctx, loc), self.components(b, ctx, loc)
        op = "add" if sign > 0 else "sub"
        return General(tuple(self.sop(op, x, y, loc) for x, y in zip(ca, cb)))

    def vscale(self, k: Item, v, ctx, loc):
        if isinstance(v, Pending):
            v = self.materialize(v, ctx, loc)
        if not isinstance(k, Sc):
            k = float(k)
            if isinstance(v, Affine):
                return self.merge_terms(Affine({r: k * w for r, w in v.lin.items()},
                                               tuple(k * x + 0.0 for x in v.c),
                                               [(s, tuple(k * x for x in l)) for s, l in v.terms]))
            return General(tuple(self.sop("mul", k, x, loc) for x in v.items))
        if isinstance(v, Affine) and not v.lin:
            terms = []
            if v.c != ZERO3:
                terms.append(self.peel(k, v.c))
            for s, l in v.terms:
                terms.append(self.peel(self.sop("mul", k, s, loc), l))
            return self.merge_terms(Affine({}, ZERO3, terms))
        return General(tuple(self.sop("mul", k, x, loc) for x in self.components(v, ctx, loc)))

    def matmul(self, a: Mat, b: Mat, loc) -> Mat:
        out = []
        for i in range(3):
            for j in range(3):
                acc: Item = 0.0
                for k in range(3):
                    acc = self.sop("add", acc, self.sop("mul", a.items[3 * i + k],
                                                        b.items[3 * k + j], loc), loc)
                out.append(acc)
        return Mat(tuple(out), rotation=a.rotation and b.rotation)

    def vec_or_general(self, items):
        if all(not isinstance(x, Sc) for x in items):
            return vconst(items)
        return General(tuple(items))

    def dot_items(self, u, w, loc):
        acc: Item = 0.0
        for x, y in zip(u, w):
            acc = self.sop("add", acc, self.sop("mul", x, y, loc), loc)
        return acc

    def dep_of(self, v, ctx, loc):
        """The raw dependency (kind, fields) that computes vector value v."""
        if isinstance(v, Pending):
            p = self.materialize(v.p, ctx, loc)
            ref = p.plain_ref()
            if ref is None:
                ref = self.materialize_affine(p, ctx, loc)
            return (v.kind, v.fields, ref)
        if isinstance(v, General):
            return ("expr", {"v": v.items}, None)
        v = self.merge_terms(v)
        if not v.lin and not v.terms:
            return ("fixed", v.c, None)
        if not v.terms:
            return ("linear", {"terms": list(v.lin.items()), "c": v.c}, None)
        return ("add_vector", {"terms": list(v.lin.items()), "c": v.c, "vectors": v.terms},
                None)

    def materialize_affine(self, p: Affine, ctx, loc):
        if p.node is not None:
            return p.node
        var = self.graph.invent(ctx.owner, loc)
        var.dep = self.dep_of(p, ctx, loc)
        self.graph.add(var)
        p.node = var
        return var

    def define_var(self, var: NodeVar, v, ctx, loc):
        if isinstance(v, FrameV):
            raise error(loc, "a node needs a vec3, but this is a frame (declare it with "
                                "'frame NAME = ...')")
        if not is_vec(v):
            raise error(loc, f"a node needs a vec3, but this is {a_type(v)}")
        if isinstance(v, (Pending, General)):
            if v.node is not None:
                # Already computed by another node: this one copies it.
                var.dep = ("linear", {"terms": [(v.node, 1.0)], "c": ZERO3}, None)
            else:
                var.dep = self.dep_of(v, ctx, loc)
                v.node = var
        else:
            var.dep = self.dep_of(v, ctx, loc)
        var.loc = loc

    def describe_dependence(self, v: Sc) -> str:
        params, nodes = set(), False
        stack, seen = [v.sid], set()
        while stack:
            sid = stack.pop()
            if sid in seen:
                continue
            seen.add(sid)
            op = self.table.ops[sid]
            if op[0] == "param":
                params.add(op[1])
            elif op[0] == "comp":
                nodes = True
            elif op[0] != "const":
                stack.extend(op[1:])
        if params:
            ps = sorted(params)
            p = self.params[ps[0]]
            return f"the {p.kind} parameter '{p.name}'"
        if nodes:
            return "node positions"
        return "run-time values"


def exact_quarter_turn(a: float):
    """k mod 4 when the angle a is the double nearest to k * pi / 2 (within a few ulps,
    k != 0; for k == 0 only a == 0 itself), else None: sin and cos of such an angle are
    0 and +-1 exactly at compile time, so `rotate_x(pi / 2)` turns one axis exactly into
    another."""
    half_pi = math.pi / 2
    k = round(a / half_pi)
    if k == 0:
        return 0 if a == 0.0 else None
    if abs(k) > 1 << 20 or abs(a - k * half_pi) > 4 * math.ulp(a):
        return None
    return k % 4


class _ConstAlgebra:
    """The kinds' formulas (deps.py) on compile-time numbers, folded as the language
    folds them: an error where a value is not a finite real number."""

    def __init__(self, alg: "Algebra", loc: Location):
        self.alg, self.loc = alg, loc

    @staticmethod
    def const(x):
        return float(x)

    def add(self, a, b): return self.alg.const_binop("add", a, b, self.loc)
    def sub(self, a, b): return self.alg.const_binop("sub", a, b, self.loc)
    def mul(self, a, b): return self.alg.const_binop("mul", a, b, self.loc)
    def div(self, a, b): return self.alg.const_binop("div", a, b, self.loc)
    def neg(self, a): return -a + 0.0
    def sqrt(self, a): return self.alg.const_func("sqrt", a, self.loc)
    def sin(self, a): return self.alg.const_func("sin", a, self.loc)
    def cos(self, a): return self.alg.const_func("cos", a, self.loc)

    @staticmethod
    def is_constant(a) -> bool:
        return True

    def singular(self, a, message: str) -> None:
        if a == 0.0:
            raise error(self.loc, f"this maps a constant point, but {message}")
