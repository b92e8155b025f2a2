"""Scalar SSA graphs: hash-consed values with constant folding and simplification.

A `Graph` holds scalar values in static single assignment form. A value is an int; its
operation and operands are `g.ops[v]` and `g.args[v]`, and every operand is a smaller
int, so value order is a topological order. Leaves:

- ``const``  a number (args: (float,)),
- ``param``  q[i] (args: (i,)),
- ``tab``    a per-iteration constant of a loop: column `col` of the loop's table,
- ``inv``    a loop body's reference to a value of the enclosing (flat) graph,
- ``load``   an entry of a stored node: (("scratch", root, k),) in flat code,
             (("ext", slot, k),) inside a loop body (the slot's node varies per iteration).

Every value carries a *stage*: 0 for constants and tables, 1 when it depends on static
parameters only, 2 when it depends on a global or local parameter. Staging splits a kernel
at the static -> dynamic boundary (kernels.py, `Mode`).

Construction folds constants (`x*1`, `x+0`, `x*0`, `-(-x)`, all-constant operands), puts
the operands of `add`/`mul` in a canonical order and hash-conses (op, operands), so equal
expressions are one value (common subexpression elimination across the whole model).
Each of these can be switched off, which is how the unoptimised operation counts of
`dagc stats` are measured. `Dual` carries a value with its sparse derivatives: forward-mode
differentiation where a missing parameter means a structural zero.
"""

from __future__ import annotations

import math
from collections import Counter
from typing import Optional

import numpy as np

STAGE_CONST, STAGE_STATIC, STAGE_DYNAMIC = 0, 1, 2
STAGE_OF_KIND = {"static": STAGE_STATIC, "global": STAGE_DYNAMIC, "local": STAGE_DYNAMIC}

LEAVES = ("const", "param", "tab", "inv", "load")
COMMUTATIVE = ("add", "mul")

# Operations beyond spec/ir.md's scalars, used by derivatives:
#   sign(a)            -1, 0 or 1 (derivative of abs)
#   trunc(a)           truncation toward zero (derivative of mod)
#   selle(a, b, x, y)  a <= b ? x : y (derivative of min; ties pick a)
#   selge(a, b, x, y)  a >= b ? x : y (derivative of max)
ARITY = {
    "neg": 1, "sin": 1, "cos": 1, "tan": 1, "asin": 1, "acos": 1, "atan": 1, "exp": 1,
    "log": 1, "sqrt": 1, "abs": 1, "sign": 1, "trunc": 1,
    "add": 2, "sub": 2, "mul": 2, "div": 2, "pow": 2, "mod": 2, "min": 2, "max": 2,
    "atan2": 2, "selle": 4, "selge": 4,
}


def _sign(a: float) -> float:
    return 1.0 if a > 0 else (-1.0 if a < 0 else 0.0)


# Exact scalar semantics, shared by folding and the pure-Python evaluator of tests. They
# follow C's <cmath> (min/max as std::min/std::max: ties give the first operand).
SCALAR_FN = {
    "neg": lambda a: -a, "sin": math.sin, "cos": math.cos, "tan": math.tan,
    "asin": math.asin, "acos": math.acos, "atan": math.atan, "exp": math.exp,
    "log": math.log, "sqrt": math.sqrt, "abs": abs, "sign": _sign,
    "trunc": lambda a: float(math.trunc(a)),
    "add": lambda a, b: a + b, "sub": lambda a, b: a - b, "mul": lambda a, b: a * b,
    "div": lambda a, b: a / b, "pow": math.pow, "mod": math.fmod,
    "min": lambda a, b: b if b < a else a, "max": lambda a, b: b if a < b else a,
    "atan2": math.atan2,
    "selle": lambda a, b, x, y: x if a <= b else y,
    "selge": lambda a, b, x, y: x if a >= b else y,
}

# Operations whose IEEE results numpy computes exactly like C (so folding them over a
# whole table column stays machine-independent); the others fold element by element
# through `math`, which is the platform's libm like the generated code's.
_NUMPY_EXACT = {
    "neg": np.negative, "add": np.add, "sub": np.subtract, "mul": np.multiply,
    "div": np.divide, "sqrt": np.sqrt, "abs": np.abs, "sign": np.sign, "trunc": np.trunc,
    "mod": np.fmod,
    "min": lambda a, b: np.where(b < a, b, a), "max": lambda a, b: np.where(a < b, b, a),
    "selle": lambda a, b, x, y: np.where(a <= b, x, y),
    "selge": lambda a, b, x, y: np.where(a >= b, x, y),
}


def fold_scalar(op: str, vals) -> Optional[float]:
    """The value of `op` on constant operands, or None when it is not a finite number."""
    try:
        r = SCALAR_FN[op](*vals)
    except (ValueError, ZeroDivisionError, OverflowError):
        return None
    r = float(r)
    return r if math.isfinite(r) else None


def fold_column(op: str, cols: list) -> Optional[np.ndarray]:
    """`op` applied row-wise to equal-length float64 columns; None if any row is not finite."""
    fn = _NUMPY_EXACT.get(op)
    if fn is not None:
        with np.errstate(all="ignore"):
            r = np.asarray(fn(*cols), dtype=np.float64)
        return r if bool(np.all(np.isfinite(r))) else None
    out = np.empty(len(cols[0]), dtype=np.float64)
    for i, row in enumerate(zip(*[c.tolist() for c in cols])):
        v = fold_scalar(op, row)
        if v is None:
            return None
        out[i] = v
    return out


class Graph:
    """A hash-consed SSA graph of scalar values. See the module docstring."""

    def __init__(self, param_stage=(), fold: bool = True, cse: bool = True,
                 rows: int = 0):
        self.ops: list[str] = []
        self.args: list[tuple] = []
        self.stage: list[int] = []
        self.index: dict = {}
        self.param_stage = tuple(param_stage)
        self.fold = fold
        self.cse = cse
        self.report = Counter()      # folded, simplified, cse hits, created
        # Loop bodies: per-iteration constant columns (`rows` iterations each).
        self.rows = rows
        self.columns: list[np.ndarray] = []
        self._column_index: dict = {}
        self.hint: dict[int, str] = {}      # value -> readable name hint
        self.outer: Optional["Graph"] = None  # a loop body's enclosing (flat) graph
        self.origin: dict[int, int] = {}    # value -> the IR node whose lowering made it
        self.current_origin = -1

    # -- leaves -----------------------------------------------------------------
    def _new(self, op: str, args: tuple, stage: int, key=None) -> int:
        v = len(self.ops)
        self.ops.append(op)
        self.args.append(args)
        self.stage.append(stage)
        if key is not None:
            self.index[key] = v
        self.origin[v] = self.current_origin
        if op not in LEAVES:
            self.report["created"] += 1
        return v

    def _leaf(self, op: str, args: tuple, stage: int) -> int:
        key = (op, args)
        v = self.index.get(key)
        if v is None:
            v = self._new(op, args, stage, key)
        return v

    def const(self, value: float) -> int:
        # Zeros are unsigned: -0.0 is the constant 0.0 (x * 0 folds to 0 as well), so a
        # zero never has two names and never reaches the C++ as -0.0.
        return self._leaf("const", (float(value) + 0.0,), STAGE_CONST)

    def param(self, i: int) -> int:
        return self._leaf("param", (i,), self.param_stage[i])

    def inv(self, outer: int, stage: int) -> int:
        return self._leaf("inv", (outer,), stage)

    def load(self, key: tuple, stage: int) -> int:
        return self._leaf("load", (key,), stage)

    def table(self, column) -> int:
        """A per-iteration constant; a column whose rows all agree is just a constant."""
        col = np.asarray(column, dtype=np.float64) + 0.0     # unsigned zeros, as const()
        first = float(col[0])
        if bool(np.all(col == first)):
            return self.const(first)
        key = col.tobytes()
        v = self._column_index.get(key)
        if v is None:
            self.columns.append(col)
            v = self._new("tab", (len(self.columns) - 1,), STAGE_CONST)
            self._column_index[key] = v
        return v

    # -- queries ----------------------------------------------------------------
    def is_const(self, v: int, value: Optional[float] = None) -> bool:
        if self.ops[v] != "const":
            return False
        return value is None or self.args[v][0] == value

    def value(self, v: int) -> float:
        return self.args[v][0]

    def column(self, v: int) -> np.ndarray:
        """Rows of a stage-0 leaf (a constant repeated, or a table column)."""
        if self.ops[v] == "const":
            return np.full(self.rows, self.args[v][0], dtype=np.float64)
        return self.columns[self.args[v][0]]

    # -- operations ---------------------------------------------------------------
    def op(self, name: str, *a: int) -> int:
        if self.outer is not None and all(self.ops[x] in ("inv", "const") for x in a) \
                and any(self.ops[x] == "inv" for x in a):
            # Loop-invariant: computed once, before the loop, in the enclosing graph.
            outer = self.outer
            r = outer.op(name, *[self.args[x][0] if self.ops[x] == "inv"
                                 else outer.const(self.args[x][0]) for x in a])
            self.report["hoisted"] += 1
            if outer.ops[r] == "const":
                return self.const(outer.args[r][0])
            return self.inv(r, outer.stage[r])
        if self.fold:
            r = self._simplify(name, a)
            if r is not None:
                return r
        if name in COMMUTATIVE and a[0] > a[1]:
            a = (a[1], a[0])
        key = (name, a)
        if self.cse:
            v = self.index.get(key)
            if v is not None:
                self.report["cse"] += 1
                return v
        return self._new(name, a, max(self.stage[x] for x in a), key if self.cse else None)

    def _simplify(self, name: str, a: tuple) -> Optional[int]:
        ops = self.ops
        if all(ops[x] == "const" for x in a):
            r = fold_scalar(name, [self.args[x][0] for x in a])
            if r is not None:
                self.report["folded"] += 1
                return self.const(r)
            return None
        if self.rows and all(ops[x] in ("const", "tab") for x in a):
            col = fold_column(name, [self.column(x) for x in a])
            if col is not None:
                self.report["folded"] += 1
                return self.table(col)
            return None
        r = self._rewrite(name, a)
        if r is not None:
            self.report["simplified"] += 1
        return r

    def _rewrite(self, name: str, a: tuple) -> Optional[int]:
        """Algebraic identities that hold exactly for finite operands."""
        c = self.is_const
        ops, args = self.ops, self.args
        if name == "neg":
            (x,) = a
            if ops[x] == "neg":
                return args[x][0]
            if ops[x] == "sub":
                return self.op("sub", args[x][1], args[x][0])
            return None
        if len(a) == 1:
            return None
        if name in ("selle", "selge"):
            return a[2] if a[2] == a[3] else None
        x, y = a[0], a[1]
        if name == "add":
            if c(x, 0.0):
                return y
            if c(y, 0.0):
                return x
            if ops[y] == "const" and args[y][0] < 0:
                return self.op("sub", x, self.const(-args[y][0]))
            if ops[x] == "const" and args[x][0] < 0:
                return self.op("sub", y, self.const(-args[x][0]))
            if ops[y] == "neg":
                return self.op("sub", x, args[y][0])
            if ops[x] == "neg":
                return self.op("sub", y, args[x][0])
        elif name == "sub":
            if c(y, 0.0):
                return x
            if c(x, 0.0):
                return self.op("neg", y)
            if x == y:
                return self.const(0.0)
            if ops[y] == "const" and args[y][0] < 0:
                return self.op("add", x, self.const(-args[y][0]))
            if ops[y] == "neg":
                return self.op("add", x, args[y][0])
            if ops[x] == "neg":
                return self.neg(self.op("add", args[x][0], y))
        elif name == "mul":
            for u, w in ((x, y), (y, x)):
                if c(u, 1.0):
                    return w
                if c(u, 0.0):
                    return self.const(0.0)
                if c(u, -1.0):
                    return self.op("neg", w)
            if ops[x] == "neg" and ops[y] == "neg":
                return self.op("mul", args[x][0], args[y][0])
            for u, w in ((x, y), (y, x)):
                if ops[u] == "neg" and ops[w] == "const":
                    return self.op("mul", args[u][0], self.const(-args[w][0]))
            # (-a) * b is exactly -(a * b): the sign moves outwards, where a sum, a
            # difference or another negation absorbs it.
            for u, w in ((x, y), (y, x)):
                if ops[u] == "neg":
                    return self.neg(self.op("mul", args[u][0], w))
        elif name == "div":
            if ops[x] == "neg":
                return self.neg(self.op("div", args[x][0], y))
            if ops[y] == "neg":
                return self.neg(self.op("div", x, args[y][0]))
            if c(y, 1.0):
                return x
            if c(y, -1.0):
                return self.op("neg", x)
            if c(x, 0.0):
                return self.const(0.0)
        elif name == "pow":
            if c(y, 1.0):
                return x
            if c(y, 0.0):
                return self.const(1.0)
            if c(y, 2.0):
                return self.op("mul", x, x)
            if c(y, 0.5):
                return self.op("sqrt", x)
            if c(y, -1.0):
                return self.op("div", self.const(1.0), x)
        elif name in ("min", "max"):
            if x == y:
                return x
        return None

    # convenience
    def add(self, a, b): return self.op("add", a, b)
    def sub(self, a, b): return self.op("sub", a, b)
    def mul(self, a, b): return self.op("mul", a, b)
    def div(self, a, b): return self.op("div", a, b)
    def neg(self, a): return self.op("neg", a)

    def set_hint(self, v: int, name: str) -> None:
        if self.outer is not None and self.ops[v] == "inv":
            self.outer.set_hint(self.args[v][0], name)     # named where it is computed
        elif v not in self.hint and self.ops[v] not in ("const", "param", "inv", "tab"):
            self.hint[v] = name


class Dual:
    """A value and its non-zero partial derivatives {parameter index: value}."""

    __slots__ = ("v", "d")

    def __init__(self, v: int, d: Optional[dict] = None):
        self.v = v
        self.d = d if d is not None else {}

    def __repr__(self) -> str:  # pragma: no cover - debugging aid
        return f"Dual({self.v}, {self.d})"


def _clean(g: Graph, d: dict) -> dict:
    """Drops derivatives that folded to zero; keys in parameter order."""
    return {p: v for p, v in sorted(d.items()) if not g.is_const(v, 0.0)}


def _scale(g: Graph, d: dict, s: int) -> dict:
    return _clean(g, {p: g.mul(s, v) for p, v in d.items()})


def _combine(g: Graph, da: dict, sa: Optional[int], db: dict, sb: Optional[int],
             sub: bool = False) -> dict:
    """sa*da + sb*db (or minus), a factor None meaning 1."""
    out = {}
    for p in sorted(set(da) | set(db)):
        terms = []
        if p in da:
            terms.append(da[p] if sa is None else g.mul(sa, da[p]))
        if p in db:
            tb = db[p] if sb is None else g.mul(sb, db[p])
            terms.append(tb if p in da or not sub else g.neg(tb))
        if len(terms) == 2:
            out[p] = g.sub(terms[0], terms[1]) if sub else g.add(terms[0], terms[1])
        else:
            out[p] = terms[0]
    return _clean(g, out)


def dconst(g: Graph, value: float) -> Dual:
    return Dual(g.const(value))


def dparam(g: Graph, i: int) -> Dual:
    return Dual(g.param(i), {i: g.const(1.0)})


def dual_op(g: Graph, name: str, xs: list) -> Dual:
    """`name` applied to Duals, with its derivative by the chain rule (spec/ir.md)."""
    if name == "add":
        a, b = xs
        return Dual(g.add(a.v, b.v), _combine(g, a.d, None, b.d, None))
    if name == "sub":
        a, b = xs
        return Dual(g.sub(a.v, b.v), _combine(g, a.d, None, b.d, None, sub=True))
    if name == "mul":
        a, b = xs
        return Dual(g.mul(a.v, b.v), _combine(g, a.d, b.v, b.d, a.v))
    if name == "neg":
        (a,) = xs
        return Dual(g.neg(a.v), _clean(g, {p: g.neg(v) for p, v in a.d.items()}))
    if name == "div":
        a, b = xs
        v = g.div(a.v, b.v)
        if not b.d:
            return Dual(v, _clean(g, {p: g.div(x, b.v) for p, x in a.d.items()}))
        # d(a/b) = (da - (a/b) db) / b
        inv_b = g.div(g.const(1.0), b.v)
        num = _combine(g, a.d, None, b.d, v, sub=True)
        return Dual(v, _scale(g, num, inv_b))
    if name in ("sin", "cos", "tan", "asin", "acos", "atan", "exp", "log", "sqrt", "abs"):
        (a,) = xs
        v = g.op(name, a.v)
        if not a.d:
            return Dual(v)
        if name == "sin":
            f = g.op("cos", a.v)
        elif name == "cos":
            f = g.neg(g.op("sin", a.v))
        elif name == "tan":
            f = g.add(g.const(1.0), g.mul(v, v))
        elif name in ("asin", "acos"):
            f = g.div(g.const(1.0 if name == "asin" else -1.0),
                      g.op("sqrt", g.sub(g.const(1.0), g.mul(a.v, a.v))))
        elif name == "atan":
            f = g.div(g.const(1.0), g.add(g.const(1.0), g.mul(a.v, a.v)))
        elif name == "exp":
            f = v
        elif name == "log":
            f = g.div(g.const(1.0), a.v)
        elif name == "sqrt":
            f = g.div(g.const(0.5), v)
        else:  # abs
            f = g.op("sign", a.v)
        return Dual(v, _scale(g, a.d, f))
    if name == "pow":
        a, b = xs
        v = g.op("pow", a.v, b.v)
        da = {}
        if a.d:
            if g.is_const(b.v):
                f = g.mul(b.v, g.op("pow", a.v, g.const(g.value(b.v) - 1.0)))
            else:
                f = g.mul(b.v, g.op("pow", a.v, g.sub(b.v, g.const(1.0))))
            da = a.d
        else:
            f = None
        if b.d:
            fb = g.mul(v, g.op("log", a.v))
            return Dual(v, _combine(g, da, f, b.d, fb))
        return Dual(v, _scale(g, da, f) if da else {})
    if name == "mod":
        a, b = xs
        v = g.op("mod", a.v, b.v)
        if not b.d:
            return Dual(v, dict(a.d))
        t = g.op("trunc", g.div(a.v, b.v))
        return Dual(v, _combine(g, a.d, None, b.d, t, sub=True))
    if name in ("min", "max"):
        a, b = xs
        v = g.op(name, a.v, b.v)
        sel = "selle" if name == "min" else "selge"
        zero = g.const(0.0)
        d = {}
        for p in sorted(set(a.d) | set(b.d)):
            d[p] = g.op(sel, a.v, b.v, a.d.get(p, zero), b.d.get(p, zero))
        return Dual(v, _clean(g, d))
    if name == "atan2":
        a, b = xs
        v = g.op("atan2", a.v, b.v)
        if not a.d and not b.d:
            return Dual(v)
        # d atan2(a, b) = (b da - a db) / (a^2 + b^2)
        r = g.div(g.const(1.0), g.add(g.mul(a.v, a.v), g.mul(b.v, b.v)))
        num = _combine(g, a.d, b.v, b.d, a.v, sub=True)
        return Dual(v, _scale(g, num, r))
    raise ValueError(f"unknown scalar operation {name!r}")


def dadd(g, a, b): return dual_op(g, "add", [a, b])
def dsub(g, a, b): return dual_op(g, "sub", [a, b])
def dmul(g, a, b): return dual_op(g, "mul", [a, b])
def dneg(g, a): return dual_op(g, "neg", [a])


def dsum(g: Graph, xs: list) -> Dual:
    acc = xs[0]
    for x in xs[1:]:
        acc = dadd(g, acc, x)
    return acc


def evaluate_graph(g: Graph, q, leaves=None) -> list:
    """Every value of `g` as a float (a test oracle). `leaves(v)` supplies non-const,
    non-param leaves."""
    out = [0.0] * len(g.ops)
    for v, (op, args) in enumerate(zip(g.ops, g.args)):
        if op == "const":
            out[v] = args[0]
        elif op == "param":
            out[v] = float(q[args[0]])
        elif op in LEAVES:
            out[v] = leaves(v)
        else:
            vals = [out[x] for x in args]
            try:
                out[v] = float(SCALAR_FN[op](*vals))
            except (ValueError, ZeroDivisionError, OverflowError):
                out[v] = math.nan
    return out
