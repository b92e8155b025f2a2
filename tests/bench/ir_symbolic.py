"""The positions of a model's normal nodes as expressions of q, built from the IR
(spec/ir.md) over any algebra: CasADi's SX, SymForce's symbols, or plain floats.

This is what a user of a symbolic package writes to get the model into it: a walk over
the DAG that turns every scalar and every dependency into the package's expressions.
The Jacobian is then the package's own business (its `jacobian`), not ours.
"""
import math
import os
import sys

# dagc/deps.py is plain Python: the benchmark's own venv reads it from the checkout.
sys.path.insert(0, os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(
    __file__)))))
from dagc import deps  # noqa: E402


class FloatOps:
    """The algebra of plain floats (for checking the walk itself)."""

    sin, cos, tan = math.sin, math.cos, math.tan
    asin, acos, atan = math.asin, math.acos, math.atan
    exp, log, sqrt, fabs = math.exp, math.log, math.sqrt, math.fabs
    atan2, fmod, pow = math.atan2, math.fmod, math.pow
    fmin, fmax = min, max

    @staticmethod
    def const(v):
        return float(v)


def _is_num(x, v):
    return isinstance(x, (int, float)) and x == v


def _mul(a, b):
    # A user would not write 1.0 * x or 0 * x; keep the packages' graphs as lean as ours.
    if _is_num(a, 1.0):
        return b
    if _is_num(b, 1.0):
        return a
    if _is_num(a, 0.0) or _is_num(b, 0.0):
        return 0.0
    return a * b


def _add(a, b):
    if _is_num(a, 0.0):
        return b
    if _is_num(b, 0.0):
        return a
    return a + b


def _sub(a, b):
    if _is_num(b, 0.0):
        return a
    if _is_num(a, 0.0):
        return -b
    return a - b


class _Algebra:
    """The arithmetic of the kinds' formulas over a package's expressions, without the
    multiplications by 0 and 1 that a user would not write."""

    def __init__(self, ops):
        self.ops = ops
        self.add, self.sub, self.mul = _add, _sub, _mul

    def const(self, v):
        return float(v)

    @staticmethod
    def div(a, b):
        return a / b

    @staticmethod
    def neg(a):
        return -a

    def sqrt(self, a):
        return self.ops.sqrt(a)

    def sin(self, a):
        return self.ops.sin(a)

    def cos(self, a):
        return self.ops.cos(a)

    @staticmethod
    def is_constant(a):
        return False

    @staticmethod
    def singular(a, message):
        pass         # the package's expressions go to NaN, as the C++ does


BINARY = ("add", "sub", "mul", "div", "pow", "mod", "min", "max", "atan2")


def _apply(op, args, ops):
    """The scalar operation `op` (spec/ir.md) on its operands' values."""
    if op == "neg":
        return -args[0]
    if op in BINARY:
        a, b = args
        if op == "add":
            return _add(a, b)
        if op == "sub":
            return _sub(a, b)
        if op == "mul":
            return _mul(a, b)
        if op == "div":
            return a / b
        if op == "pow":
            return ops.pow(a, b)
        if op == "mod":
            return ops.fmod(a, b)
        if op == "min":
            return ops.fmin(a, b)
        if op == "max":
            return ops.fmax(a, b)
        return ops.atan2(a, b)
    if op == "abs":
        return ops.fabs(args[0])
    return getattr(ops, op)(args[0])


def _operands(s):
    """The scalar operands of scalar item s (not const, param, comp)."""
    return [s[1], s[2]] if s[0] in BINARY else [s[1]]


def build_positions(ir, q, ops):
    """Returns [x0, y0, z0, x1, ...] for ir["outputs"], as expressions of the list q."""
    sys.setrecursionlimit(max(sys.getrecursionlimit(), 100000))
    scalars = ir["scalars"]
    nodes = ir["nodes"]
    svals = [None] * len(scalars)
    nvals = [None] * len(nodes)

    def scalar(i):
        v = svals[i]
        if v is not None:
            return v
        s = scalars[i]
        op = s[0]
        if op == "const":
            v = ops.const(s[1])
        elif op == "param":
            v = q[s[1]]
        elif op == "comp":
            v = node(s[1])[s[2]]
        else:
            v = _apply(op, [scalar(j) for j in _operands(s)], ops)
        svals[i] = v
        return v

    algebra = _Algebra(ops)

    def node(i):
        v = nvals[i]
        if v is not None:
            return v
        # The kind's formula (dagc/deps.py), on the package's expressions.
        spec = deps.kind(nodes[i]["dep"]["kind"])
        node_ops, scalar_ops, numbers = spec.split(spec.from_json(nodes[i]["dep"]))
        o = spec.view([node(n) for n in node_ops], [scalar(s) for s in scalar_ops],
                      [float(x) for x in numbers])
        v = nvals[i] = spec.position(algebra, o)
        return v

    out = []
    for n in ir["outputs"]:
        out.extend(node(n))
    return out


def _sum(terms):
    out = terms[0]
    for t in terms[1:]:
        out = _add(out, t)
    return out


def build_positions_and_jacobian(ir, q, ops, symbols, jacobian, subs, add_all=_sum,
                                 progress=None):
    """The positions as build_positions does, and their Jacobian by the chain rule over
    the DAG instead of by differentiating the flattened positions: every scalar
    operation and every node's formula is written in fresh symbols for its operands
    (`symbols(n)`: n new symbols), differentiated there by the package
    (`jacobian(exprs, syms)`: rows of d expr / d sym) and evaluated at the operands
    (`subs(expr, {sym: value})`), and a derivative's terms summed in one go
    (`add_all(terms)`: summed one by one, a package's sums are rebuilt at every term);
    each item's derivatives with respect to q are then
    sum_k d item / d operand_k * d operand_k / d q, built once per item and shared by
    everything above it (forward mode; common subexpressions per frame and per node,
    never a tree expanded from the root).

    Returns (positions, rows): positions as build_positions, rows[3 * k + axis] a dict
    {parameter index: expression} of output k's non-zero derivatives. `progress(done,
    total)` is called after each node."""
    sys.setrecursionlimit(max(sys.getrecursionlimit(), 100000))
    scalars = ir["scalars"]
    nodes = ir["nodes"]
    svals, sders = [None] * len(scalars), [None] * len(scalars)
    nvals, nders = [None] * len(nodes), [None] * len(nodes)
    local = {}  # op -> (syms, d op / d sym per operand): each rule differentiated once
    done = [0]
    algebra = _Algebra(ops)

    def zero(e):
        try:
            return e == 0
        except TypeError:
            return False

    def chain(row, operand_ders):
        """sum_k row[k] * operand_ders[k] (dicts by parameter)."""
        terms = {}
        for lk, od in zip(row, operand_ders):
            if zero(lk):
                continue
            for p, e in od.items():
                terms.setdefault(p, []).append(_mul(lk, e))
        return {p: t[0] if len(t) == 1 else add_all(t) for p, t in terms.items()}

    def scalar(i):
        if svals[i] is not None:
            return svals[i], sders[i]
        s = scalars[i]
        op = s[0]
        if op == "const":
            v, d = ops.const(s[1]), {}
        elif op == "param":
            v, d = q[s[1]], {s[1]: 1.0}
        elif op == "comp":
            pv, pd = node(s[1])
            v, d = pv[s[2]], pd[s[2]]
        else:
            args = [scalar(j) for j in _operands(s)]
            vals = [a[0] for a in args]
            v = _apply(op, vals, ops)
            if op not in local:
                syms = symbols(len(vals))
                local[op] = (syms, jacobian([_apply(op, syms, ops)], syms)[0])
            syms, row = local[op]
            at = dict(zip(syms, vals))
            d = chain([subs(e, at) for e in row], [a[1] for a in args])
        svals[i], sders[i] = v, d
        return v, d

    def node(i):
        if nvals[i] is not None:
            return nvals[i], nders[i]
        spec = deps.kind(nodes[i]["dep"]["kind"])
        node_ops, scalar_ops, numbers = spec.split(spec.from_json(nodes[i]["dep"]))
        numbers = [float(x) for x in numbers]
        nargs = [node(n) for n in node_ops]
        sargs = [scalar(j) for j in scalar_ops]
        v = spec.position(algebra, spec.view([a[0] for a in nargs], [a[0] for a in sargs],
                                             numbers))
        syms = symbols(3 * len(nargs) + len(sargs))
        nsyms = [syms[3 * k:3 * k + 3] for k in range(len(nargs))]
        ssyms = syms[3 * len(nargs):]
        f = spec.position(algebra, spec.view(nsyms, ssyms, numbers))
        rows = jacobian(list(f), syms)
        at = {}
        for k, a in enumerate(nargs):
            at.update(zip(nsyms[k], a[0]))
        at.update(zip(ssyms, [a[0] for a in sargs]))
        operand_ders = [a[1][c] for a in nargs for c in range(3)] + [a[1] for a in sargs]
        d = [chain([subs(e, at) for e in row], operand_ders) for row in rows]
        nvals[i], nders[i] = v, d
        done[0] += 1
        if progress:
            progress(done[0], len(nodes))
        return v, d

    positions, out = [], []
    for n in ir["outputs"]:
        v, d = node(n)
        positions.extend(v)
        out.extend(d)
    return positions, out
