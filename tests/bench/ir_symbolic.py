"""The positions of a model's normal nodes as expressions of q, built from the IR
(spec/ir.md) over any algebra: CasADi's SX, SymForce's symbols, or plain floats.

This is what a user of a symbolic package writes to get the model into it: a walk over
the DAG that turns every scalar and every dependency into the package's expressions.
The Jacobian is then the package's own business (its `jacobian`), not ours.
"""
import math
import sys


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


def _sum(items):
    total = 0.0
    for x in items:
        total = _add(total, x)
    return total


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

    def vec(idx):
        return [scalar(k) for k in idx]

    def node(i):
        v = nvals[i]
        if v is not None:
            return v
        d = nodes[i]["dep"]
        kind = d["kind"]
        if kind == "fixed":
            v = [ops.const(c) for c in d["c"]]
        elif kind in ("linear", "add_vector"):
            v = []
            for a in range(3):
                parts = [_mul(w, node(n)[a]) for w, n in d["terms"]]
                if d["c"][a] != 0.0:
                    parts.append(ops.const(d["c"][a]))
                for s, l in d.get("vectors", []):
                    if l[a] != 0.0:
                        parts.append(_mul(scalar(s), ops.const(l[a])))
                v.append(_sum(parts))
        elif kind == "rotate":
            p = node(d["p"])
            k = vec(d["axis"])
            c = vec(d["center"])
            ang = scalar(d["angle"])
            norm = ops.sqrt(_sum(_mul(x, x) for x in k))
            k = [x / norm for x in k]
            vv = [_sub(p[a], c[a]) for a in range(3)]
            ca, sa = ops.cos(ang), ops.sin(ang)
            kxv = [_sub(_mul(k[1], vv[2]), _mul(k[2], vv[1])),
                   _sub(_mul(k[2], vv[0]), _mul(k[0], vv[2])),
                   _sub(_mul(k[0], vv[1]), _mul(k[1], vv[0]))]
            kdv = _sum(_mul(k[a], vv[a]) for a in range(3))
            omc = _sub(1.0, ca)
            v = [_sum([c[a], _mul(vv[a], ca), _mul(kxv[a], sa), _mul(_mul(k[a], kdv), omc)])
                 for a in range(3)]
        elif kind in ("transform", "affine"):
            p = node(d["p"])
            m = vec(d["R"] if kind == "transform" else d["M"])
            t = vec(d["t"])
            v = [_sum([_mul(m[3 * r], p[0]), _mul(m[3 * r + 1], p[1]), _mul(m[3 * r + 2], p[2]), t[r]])
                 for r in range(3)]
        elif kind == "scale":
            p = node(d["p"])
            s = scalar(d["s"])
            c = vec(d["center"])
            v = [_add(c[a], _mul(s, _sub(p[a], c[a]))) for a in range(3)]
        elif kind == "expr":
            v = vec(d["v"])
        else:
            raise ValueError(f"unknown dependency kind {kind!r} at node {i}")
        nvals[i] = v
        return v

    out = []
    for n in ir["outputs"]:
        out.extend(node(n))
    return out
