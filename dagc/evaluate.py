"""The reference evaluator: positions and the full Jacobian straight from the IR.

Forward mode through the DAG: every scalar carries its value and its gradient with respect
to q, every node its position and 3 x P Jacobian, and each dependency applies its own
formula to those (the chain rule). Deliberately simple — it is the oracle that the
generated C++ and the runtime's interpreter are checked against, not a fast path.
"""

from __future__ import annotations

import math
import os
from typing import Optional, Sequence

import numpy as np

from . import deps, ir
from .diagnostics import DagError, Diagnostic, Location


class D:
    """A dual number: value and gradient over the parameter vector."""
    __slots__ = ("v", "g")

    def __init__(self, v: float, g: np.ndarray):
        self.v = v
        self.g = g

    def __add__(self, o):
        return D(self.v + o.v, self.g + o.g)

    def __sub__(self, o):
        return D(self.v - o.v, self.g - o.g)

    def __mul__(self, o):
        return D(self.v * o.v, self.g * o.v + o.g * self.v)

    def __truediv__(self, o):
        return D(self.v / o.v, (self.g * o.v - o.g * self.v) / (o.v * o.v))

    def __neg__(self):
        return D(-self.v, -self.g)

    def scale(self, k: float):
        return D(self.v * k, self.g * k)


def _fn(op: str, a: D) -> D:
    x = a.v
    if op == "neg":
        return -a
    if op == "sin":
        return D(math.sin(x), a.g * math.cos(x))
    if op == "cos":
        return D(math.cos(x), a.g * -math.sin(x))
    if op == "tan":
        t = math.tan(x)
        return D(t, a.g * (1.0 + t * t))
    if op == "asin":
        return D(math.asin(x), a.g / math.sqrt(1.0 - x * x))
    if op == "acos":
        return D(math.acos(x), a.g * (-1.0 / math.sqrt(1.0 - x * x)))
    if op == "atan":
        return D(math.atan(x), a.g / (1.0 + x * x))
    if op == "exp":
        e = math.exp(x)
        return D(e, a.g * e)
    if op == "log":
        return D(math.log(x), a.g / x)
    if op == "sqrt":
        r = math.sqrt(x)
        return D(r, a.g / (2.0 * r) if r != 0.0 else a.g * math.inf)
    if op == "abs":
        return D(abs(x), a.g * (1.0 if x > 0 else (-1.0 if x < 0 else 0.0)))
    raise ValueError(f"unknown scalar operator {op!r}")


def _binary(op: str, a: D, b: D) -> D:
    if op == "add":
        return a + b
    if op == "sub":
        return a - b
    if op == "mul":
        return a * b
    if op == "div":
        return a / b
    if op == "pow":
        v = math.pow(a.v, b.v)
        g = a.g * (b.v * math.pow(a.v, b.v - 1.0)) if b.v != 0.0 else a.g * 0.0
        if np.any(b.g != 0.0):
            g = g + b.g * (v * math.log(a.v))
        return D(v, g)
    if op == "mod":
        return D(math.fmod(a.v, b.v), a.g - b.g * float(math.trunc(a.v / b.v)))
    if op == "min":
        return a if a.v <= b.v else b
    if op == "max":
        return a if a.v >= b.v else b
    if op == "atan2":
        d = a.v * a.v + b.v * b.v
        return D(math.atan2(a.v, b.v), (a.g * b.v - b.g * a.v) / d)
    raise ValueError(f"unknown scalar operator {op!r}")


_SYMBOLS = {"add": "+", "sub": "-", "mul": "*", "div": "/", "mod": "%", "pow": "^"}


def _num(x: float) -> str:
    return f"{x:g}"


def _op_text(op: str, vals) -> str:
    """The operation as written in the language, with its operands' values."""
    if op in _SYMBOLS:
        return f"{_num(vals[0])} {_SYMBOLS[op]} {_num(vals[1])}"
    if op == "neg":
        return f"-({_num(vals[0])})"
    return f"{op}({', '.join(_num(v) for v in vals)})"


class OpFailure(Exception):
    """A scalar operation that has no finite value (or derivative) at these parameters."""

    def __init__(self, text: str):
        super().__init__(text)
        self.text = text


def _op_failure(op: str, vals, exc: Exception) -> str:
    text = _op_text(op, vals)
    if isinstance(exc, ZeroDivisionError):
        return f"a division by zero ({text})"
    if isinstance(exc, OverflowError):
        return f"{text} overflows a double"
    return f"{text} is not a real number"


class DualAlgebra:
    """The arithmetic of the kinds' formulas (dagc/deps.py) on dual numbers."""

    def __init__(self, zero: np.ndarray):
        self.zero = zero

    def const(self, x: float) -> D:
        return D(float(x), self.zero)

    @staticmethod
    def add(a, b): return a + b

    @staticmethod
    def sub(a, b): return a - b

    @staticmethod
    def mul(a, b): return a * b

    @staticmethod
    def div(a, b): return a / b

    @staticmethod
    def neg(a): return -a

    @staticmethod
    def sqrt(a): return _fn("sqrt", a)

    @staticmethod
    def sin(a): return _fn("sin", a)

    @staticmethod
    def cos(a): return _fn("cos", a)

    @staticmethod
    def is_constant(a) -> bool:
        return False           # the reference evaluates each formula as written

    @staticmethod
    def singular(a, message: str) -> None:
        if a.v == 0.0:
            raise deps.Singular(message)


class Evaluator:
    def __init__(self, model: ir.Model, q: Sequence[float], source_path: str = ""):
        self.m = model
        self.source_path = source_path
        self.P = model.num_params
        self.q = [float(x) for x in q]
        if len(self.q) != self.P:
            raise ValueError(f"expected {self.P} parameters, got {len(self.q)}")
        self.zero = np.zeros(self.P)
        self.algebra = DualAlgebra(self.zero)
        self.sc: list[Optional[D]] = [None] * len(model.scalars)
        self.pos: list[Optional[list[D]]] = [None] * len(model.nodes)

    def scalar(self, sid: int) -> D:
        done = self.sc
        if done[sid] is not None:
            return done[sid]
        stack = [sid]
        while stack:
            s = stack[-1]
            if done[s] is not None:
                stack.pop()
                continue
            op, args = self.m.scalars[s].op, self.m.scalars[s].args
            if op == "const":
                done[s] = D(float(args[0]), self.zero)
            elif op == "param":
                g = np.zeros(self.P)
                g[args[0]] = 1.0
                done[s] = D(self.q[args[0]], g)
            elif op == "comp":
                node = self.pos[args[0]]
                if node is None:
                    raise ValueError(f"scalar {s} reads node {args[0]} before it is computed")
                done[s] = node[args[1]]
            else:
                pending = [a for a in args if done[a] is None]
                if pending:
                    stack.extend(pending)
                    continue
                try:
                    if len(args) == 1:
                        done[s] = _fn(op, done[args[0]])
                    else:
                        done[s] = _binary(op, done[args[0]], done[args[1]])
                except (ZeroDivisionError, ValueError, OverflowError) as exc:
                    raise OpFailure(_op_failure(op, [done[a].v for a in args], exc)) from None
            stack.pop()
        return done[sid]

    def node(self, n: ir.Node) -> list[D]:
        """The node's position by its kind's formula (dagc/deps.py) on dual numbers."""
        d = n.dep
        spec = d.spec
        nodes, scalars, numbers = spec.split(d.args)
        o = spec.view([self.pos[m] for m in nodes], [self.scalar(s) for s in scalars],
                      [D(float(x), self.zero) for x in numbers])
        return spec.position(self.algebra, o)

    def run(self):
        # numpy would warn about infinities in the gradients; they are found and reported
        # below instead, as errors that name the operation.
        with np.errstate(all="ignore"):
            for i, n in enumerate(self.m.nodes):
                try:
                    p = self.node(n)
                except OpFailure as exc:
                    raise self.failure(n, exc.text) from None
                except (ZeroDivisionError, ValueError, OverflowError) as exc:
                    raise self.failure(n, self.dependency_failure(n, exc)) from None
                if not all(math.isfinite(c.v) and np.all(np.isfinite(c.g)) for c in p):
                    raise self.failure(n, self.non_finite(n))
                self.pos[i] = p
        return self

    def dependency_failure(self, n: ir.Node, exc: Exception) -> str:
        kind = n.dep.kind
        if isinstance(exc, deps.Singular):
            return str(exc)         # a singular input of the kind (dagc/deps.py)
        if isinstance(exc, ZeroDivisionError):
            return f"a division by zero in its {kind} dependency"
        if isinstance(exc, OverflowError):
            return f"its {kind} dependency overflows a double"
        return f"its {kind} dependency has no real value"

    def non_finite(self, n: ir.Node) -> str:
        """Why a node's position or derivative is not finite: the first scalar operation
        whose operands are finite and whose result (or derivative) is not."""
        for s, d in enumerate(self.sc):
            if d is None or (math.isfinite(d.v) and np.all(np.isfinite(d.g))):
                continue
            sc = self.m.scalars[s]
            if sc.op in ("const", "param", "comp"):
                continue
            ops = [self.sc[a] for a in sc.args]
            if all(o is not None and math.isfinite(o.v) and np.all(np.isfinite(o.g))
                   for o in ops):
                text = _op_text(sc.op, [o.v for o in ops])
                if math.isfinite(d.v):
                    return f"{text} has no finite derivative"
                return f"{text} is not finite"
        return f"its {n.dep.kind} dependency gives a value that is not finite"

    def failure(self, n: ir.Node, reason: str) -> DagError:
        path = n.file or self.m.source
        if self.source_path and not n.file:
            path = self.source_path
        elif self.source_path:
            path = os.path.join(os.path.dirname(self.source_path), n.file)
        # The parameters away from their defaults: what was set to get here.
        moved = [f"{p.name}={v:g}" for p, v in zip(self.m.params, self.q) if v != p.default]
        if not moved:
            at = "at the default parameters"
        elif len(moved) <= 8:
            at = f"at these parameters ({', '.join(moved)}; the others at their defaults)"
        else:
            at = (f"at these parameters ({', '.join(moved[:8])} and {len(moved) - 8} more "
                  "away from their defaults)")
        return DagError(Diagnostic(Location(path, n.line, max(1, n.col)),
                                   f"'{n.name}' cannot be evaluated {at}: {reason}"))


def output_indices(model: ir.Model, lod: Optional[str] = None) -> list[int]:
    """Positions in model.outputs of the nodes evaluated (all, or one lod's)."""
    if lod is None:
        return list(range(len(model.outputs)))
    for l in model.lods:
        if l.name == lod:
            return list(l.nodes)
    raise KeyError(lod)


def evaluate(model: ir.Model, q: Sequence[float], lod: Optional[str] = None,
             source_path: str = ""):
    """Positions (N, 3) and Jacobian (3N, P) of the normal nodes (or of one lod's nodes).

    Raises DagError, located at the node, where a node cannot be evaluated at q."""
    ev = Evaluator(model, q, source_path).run()
    idx = output_indices(model, lod)
    P = model.num_params
    pos = np.zeros((len(idx), 3))
    jac = np.zeros((3 * len(idx), P))
    for row, k in enumerate(idx):
        p = ev.pos[model.outputs[k]]
        for a in range(3):
            pos[row, a] = p[a].v
            jac[3 * row + a, :] = p[a].g
    return pos, jac
