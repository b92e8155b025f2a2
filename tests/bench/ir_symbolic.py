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
        elif op == "neg":
            v = -scalar(s[1])
        elif op in ("add", "sub", "mul", "div", "pow", "mod", "min", "max", "atan2"):
            a, b = scalar(s[1]), scalar(s[2])
            if op == "add":
                v = _add(a, b)
            elif op == "sub":
                v = _sub(a, b)
            elif op == "mul":
                v = _mul(a, b)
            elif op == "div":
                v = a / b
            elif op == "pow":
                v = ops.pow(a, b)
            elif op == "mod":
                v = ops.fmod(a, b)
            elif op == "min":
                v = ops.fmin(a, b)
            elif op == "max":
                v = ops.fmax(a, b)
            else:
                v = ops.atan2(a, b)
        elif op == "abs":
            v = ops.fabs(scalar(s[1]))
        else:
            v = getattr(ops, op)(scalar(s[1]))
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
