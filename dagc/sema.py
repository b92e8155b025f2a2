"""Semantic checking and elaboration: AST -> geometric IR (dagc/ir.py).

The elaborator runs the compile-time part of the language (lets, loops, ifs, data files),
resolves names, applies the layer semantics, and maps every vector expression onto the
paper's dependencies, inventing ghost nodes for intermediate results. Errors are collected
per statement so that several independent mistakes are reported together.
"""

from __future__ import annotations

import difflib
import itertools
import math
import os
from dataclasses import dataclass, field
from typing import Optional

from . import ast, data, ir
from .diagnostics import DagError, Diagnostic, Location, Note
from .values import (Affine, FnV, FrameV, General, Item, ListV, Mat, NodeArray, ParamArray, Pending,
                     Quat, Sc, ScalarTable, StrV, TupleV, WeightsV, is_scalar, is_vec, type_name)

ZERO3 = (0.0, 0.0, 0.0)
MAX_LOOP_ITERATIONS = 10_000_000
MAX_ARRAY_ELEMENTS = 10_000_000
# Built-in constants: names that mean a number wherever no local name hides them.
CONSTANTS = {"pi": math.pi, "true": True, "false": False}


class Poisoned(Exception):
    """Raised where a value depends on a definition that already failed (no new message)."""


# Nodes ---------------------------------------------------------------------------------

class NodeVar:
    """One version of a node: becomes one IR node."""
    __slots__ = ("slot", "label", "layer", "loc", "dep", "id", "name", "normal", "where")

    def __init__(self, slot, label, loc, layer=0):
        self.slot = slot          # owning Slot, or None for an invented ghost
        self.label = label        # name for invented ghosts / version suffix (layer name)
        self.layer = layer        # index of the layer that made this version; 0: none
        self.loc = loc
        # (kind, fields, p) once defined: fields a dict of Items and refs (for "fixed" the
        # point itself); p the operand node of point-mapping dependencies, else None. The
        # fields of a point mapping are shared by every node it maps.
        self.dep = None
        self.id = -1
        self.name = label
        self.normal = False
        # The loop variables' values when it was defined: ((name, value), ...) or None.
        self.where = None


class Slot:
    """A named node: its base definition and the versions layers give it."""
    __slots__ = ("name", "normal", "decl_loc", "base", "versions", "def_loc", "array")

    def __init__(self, name, normal, decl_loc, array=None):
        self.name = name
        self.normal = normal
        self.decl_loc = decl_loc
        self.base = NodeVar(self, "base", decl_loc)
        self.versions: list[NodeVar] = []     # one per layer that assigned it, in order
        self.def_loc = None
        self.array = array

    def final(self) -> NodeVar:
        return self.versions[-1] if self.versions else self.base

    def visible(self, layer: Optional[int]):
        """The reference a name means: final outside layers, the earlier version inside."""
        if layer is None:
            return self
        v = self.base
        for var in self.versions:
            if var.layer < layer:
                v = var
        return v


def resolve(ref) -> NodeVar:
    return ref.final() if isinstance(ref, Slot) else ref


# Symbols -------------------------------------------------------------------------------

@dataclass
class Symbol:
    kind: str           # param let node frame mesh weights
    loc: Location
    value: object = None
    expr: object = None           # lets: the AST, evaluated lazily
    state: str = "ready"          # lets: pending / busy / ready / failed


@dataclass
class Ctx:
    """Where an expression is evaluated."""
    scopes: list                  # innermost last: dicts name -> value
    layer: Optional[int] = None
    layer_name: str = ""
    owner: str = "tmp"            # name for invented ghosts


BUILTIN_SIGNATURES = {
    # name: ((arg, type, default), ...); type "vec", "scalar", "mat", "quat", "pt" (vec or frame)
    "fixed": (("x", "const", None), ("y", "const", None), ("z", "const", None)),
    "rotate": (("p", "pt", None), ("axis", "vec", None), ("angle", "scalar", None),
               ("center", "vec", "origin")),
    "transform": (("p", "pt", None), ("rotation", "mat", None), ("translation", "vec", "zero")),
    "affine": (("p", "pt", None), ("M", "mat", None), ("t", "vec", "zero")),
    "scale": (("p", "pt", None), ("s", "scalar", None), ("center", "vec", "origin")),
    "translate": (("f", "pt", None), ("v", "vec", None)),
    "lerp": (("a", "vec", None), ("b", "vec", None), ("t", "scalar", None)),
    "cross": (("v", "vec", None), ("w", "vec", None)),
    "dot": (("v", "vec", None), ("w", "vec", None)),
    "normalize": (("v", "vec", None),),
    "norm": (("v", "vec", None),),
    "mat3": (("r0", "vec", None), ("r1", "vec", None), ("r2", "vec", None)),
    "transpose": (("M", "mat", None),),
    "quat": (("w", "scalar", None), ("x", "scalar", None), ("y", "scalar", None),
             ("z", "scalar", None)),
    "frame": (("origin", "vec", "zero"), ("x", "vec", None), ("y", "vec", None),
              ("z", "vec", None)),
    "atan2": (("y", "scalar", None), ("x", "scalar", None)),
    "clamp": (("x", "scalar", None), ("lo", "scalar", None), ("hi", "scalar", None)),
}
UNARY_FUNCS = ("sin", "cos", "tan", "asin", "acos", "atan", "exp", "log", "sqrt", "abs")
CONST_FUNCS = ("floor", "ceil", "round")
VARIADIC = ("mean", "min", "max")
LOADERS = ("obj", "csv")
# Angle units: a multiplication by a constant factor.
UNIT_FUNCS = {"radians": math.pi / 180.0, "degrees": 180.0 / math.pi}
ALL_FUNCS = set(BUILTIN_SIGNATURES) | set(UNARY_FUNCS) | set(CONST_FUNCS) | set(VARIADIC) | \
    set(UNIT_FUNCS) | {"rotation"}
# Methods of a frame: at/child take weights, rotate_x/_y/_z an angle.
FRAME_METHODS = ("at", "child", "rotate_x", "rotate_y", "rotate_z")


def _fmt(v: float) -> str:
    return "%d" % v if float(v).is_integer() and abs(v) < 1e15 else "%g" % v


class Elaborator:
    def __init__(self, main_path: str):
        self.main_path = main_path
        self.errors: list[Diagnostic] = []
        self.table = ScalarTable()
        self.symbols: dict[str, Symbol] = {}
        self.params: list[ir.Param] = []
        self.slots: list[Slot] = []             # every named slot, declaration order
        self.invented: list[NodeVar] = []
        self.triangles: list[tuple] = []        # (refs..., loc)
        self.landmarks: list[tuple] = []        # (name, ref, loc)
        self.lods: list[tuple] = []             # (name, [refs], loc)
        self.lod_names: dict[str, Location] = {}
        self.landmark_names: dict[str, Location] = {}
        self.layer_names: dict[str, Location] = {}
        self.layer_count = 0
        self.inputs: list[str] = []
        self.model_name = None
        self.poisoned: set[str] = set()
        self.anon_counter: dict[str, int] = {}
        self.invariant: dict = {}          # (id(expr), layer) -> value
        self.rel_memo: dict = {}
        self.components_memo: dict = {}    # id(vector value) -> (value, its three scalars)
        self.free: dict = {}               # id(expr) -> free names
        self.invariant_keep: list = []     # keeps the keyed expressions alive
        self.calls: list = []              # the functions being inlined, innermost last
        self.where = None                  # the enclosing loops' variables: ((name, v), ...)

    # errors ---------------------------------------------------------------------------
    def err(self, loc, msg, *notes) -> DagError:
        return DagError(Diagnostic(loc, msg, list(notes)))

    def guard(self, fn, *args, poison: Optional[str] = None):
        try:
            fn(*args)
            return True
        except DagError as e:
            self.errors.extend(e.diagnostics)
        except Poisoned:
            pass
        except RecursionError:
            loc = getattr(args[0], "loc", Location(self.main_path, 0, 0)) if args else None
            self.errors.append(Diagnostic(loc, "this expression is nested too deeply"))
        if poison:
            self.poisoned.add(poison)
        return False

    # scalars ----------------------------------------------------------------------------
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
                raise self.err(loc, "division by zero")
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
                    raise self.err(loc, "division by zero")
                r = a / b
            elif op == "mod":
                if b == 0.0:
                    raise self.err(loc, "'%' by zero")
                r = math.fmod(a, b)
            elif op == "pow":
                if a < 0 and not float(b).is_integer():
                    raise self.err(loc, f"{_fmt(a)} ^ {_fmt(b)} is not a real number")
                if a == 0 and b < 0:
                    raise self.err(loc, "0 raised to a negative power")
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
            raise self.err(loc, "the result is not finite (it overflows a double)") from None
        if not math.isfinite(r):
            raise self.err(loc, "the result is not finite")
        return r + 0.0

    def const_func(self, name, a, loc) -> float:
        fn = {"sin": math.sin, "cos": math.cos, "tan": math.tan, "asin": math.asin,
              "acos": math.acos, "atan": math.atan, "exp": math.exp, "log": math.log,
              "sqrt": math.sqrt, "abs": abs, "floor": math.floor, "ceil": math.ceil,
              "round": lambda x: math.floor(x + 0.5)}[name]
        try:
            r = float(fn(a))
        except (ValueError, OverflowError):
            raise self.err(loc, f"{name}({_fmt(a)}) is not a finite real number") from None
        if not math.isfinite(r):
            raise self.err(loc, f"{name}({_fmt(a)}) is not finite")
        return r + 0.0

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

    # vectors ----------------------------------------------------------------------------
    def vconst(self, c) -> Affine:
        return Affine({}, tuple(float(x) for x in c), [])

    def vref(self, ref) -> Affine:
        return Affine({ref: 1.0})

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

    def materialize(self, v, ctx: Ctx, loc: Location) -> Affine:
        """A vector as an Affine form; Pending and General vectors become invented ghosts.

        A value becomes a node once: a `let` of a rotated point (or frame) used ten times
        reads one ghost node, not ten copies of it."""
        if isinstance(v, Affine):
            return v
        if v.node is not None:
            return self.vref(v.node)
        n = self.anon_counter.get(ctx.owner, 0) + 1
        self.anon_counter[ctx.owner] = n
        var = NodeVar(None, f"{ctx.owner}~{n}", loc)
        self.define_var(var, v, ctx, loc)
        self.invented.append(var)
        return self.vref(var)

    def components(self, v, ctx: Ctx, loc: Location) -> tuple:
        if isinstance(v, General):
            return v.items
        memo = self.components_memo.get(id(v))
        if memo is not None and memo[0] is v:
            return memo[1]
        out = self._components(v, ctx, loc)
        self.components_memo[id(v)] = (v, out)
        return out

    def _components(self, v, ctx: Ctx, loc: Location) -> tuple:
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

    # name resolution ---------------------------------------------------------------------
    def lookup(self, name: str, loc: Location, ctx: Ctx):
        for scope in reversed(ctx.scopes):
            if name in scope:
                v = scope[name]
                if v is _FAILED:
                    raise Poisoned()       # its definition failed and was reported
                if isinstance(v, FnV):
                    raise self.err(loc, f"'{name}' is a function: call it with arguments "
                                        f"('{name}({', '.join(v.params)})')")
                return v
        sym = self.symbols.get(name)
        if sym is None:
            if name in self.poisoned:
                raise Poisoned()
            if name in CONSTANTS:
                return CONSTANTS[name]
            visible = set(self.symbols)
            for scope in ctx.scopes:
                visible |= set(scope)
            close = difflib.get_close_matches(name, sorted(visible), n=1, cutoff=0.6)
            hint = f"; did you mean '{close[0]}'?" if close else ""
            if name in ALL_FUNCS:
                hint = f" ('{name}' is a function: call it with arguments)"
            raise self.err(loc, f"unknown name '{name}'{hint}")
        return self.symbol_value(sym, name, loc, ctx)

    def symbol_value(self, sym: Symbol, name: str, loc: Location, ctx: Ctx):
        if sym.kind == "let":
            if sym.state == "pending":
                sym.state = "busy"
                try:
                    sym.value = self.eval(sym.expr, Ctx([], None, "", name))
                except BaseException:
                    sym.state = "failed"
                    raise
                sym.state = "ready"
            elif sym.state == "busy":
                raise self.err(sym.loc, f"'{name}' is defined in terms of itself")
            elif sym.state == "failed":
                raise Poisoned()
            return sym.value
        if sym.kind == "node":
            return self.vref(sym.value.visible(ctx.layer))
        if sym.kind == "frame":
            return FrameV(*(self.vref(s.visible(ctx.layer)) for s in sym.value))
        if sym.kind == "fn":
            fn = sym.value
            raise self.err(loc, f"'{name}' is a function: call it with arguments "
                                f"('{name}({', '.join(fn.params)})')")
        return sym.value

    def declared(self, name: str, kind: str) -> Symbol:
        """The symbol a declaration made; Poisoned when the declaration itself failed."""
        sym = self.symbols.get(name)
        if sym is None or sym.kind != kind:
            raise Poisoned()
        return sym

    def check_new_name(self, name: str, loc: Location):
        """Names a definition cannot take: the built-in constants."""
        if name in CONSTANTS:
            raise self.err(loc, f"'{name}' is a built-in constant and cannot be redefined")

    def declare(self, name: str, sym: Symbol, keyword: str = None):
        self.check_new_name(name, sym.loc)
        prev = self.symbols.get(name)
        if prev is not None and prev.loc == sym.loc:
            raise self.err(sym.loc, f"'{name}' is declared inside a loop, so every iteration "
                                    f"declares it again; declare an array before the loop "
                                    f"('{keyword or sym.kind} {name}[N];') and assign "
                                    f"'{name}[i]'")
        if prev is not None:
            raise self.err(sym.loc, f"'{name}' is already defined",
                           Note(prev.loc, f"'{name}' was first defined here"))
        self.symbols[name] = sym

    # expressions -------------------------------------------------------------------------
    def eval(self, e: ast.Expr, ctx: Ctx):
        t = type(e)
        if t in _CACHEABLE:
            # Loop-invariant expressions (no name bound by an enclosing loop or block) have
            # one value per layer context: evaluate them once, e.g. the pose rotation that
            # a layer applies to every node of a mesh.
            free = self.free_names(e)
            for scope in ctx.scopes:
                if not free.isdisjoint(scope.keys()):
                    break
            else:
                key = (id(e), ctx.layer)
                hit = self.invariant.get(key, _MISS)
                if hit is _MISS:
                    hit = getattr(self, "e_" + t.__name__)(e, ctx)
                    self.invariant[key] = hit
                    self.invariant_keep.append(e)
                return hit
        return getattr(self, "e_" + t.__name__)(e, ctx)

    def free_names(self, e) -> frozenset:
        got = self.free.get(id(e))
        if got is not None:
            return got
        names = set()
        stack = [e]
        while stack:
            x = stack.pop()
            if isinstance(x, ast.Name):
                names.add(x.id)
            elif isinstance(x, ast.Comprehension):
                inner = self.free_names(x.elem) | (self.free_names(x.cond) if x.cond else set())
                names |= inner - {x.var, x.var2}
                it = x.iterable
                stack.extend([it.lo, it.hi] if isinstance(it, ast.RangeIter) else [it.expr])
            elif isinstance(x, (ast.Binary,)):
                stack += [x.left, x.right]
            elif isinstance(x, ast.Unary):
                stack.append(x.operand)
            elif isinstance(x, (ast.Call, ast.Method)):
                stack.extend(x.args)
                stack.extend(k.value for k in x.kwargs)
                if isinstance(x, ast.Method):
                    stack.append(x.obj)
                else:
                    names.add(x.func)      # a function defined in a block sees its scopes
            elif isinstance(x, ast.Cond):
                stack += [x.cond, x.then, x.orelse]
            elif isinstance(x, (ast.Attr,)):
                stack.append(x.obj)
            elif isinstance(x, ast.Index):
                stack += [x.obj, x.index]
            elif isinstance(x, (ast.Tuple, ast.ListExpr)):
                stack.extend(x.items)
        got = frozenset(names)
        self.free[id(e)] = got
        self.invariant_keep.append(e)
        return got

    def e_Num(self, e, ctx):
        return e.value

    def e_Str(self, e, ctx):
        return StrV(e.value)

    def e_Name(self, e, ctx):
        return self.lookup(e.id, e.loc, ctx)

    def e_Tuple(self, e, ctx):
        vals = [self.eval(x, ctx) for x in e.items]
        for x, v in zip(e.items, vals):
            if not is_scalar(v):
                raise self.err(x.loc, f"a tuple holds scalars, but this is a {type_name(v)}")
        if len(vals) == 3:
            return self.vec_from_items(vals)
        return TupleV(tuple(vals))

    def e_Cond(self, e, ctx):
        # Only the branch the condition picks is evaluated (the other may index out of
        # range, say).
        return self.eval(e.then if self.condition(e.cond, ctx) else e.orelse, ctx)

    def e_ListExpr(self, e, ctx):
        return ListV(tuple(self.eval(x, ctx) for x in e.items))

    def e_Comprehension(self, e, ctx):
        out = []
        for binding in self.iterate(e.var, e.var2, e.iterable, ctx):
            inner = Ctx(ctx.scopes + [binding], ctx.layer, ctx.layer_name, ctx.owner)
            if e.cond is not None:
                if not self.condition(e.cond, inner):
                    continue
            out.append(self.eval(e.elem, inner))
        return ListV(tuple(out))

    def condition(self, e, ctx) -> bool:
        v = self.eval(e, ctx)
        if not isinstance(v, bool):
            if isinstance(v, Sc):
                raise self.err(e.loc, "a condition must be known at compile time, but this "
                                      f"depends on {self.describe_dependence(v)}")
            raise self.err(e.loc, f"a condition must be true or false (a comparison), "
                                  f"not a {type_name(v)}")
        return v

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

    def const(self, e, ctx, what="this value") -> float:
        v = self.eval(e, ctx)
        if isinstance(v, Sc):
            raise self.err(e.loc, f"{what} must be a compile-time constant, but it depends on "
                                  f"{self.describe_dependence(v)}")
        if not is_scalar(v):
            raise self.err(e.loc, f"{what} must be a number, not a {type_name(v)}")
        return float(v)

    def whole(self, e, ctx, what="an index") -> int:
        if type(e) is ast.Name:          # the common case: a loop variable
            for scope in reversed(ctx.scopes):
                v = scope.get(e.id, _MISS)
                if v is not _MISS:
                    if type(v) is float and v.is_integer():
                        return int(v)
                    break
        elif type(e) is ast.Num and e.value.is_integer():
            return int(e.value)
        v = self.const(e, ctx, what)
        if not float(v).is_integer():
            raise self.err(e.loc, f"{what} must be a whole number, not {_fmt(v)}")
        return int(v)

    def e_Unary(self, e, ctx):
        v = self.eval(e.operand, ctx)
        if e.op == "not":
            if not isinstance(v, bool):
                raise self.err(e.operand.loc, f"'not' needs true or false, not a {type_name(v)}")
            return not v
        if e.op == "pos":
            if not (is_scalar(v) or is_vec(v)):
                raise self.err(e.loc, f"unary '+' needs a scalar or vec3, not a {type_name(v)}")
            return v
        if is_scalar(v):
            return self.sneg(v)
        if is_vec(v):
            return self.vscale(-1.0, v, ctx, e.loc)
        if isinstance(v, Mat):
            return Mat(tuple(self.sneg(x) for x in v.items))
        raise self.err(e.loc, f"cannot negate a {type_name(v)}")

    CMP = {"eq": lambda a, b: a == b, "ne": lambda a, b: a != b, "lt": lambda a, b: a < b,
           "le": lambda a, b: a <= b, "gt": lambda a, b: a > b, "ge": lambda a, b: a >= b}
    SYMBOL = {"add": "+", "sub": "-", "mul": "*", "div": "/", "mod": "%", "pow": "^",
              "eq": "==", "ne": "!=", "lt": "<", "le": "<=", "gt": ">", "ge": ">=",
              "and": "and", "or": "or"}

    def e_Binary(self, e, ctx):
        op = e.op
        if op in ("and", "or"):
            a = self.eval(e.left, ctx)
            if not isinstance(a, bool):
                raise self.err(e.left.loc, f"'{op}' needs true or false, not a {type_name(a)}")
            if (op == "and" and not a) or (op == "or" and a):
                return a
            b = self.eval(e.right, ctx)
            if not isinstance(b, bool):
                raise self.err(e.right.loc, f"'{op}' needs true or false, not a {type_name(b)}")
            return b
        a = self.eval(e.left, ctx)
        b = self.eval(e.right, ctx)
        for side, v in ((e.left, a), (e.right, b)):
            if isinstance(v, TupleV):
                raise self.err(side.loc, f"a tuple of {len(v.items)} values is not a vec3 "
                                         "(only parameter defaults may have other lengths)")
        if op in self.CMP:
            for side, v in ((e.left, a), (e.right, b)):
                if isinstance(v, Sc):
                    raise self.err(side.loc, "comparisons are made at compile time, but this "
                                             f"depends on {self.describe_dependence(v)}")
                if not is_scalar(v):
                    raise self.err(side.loc, f"'{self.SYMBOL[op]}' compares numbers, not a "
                                             f"{type_name(v)}")
            return self.CMP[op](float(a), float(b))
        if is_scalar(a) and is_scalar(b):
            return self.sop(op, a, b, e.loc)
        if op in ("add", "sub") and is_vec(a) and is_vec(b):
            return self.vadd(a, b, ctx, e.loc, 1.0 if op == "add" else -1.0)
        if op == "mul":
            if is_scalar(a) and is_vec(b):
                return self.vscale(a, b, ctx, e.loc)
            if is_vec(a) and is_scalar(b):
                return self.vscale(b, a, ctx, e.loc)
            if isinstance(a, Mat) and is_vec(b):
                return Pending("affine", b, {"M": a.items, "t": ZERO3})
            if isinstance(a, Mat) and isinstance(b, Mat):
                return self.matmul(a, b, e.loc)
            if is_scalar(a) and isinstance(b, Mat):
                return Mat(tuple(self.sop("mul", a, x, e.loc) for x in b.items))
            if isinstance(a, Mat) and is_scalar(b):
                return Mat(tuple(self.sop("mul", x, b, e.loc) for x in a.items))
        if op == "div" and is_vec(a) and is_scalar(b):
            return self.vscale(self.sop("div", 1.0, b, e.loc), a, ctx, e.loc)
        if op in ("add", "sub") and isinstance(a, Mat) and isinstance(b, Mat):
            return Mat(tuple(self.sop(op, x, y, e.loc) for x, y in zip(a.items, b.items)))
        if isinstance(a, FrameV) or isinstance(b, FrameV):
            raise self.err(e.loc, f"'{self.SYMBOL[op]}' does not apply to frames; use "
                                  "translate(f, v), rotate(f, ...) or f.at(u, v, w)")
        raise self.err(e.loc, f"'{self.SYMBOL[op]}' cannot combine a {type_name(a)} and a "
                              f"{type_name(b)}")

    def matmul(self, a: Mat, b: Mat, loc) -> Mat:
        out = []
        for i in range(3):
            for j in range(3):
                acc: Item = 0.0
                for k in range(3):
                    acc = self.sop("add", acc, self.sop("mul", a.items[3 * i + k],
                                                        b.items[3 * k + j], loc), loc)
                out.append(acc)
        return Mat(tuple(out))

    def e_Attr(self, e, ctx):
        v = self.eval(e.obj, ctx)
        name = e.name
        if isinstance(v, FrameV):
            if name in ("o", "x", "y", "z"):
                return getattr(v, name)
            if name in ("axis_x", "axis_y", "axis_z"):
                return self.vadd(getattr(v, name[-1]), v.o, ctx, e.loc, -1.0)
            raise self.err(e.loc, f"a frame has no '{name}' (it has o, x, y, z, axis_x, axis_y, "
                                  "axis_z, at(u, v, w) and child(u, v, w))")
        if is_vec(v):
            if name in ("x", "y", "z"):
                return self.components(v, ctx, e.loc)["xyz".index(name)]
            raise self.err(e.loc, f"a vec3 has no '{name}' (it has x, y, z)")
        raise self.err(e.loc, f"a {type_name(v)} has no attribute '{name}'")

    def e_Method(self, e, ctx):
        v = self.eval(e.obj, ctx)
        if not isinstance(v, FrameV) or e.name not in FRAME_METHODS:
            if isinstance(v, FrameV):
                close = difflib.get_close_matches(e.name, FRAME_METHODS, n=1)
                hint = f"; did you mean '{close[0]}'?" if close else ""
                raise self.err(e.loc, f"a frame has no method '{e.name}' (it has at, child, "
                                      f"rotate_x, rotate_y and rotate_z){hint}")
            raise self.err(e.loc, f"a {type_name(v)} has no method '{e.name}'")
        if e.name.startswith("rotate_"):
            return self.frame_rotate_own(v, e, ctx)
        if e.kwargs or len(e.args) != 3:
            raise self.err(e.loc, f"{e.name}() takes three weights u, v, w")
        w = [self.eval(a, ctx) for a in e.args]
        for a, x in zip(e.args, w):
            if not is_scalar(x):
                raise self.err(a.loc, f"{e.name}() takes scalar weights, not a {type_name(x)}")
        point = self.frame_at(v, w, ctx, e.loc)
        if e.name == "at":
            return point
        axes = [self.vadd(p, v.o, ctx, e.loc, -1.0) for p in (v.x, v.y, v.z)]
        return FrameV(point, *(self.vadd(point, a, ctx, e.loc) for a in axes))

    def frame_rotate_own(self, f: FrameV, e, ctx):
        """f.rotate_x(angle): f turned about its own x axis through its own origin."""
        sig = (("angle", "scalar", None),)
        fake = ast.Call(e.loc, e.name, e.loc, e.args, e.kwargs)
        a = self.bind(fake, ctx, sig)
        axis = self.vadd(getattr(f, e.name[-1]), f.o, ctx, e.loc, -1.0)
        return self.rotate_frame(f, axis, a["angle"], f.o, ctx, e.loc)

    def rotate_frame(self, f: FrameV, axis, angle, center, ctx, loc):
        """A rotated frame. The points on the axis (the centre, and the centre plus the axis
        vector, when they are written in these terms) do not move: they stay the nodes they
        are, with no rotation computed."""
        fields = {"axis": self.components(axis, ctx, loc), "angle": angle,
                  "center": self.components(center, ctx, loc)}
        parts = []
        for q in f.parts():
            d = self.components(self.vadd(q, center, ctx, loc, -1.0), ctx, loc)
            if d == ZERO3 or d == fields["axis"]:
                parts.append(q)
            else:
                parts.append(Pending("rotate", q, fields))
        return FrameV(*parts)

    def frame_at(self, f: FrameV, w, ctx, loc):
        u, vv, ww = w
        w0 = self.sop("sub", self.sop("sub", self.sop("sub", 1.0, u, loc), vv, loc), ww, loc)
        acc = self.vscale(w0, f.o, ctx, loc)
        for k, p in zip((u, vv, ww), (f.x, f.y, f.z)):
            acc = self.vadd(acc, self.vscale(k, p, ctx, loc), ctx, loc)
        return acc

    def index_array(self, arr: NodeArray, index: ast.Expr, ctx):
        """arr[i]: the element (a Slot, or a tuple of four Slots for a frame), or for a
        multi-dimensional array the sub-array arr[i]."""
        dims = arr.dims()
        i = self.whole(index, ctx)
        if not 0 <= i < dims[0]:
            if len(dims) == 1:
                what = f"it has {dims[0]} {'frames' if arr.frames else 'nodes'}"
            else:
                what = (f"{' x '.join(map(str, dims))} {'frames' if arr.frames else 'nodes'}"
                        f"; the first index runs over {dims[0]}")
            raise self.err(index.loc, f"index {i} is out of range for '{arr.name}' ({what}: "
                                      f"0..{dims[0] - 1})")
        if len(dims) == 1:
            return arr.slots[i]
        stride = len(arr.slots) // dims[0]
        return NodeArray(f"{arr.name}[{i}]", arr.slots[i * stride:(i + 1) * stride],
                         shape=dims[1:], frames=arr.frames)

    def element_value(self, el, ctx):
        """The value of an array element: a node, a frame, or a sub-array."""
        if isinstance(el, NodeArray):
            return el
        if isinstance(el, tuple):
            return FrameV(*(self.vref(s.visible(ctx.layer)) for s in el))
        return self.vref(el.visible(ctx.layer))

    def e_Index(self, e, ctx):
        v = self.eval(e.obj, ctx)
        if isinstance(v, NodeArray):
            return self.element_value(self.index_array(v, e.index, ctx), ctx)
        if isinstance(v, ParamArray):
            i = self.whole(e.index, ctx)
            if not 0 <= i < v.size:
                raise self.err(e.index.loc, f"index {i} is out of range for parameter '{v.name}' "
                                            f"(size {v.size}: 0..{v.size - 1})")
            return self.S("param", v.base + i)
        if isinstance(v, ListV):
            i = self.whole(e.index, ctx)
            if not 0 <= i < len(v.items):
                raise self.err(e.index.loc, f"index {i} is out of range (the array has "
                                            f"{len(v.items)} elements)")
            return v.items[i]
        if isinstance(v, WeightsV):
            i = self.whole(e.index, ctx)
            return v.weights.get(i, 0.0)
        raise self.err(e.loc, f"a {type_name(v)} cannot be indexed")

    # calls ---------------------------------------------------------------------------------
    def bind(self, e: ast.Call, ctx: Ctx, sig):
        names = [s[0] for s in sig]
        if len(e.args) > len(sig):
            raise self.err(e.args[len(sig)].loc, f"{e.func}() takes at most {len(sig)} "
                                                 f"arguments ({', '.join(names)})")
        got: dict = {}
        for (name, _, _), a in zip(sig, e.args):
            got[name] = a
        for kw in e.kwargs:
            if kw.name not in names:
                close = difflib.get_close_matches(kw.name, names, n=1)
                hint = f"; did you mean '{close[0]}'?" if close else \
                    f" (its arguments: {', '.join(names)})"
                raise self.err(kw.loc, f"{e.func}() has no argument '{kw.name}'{hint}")
            if kw.name in got:
                raise self.err(kw.loc, f"{e.func}() got the argument '{kw.name}' twice")
            got[kw.name] = kw.value
        out = {}
        for name, ty, default in sig:
            if name not in got:
                if default is None and not (e.func == "frame" and name in "xyz"):
                    raise self.err(e.loc, f"{e.func}() is missing the argument '{name}'")
                out[name] = None if default is None else self.vconst(ZERO3)
                continue
            arg = got[name]
            out[name] = self.check_type(self.eval(arg, ctx), ty, e.func, name, arg.loc)
        return out

    def check_type(self, v, ty, func, name, loc):
        if ty == "vec" or ty == "pt":
            ok = is_vec(v) or (ty == "pt" and isinstance(v, FrameV))
        elif ty == "scalar" or ty == "const":
            ok = is_scalar(v)
        else:
            ok = isinstance(v, Mat if ty == "mat" else Quat)
        if not ok:
            want = {"vec": "vec3", "scalar": "scalar", "mat": "mat3", "quat": "quat",
                    "pt": "vec3 or frame", "const": "compile-time number"}[ty]
            raise self.err(loc, f"{func}(): '{name}' must be a {want}, but this is a "
                                f"{type_name(v)}")
        if ty == "const" and isinstance(v, Sc):
            raise self.err(loc, f"{func}(): '{name}' must be a compile-time number, but it "
                                f"depends on {self.describe_dependence(v)}")
        return v

    def e_Call(self, e: ast.Call, ctx):
        f = e.func
        for scope in reversed(ctx.scopes):
            if f in scope:
                v = scope[f]
                if v is _FAILED:
                    raise Poisoned()
                if isinstance(v, FnV):
                    return self.call_fn(v, e, ctx)
                raise self.err(e.func_loc, f"'{f}' is a {type_name(v)}, not a function")
        if f in UNIT_FUNCS:
            if e.kwargs or len(e.args) != 1:
                raise self.err(e.loc, f"{f}() takes one argument")
            v = self.eval(e.args[0], ctx)
            if not is_scalar(v):
                raise self.err(e.args[0].loc, f"{f}() needs a scalar, not a {type_name(v)}")
            return self.sop("mul", v, UNIT_FUNCS[f], e.loc)
        if f in UNARY_FUNCS or f in CONST_FUNCS:
            if e.kwargs or len(e.args) != 1:
                raise self.err(e.loc, f"{f}() takes one argument")
            v = self.eval(e.args[0], ctx)
            if not is_scalar(v):
                raise self.err(e.args[0].loc, f"{f}() needs a scalar, not a {type_name(v)}")
            if f in CONST_FUNCS and isinstance(v, Sc):
                raise self.err(e.args[0].loc, f"{f}() works on compile-time values, but this "
                                              f"depends on {self.describe_dependence(v)}")
            return self.sfunc(f, v, e.loc)
        if f in VARIADIC:
            if e.kwargs or not e.args:
                raise self.err(e.loc, f"{f}() takes one or more positional arguments")
            vals = [self.eval(a, ctx) for a in e.args]
            if f == "mean":
                for a, v in zip(e.args, vals):
                    if not is_vec(v):
                        raise self.err(a.loc, f"mean() averages vec3s, not a {type_name(v)}")
                acc = vals[0]
                for v in vals[1:]:
                    acc = self.vadd(acc, v, ctx, e.loc)
                return self.vscale(1.0 / len(vals), acc, ctx, e.loc)
            for a, v in zip(e.args, vals):
                if not is_scalar(v):
                    raise self.err(a.loc, f"{f}() takes scalars, not a {type_name(v)}")
            acc = vals[0]
            for v in vals[1:]:
                acc = self.sop(f, acc, v, e.loc)
            return acc
        if f == "rotation":
            return self.call_rotation(e, ctx)
        if f in LOADERS:
            raise self.err(e.loc, f"{f}() loads data: it can only stand in a "
                                  f"{'mesh' if f == 'obj' else 'weights'} statement")
        sig = BUILTIN_SIGNATURES.get(f)
        if sig is None:
            sym = self.symbols.get(f)
            if sym is not None and sym.kind == "fn":
                return self.call_fn(sym.value, e, ctx)
            if sym is not None:
                raise self.err(e.func_loc, f"'{f}' is a {sym.kind}, not a function")
            if f in self.poisoned:
                raise Poisoned()
            raise self.err(e.func_loc, f"unknown function '{f}'{self.function_hint(f, ctx)}")
        a = self.bind(e, ctx, sig)
        return getattr(self, "call_" + f)(a, e, ctx)

    def function_hint(self, f: str, ctx) -> str:
        names = set(ALL_FUNCS) | {n for n, s in self.symbols.items() if s.kind == "fn"}
        for scope in ctx.scopes:
            names |= {n for n, v in scope.items() if isinstance(v, FnV)}
        close = difflib.get_close_matches(f, sorted(names), n=1)
        return f"; did you mean '{close[0]}'?" if close else ""

    def call_fn(self, fn: FnV, e: ast.Call, ctx):
        """Inline a user function: its body with the parameters bound to the arguments."""
        if fn in self.calls:
            chain = " -> ".join(g.name for g in self.calls[self.calls.index(fn):])
            raise self.err(e.func_loc, f"'{fn.name}' calls itself ({chain} -> {fn.name}); a "
                                       "function is inlined where it is called, so it cannot "
                                       "be recursive")
        n = len(fn.params)
        if len(e.args) > n:
            raise self.err(e.args[n].loc, f"{fn.name}() takes {n} argument"
                                          f"{'' if n == 1 else 's'} ({', '.join(fn.params)}), "
                                          f"but {len(e.args) + len(e.kwargs)} were given")
        got = dict(zip(fn.params, e.args))
        for kw in e.kwargs:
            if kw.name not in fn.params:
                close = difflib.get_close_matches(kw.name, fn.params, n=1)
                hint = f"; did you mean '{close[0]}'?" if close else \
                    f" (its arguments: {', '.join(fn.params) or 'none'})"
                raise self.err(kw.loc, f"{fn.name}() has no argument '{kw.name}'{hint}")
            if kw.name in got:
                raise self.err(kw.loc, f"{fn.name}() got the argument '{kw.name}' twice")
            got[kw.name] = kw.value
        for p in fn.params:
            if p not in got:
                raise self.err(e.loc, f"{fn.name}() is missing the argument '{p}'")
        scope = {p: self.eval(got[p], ctx) for p in fn.params}
        inner = Ctx(fn.scopes + [scope], ctx.layer, ctx.layer_name, ctx.owner)
        self.calls.append(fn)
        try:
            return self.eval(fn.body, inner)
        except DagError as err:
            for d in err.diagnostics:
                d.notes.append(Note(e.loc, f"in this call of '{fn.name}'"))
            raise
        finally:
            self.calls.pop()

    def call_fixed(self, a, e, ctx):
        return self.vconst((a["x"], a["y"], a["z"]))

    def point_map(self, p, kind, fields, ctx, loc):
        if isinstance(p, FrameV):
            return FrameV(*(Pending(kind, q, fields) for q in p.parts()))
        return Pending(kind, p, fields)

    def call_rotate(self, a, e, ctx):
        if isinstance(a["p"], FrameV):
            return self.rotate_frame(a["p"], a["axis"], a["angle"], a["center"], ctx, e.loc)
        fields = {"axis": self.components(a["axis"], ctx, e.loc), "angle": a["angle"],
                  "center": self.components(a["center"], ctx, e.loc)}
        return self.point_map(a["p"], "rotate", fields, ctx, e.loc)

    def call_transform(self, a, e, ctx):
        fields = {"R": a["rotation"].items, "t": self.components(a["translation"], ctx, e.loc)}
        return self.point_map(a["p"], "transform", fields, ctx, e.loc)

    def call_affine(self, a, e, ctx):
        fields = {"M": a["M"].items, "t": self.components(a["t"], ctx, e.loc)}
        return self.point_map(a["p"], "affine", fields, ctx, e.loc)

    def call_scale(self, a, e, ctx):
        fields = {"s": a["s"], "center": self.components(a["center"], ctx, e.loc)}
        return self.point_map(a["p"], "scale", fields, ctx, e.loc)

    def call_translate(self, a, e, ctx):
        f = a["f"]
        if isinstance(f, FrameV):
            return FrameV(*(self.vadd(q, a["v"], ctx, e.loc) for q in f.parts()))
        return self.vadd(f, a["v"], ctx, e.loc)

    def call_lerp(self, a, e, ctx):
        t = a["t"]
        return self.vadd(a["a"], self.vscale(t, self.vadd(a["b"], a["a"], ctx, e.loc, -1.0),
                                             ctx, e.loc), ctx, e.loc)

    def call_cross(self, a, e, ctx):
        u = self.components(a["v"], ctx, e.loc)
        w = self.components(a["w"], ctx, e.loc)
        L = e.loc
        m = lambda x, y: self.sop("mul", x, y, L)
        items = (self.sop("sub", m(u[1], w[2]), m(u[2], w[1]), L),
                 self.sop("sub", m(u[2], w[0]), m(u[0], w[2]), L),
                 self.sop("sub", m(u[0], w[1]), m(u[1], w[0]), L))
        return self.vec_or_general(items)

    def vec_or_general(self, items):
        if all(not isinstance(x, Sc) for x in items):
            return self.vconst(items)
        return General(tuple(items))

    def dot_items(self, u, w, loc):
        acc: Item = 0.0
        for x, y in zip(u, w):
            acc = self.sop("add", acc, self.sop("mul", x, y, loc), loc)
        return acc

    def call_dot(self, a, e, ctx):
        return self.dot_items(self.components(a["v"], ctx, e.loc),
                              self.components(a["w"], ctx, e.loc), e.loc)

    def call_norm(self, a, e, ctx):
        u = self.components(a["v"], ctx, e.loc)
        return self.sfunc("sqrt", self.dot_items(u, u, e.loc), e.loc)

    def call_normalize(self, a, e, ctx):
        u = self.components(a["v"], ctx, e.loc)
        n = self.sfunc("sqrt", self.dot_items(u, u, e.loc), e.loc)
        if not isinstance(n, Sc) and n == 0.0:
            raise self.err(e.loc, "normalize() of a zero vector")
        return self.vec_or_general(tuple(self.sop("div", x, n, e.loc) for x in u))

    def call_mat3(self, a, e, ctx):
        rows = [self.components(a[r], ctx, e.loc) for r in ("r0", "r1", "r2")]
        return Mat(tuple(x for r in rows for x in r))

    def call_transpose(self, a, e, ctx):
        m = a["M"].items
        return Mat(tuple(m[3 * j + i] for i in range(3) for j in range(3)))

    def call_quat(self, a, e, ctx):
        return Quat((a["w"], a["x"], a["y"], a["z"]))

    def call_atan2(self, a, e, ctx):
        return self.sop("atan2", a["y"], a["x"], e.loc)

    def call_clamp(self, a, e, ctx):
        return self.sop("max", self.sop("min", a["x"], a["hi"], e.loc), a["lo"], e.loc)

    def call_frame(self, a, e, ctx):
        o = a["origin"]
        axes = []
        for name, unit in (("x", (1.0, 0, 0)), ("y", (0, 1.0, 0)), ("z", (0, 0, 1.0))):
            axes.append(a[name] if a[name] is not None else self.vadd(o, self.vconst(unit),
                                                                      ctx, e.loc))
        return FrameV(o, *axes)

    def call_rotation(self, e, ctx):
        L = e.loc
        m = lambda x, y: self.sop("mul", x, y, L)
        if len(e.args) == 1 and not e.kwargs:
            q = self.eval(e.args[0], ctx)
            if not isinstance(q, Quat):
                raise self.err(e.args[0].loc, f"rotation() takes quat(w, x, y, z) or axis: and "
                                              f"angle:, not a {type_name(q)}")
            w, x, y, z = q.items
            n2 = self.dot_items(q.items, q.items, L)
            if not isinstance(n2, Sc) and n2 == 0.0:
                raise self.err(e.args[0].loc, "rotation() of a zero quaternion")
            s = self.sop("div", 2.0, n2, L)
            sub = lambda p, q_: self.sop("sub", p, q_, L)
            add = lambda p, q_: self.sop("add", p, q_, L)
            R = (sub(1.0, m(s, add(m(y, y), m(z, z)))), m(s, sub(m(x, y), m(w, z))),
                 m(s, add(m(x, z), m(w, y))),
                 m(s, add(m(x, y), m(w, z))), sub(1.0, m(s, add(m(x, x), m(z, z)))),
                 m(s, sub(m(y, z), m(w, x))),
                 m(s, sub(m(x, z), m(w, y))), m(s, add(m(y, z), m(w, x))),
                 sub(1.0, m(s, add(m(x, x), m(y, y)))))
            return Mat(R)
        sig = (("axis", "vec", None), ("angle", "scalar", None))
        fake = ast.Call(e.loc, "rotation", e.func_loc, e.args, e.kwargs)
        a = self.bind(fake, ctx, sig)
        k = self.components(a["axis"], ctx, L)
        n = self.sfunc("sqrt", self.dot_items(k, k, L), L)
        if not isinstance(n, Sc) and n == 0.0:
            raise self.err(L, "rotation() about a zero axis")
        kx, ky, kz = (self.sop("div", c, n, L) for c in k)
        c = self.sfunc("cos", a["angle"], L)
        s = self.sfunc("sin", a["angle"], L)
        C = self.sop("sub", 1.0, c, L)
        add = lambda p, q_: self.sop("add", p, q_, L)
        sub = lambda p, q_: self.sop("sub", p, q_, L)
        R = (add(c, m(m(kx, kx), C)), sub(m(m(kx, ky), C), m(kz, s)), add(m(m(kx, kz), C), m(ky, s)),
             add(m(m(ky, kx), C), m(kz, s)), add(c, m(m(ky, ky), C)), sub(m(m(ky, kz), C), m(kx, s)),
             sub(m(m(kz, kx), C), m(ky, s)), add(m(m(kz, ky), C), m(kx, s)), add(c, m(m(kz, kz), C)))
        return Mat(R)

    # iteration -------------------------------------------------------------------------------
    def iterate(self, var, var2, it, ctx):
        self.check_new_name(var, it.loc)
        if var2 is not None:
            self.check_new_name(var2, it.loc)
        if isinstance(it, ast.RangeIter):
            lo = self.whole(it.lo, ctx, "a range bound")
            hi = self.whole(it.hi, ctx, "a range bound")
            if hi - lo > MAX_LOOP_ITERATIONS:
                raise self.err(it.loc, f"this range has {hi - lo} steps; at most "
                                       f"{MAX_LOOP_ITERATIONS} are allowed")
            if var2 is not None:
                raise self.err(it.loc, "a range gives one value per step: use 'for i in a..b'")
            return [{var: float(i)} for i in range(lo, hi)]
        v = self.eval(it.expr, ctx)
        if isinstance(v, WeightsV):
            if var2 is None:
                return [{var: float(i)} for i in v.weights]
            return [{var: float(i), var2: w} for i, w in v.weights.items()]
        if isinstance(v, NodeArray):
            if var2 is not None:
                raise self.err(it.loc, f"iterating over {type_name(v)} '{v.name}' gives its "
                                       "indices: use 'for i in ...'")
            return [{var: float(i)} for i in range(v.dims()[0])]
        if isinstance(v, ListV):
            if var2 is None:
                return [{var: x} for x in v.items]
            return [{var: float(i), var2: x} for i, x in enumerate(v.items)]
        if isinstance(v, Sc):
            raise self.err(it.expr.loc, "a loop runs at compile time, but this depends on "
                                        f"{self.describe_dependence(v)}")
        raise self.err(it.expr.loc, f"cannot iterate over a {type_name(v)} (use a range a..b, "
                                    "weights, a mesh, a node array or an array)")

    # definitions -----------------------------------------------------------------------------
    def dep_of(self, v, ctx: Ctx, loc):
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
        got = getattr(p, "node", None)
        if got is not None:
            return got
        n = self.anon_counter.get(ctx.owner, 0) + 1
        self.anon_counter[ctx.owner] = n
        var = NodeVar(None, f"{ctx.owner}~{n}", loc)
        var.dep = self.dep_of(p, ctx, loc)
        self.invented.append(var)
        p.node = var
        return var

    def define_var(self, var: NodeVar, v, ctx, loc):
        if isinstance(v, FrameV):
            raise self.err(loc, "a node needs a vec3, but this is a frame (declare it with "
                                "'frame NAME = ...')")
        if not is_vec(v):
            raise self.err(loc, f"a node needs a vec3, but this is a {type_name(v)}")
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

    @staticmethod
    def describe_where(where) -> str:
        """The loop variables' values, as 'i = 2, j = 0' (numbers only)."""
        parts = [f"{n} = {_fmt(v)}" for n, v in where or ()
                 if isinstance(v, float) and not isinstance(v, bool)]
        return ", ".join(parts)

    def again_message(self, name: str, done: str, first_where, first_loc, first: str):
        """'x' is already defined/assigned: with the loop values of both definitions."""
        now = self.describe_where(self.where)
        then = self.describe_where(first_where)
        msg = f"'{name}' is {done}" + (f" (here {now})" if now else "")
        note = f"first {first} here" + (f" ({then})" if then else "")
        return msg, Note(first_loc, note)

    def define_base(self, slot: Slot, value, ctx, loc, shown: str = None):
        if slot.def_loc is not None:
            what = "frame" if shown else "node"
            msg, note = self.again_message(shown or slot.name, "already defined", slot.base.where,
                                           slot.def_loc, "defined")
            raise self.err(loc, f"{msg}; outside a layer a {what} is defined once", note)
        ctx = Ctx(ctx.scopes, ctx.layer, ctx.layer_name, slot.name)
        self.define_var(slot.base, value, ctx, loc)
        slot.def_loc = loc
        slot.base.where = self.where

    def assign_in_layer(self, slot: Slot, value, ctx, loc, shown: str = None):
        # Layers run in order, so a node assigned in this layer has it as its last version.
        if slot.versions and slot.versions[-1].layer == ctx.layer:
            what = "frame" if shown else "node"
            prev = slot.versions[-1]
            msg, note = self.again_message(shown or slot.name,
                                           f"assigned more than once in layer "
                                           f"'{ctx.layer_name}'", prev.where,
                                           prev.loc, "assigned")
            raise self.err(loc, f"{msg}; a layer assigns a {what} at most once", note)
        var = NodeVar(slot, ctx.layer_name, loc, ctx.layer)
        var.where = self.where
        inner = Ctx(ctx.scopes, ctx.layer, ctx.layer_name, f"{slot.name}@{ctx.layer_name}")
        self.define_var(var, value, inner, loc)
        slot.versions.append(var)

    def new_slot(self, name, normal, loc, array=None) -> Slot:
        s = Slot(name, normal, loc, array)
        self.slots.append(s)
        return s

    # statements -------------------------------------------------------------------------------
    def predeclare(self, stmt, ctx):
        """Top-level declarations, so that names may be used above their definition."""
        if isinstance(stmt, ast.Let):
            self.declare(stmt.name, Symbol("let", stmt.name_loc, expr=stmt.value, state="pending"))
        elif isinstance(stmt, ast.ParamDecl):
            self.declare_param(stmt, ctx)
        elif isinstance(stmt, ast.NodeDecl):
            self.declare_node(stmt, ctx)
        elif isinstance(stmt, ast.FrameDecl):
            self.declare_frame(stmt, ctx)
        elif isinstance(stmt, ast.DataDecl) and stmt.what in ("mesh", "weights"):
            self.declare_data(stmt, ctx)
        elif isinstance(stmt, ast.FnDecl):
            self.declare(stmt.name, Symbol("fn", stmt.name_loc, self.make_fn(stmt, ctx)))

    def make_fn(self, st: ast.FnDecl, ctx) -> FnV:
        if st.name in ALL_FUNCS or st.name in LOADERS:
            raise self.err(st.name_loc, f"'{st.name}' is a built-in function and cannot be "
                                        "redefined")
        seen = set()
        for p, loc in st.params:
            self.check_new_name(p, loc)
            if p in seen:
                raise self.err(loc, f"'{st.name}' has two parameters named '{p}'")
            seen.add(p)
        return FnV(st.name, tuple(p for p, _ in st.params), st.body, list(ctx.scopes), st.loc)

    def array_shape(self, dims, ctx, what: str, noun: str) -> tuple:
        """The compile-time dimensions of an array declaration."""
        shape = []
        for d in dims:
            n = self.whole(d, ctx, f"{what} size")
            if n < 1:
                raise self.err(d.loc, f"{what} needs at least one {noun}")
            shape.append(n)
        total = math.prod(shape)
        if total > MAX_ARRAY_ELEMENTS:
            raise self.err(dims[0].loc, f"this array has {total} elements; at most "
                                        f"{MAX_ARRAY_ELEMENTS} are allowed")
        return tuple(shape)

    @staticmethod
    def element_names(name: str, shape: tuple):
        """name[0][0], name[0][1], ...: every element of an array, row-major."""
        for idx in itertools.product(*(range(n) for n in shape)):
            yield name + "".join(f"[{i}]" for i in idx)

    def declare_param(self, s: ast.ParamDecl, ctx):
        if s.name in self.symbols:
            self.declare(s.name, Symbol("param", s.name_loc))   # raises: already defined
        size = None
        if len(s.dims) > 1:
            raise self.err(s.dims[1].loc, "a parameter array has one dimension (the parameter "
                                          "vector is flat: declare 'param "
                                          f"{s.name}[N]' and index it 'i * n + j')")
        if s.dims:
            size = self.whole(s.dims[0], ctx, "a parameter array size")
            if size < 1:
                raise self.err(s.dims[0].loc, "a parameter array needs at least one element")
        n = size or 1
        defaults = [0.0] * n
        if s.default is not None:
            v = self.eval(s.default, ctx)
            if isinstance(v, Sc):
                raise self.err(s.default.loc, "a default must be a compile-time constant, but "
                                              f"this depends on {self.describe_dependence(v)}")
            if is_scalar(v):
                defaults = [float(v)] * n
            elif isinstance(v, (TupleV, Affine)) and (size is not None):
                items = v.items if isinstance(v, TupleV) else (v.c if v.is_const() else None)
                if items is None:
                    raise self.err(s.default.loc, "a default must be compile-time numbers")
                if len(items) != n:
                    raise self.err(s.default.loc, f"'{s.name}' has {n} elements but its default "
                                                  f"has {len(items)}")
                defaults = [float(x) for x in items]
            else:
                raise self.err(s.default.loc, f"a default must be a number"
                                              f"{' or a tuple' if size else ''}, not a "
                                              f"{type_name(v)}")
        lo = hi = None
        if s.lo is not None:
            lo = self.const(s.lo, ctx, "a bound")
            hi = self.const(s.hi, ctx, "a bound")
            if lo > hi:
                raise self.err(s.lo.loc, f"the lower bound {_fmt(lo)} is above the upper bound "
                                         f"{_fmt(hi)}")
            for d in defaults:
                if not lo <= d <= hi:
                    raise self.err(s.default.loc if s.default is not None else s.name_loc,
                                   f"the default {_fmt(d)} of '{s.name}' is outside its bounds "
                                   f"[{_fmt(lo)}, {_fmt(hi)}]")
        base = len(self.params)
        for i in range(n):
            name = f"{s.name}[{i}]" if size is not None else s.name
            self.params.append(ir.Param(name, s.kind, defaults[i], lo, hi, s.description,
                                        s.loc.line, self.rel(s.loc.file)))
        value = ParamArray(s.name, base, n) if size is not None else self.S("param", base)
        self.declare(s.name, Symbol("param", s.name_loc, value))

    def declare_node(self, s: ast.NodeDecl, ctx):
        if s.name in self.symbols:
            self.declare(s.name, Symbol("node", s.name_loc), "ghost" if s.ghost else "node")
        if s.dims:
            shape = self.array_shape(s.dims, ctx, "a node array", "node")
            if s.value is not None:
                raise self.err(s.value.loc, "a node array is declared without a value; define "
                                            "its nodes one by one, e.g. in a for loop")
            arr = NodeArray(s.name, [], shape=shape)
            arr.slots = [self.new_slot(n, not s.ghost, s.name_loc, arr)
                         for n in self.element_names(s.name, shape)]
            self.declare(s.name, Symbol("nodearray", s.name_loc, arr))
        else:
            slot = self.new_slot(s.name, not s.ghost, s.name_loc)
            self.declare(s.name, Symbol("node", s.name_loc, slot),
                         "ghost" if s.ghost else "node")

    def declare_frame(self, s: ast.FrameDecl, ctx):
        if s.name in self.symbols:
            self.declare(s.name, Symbol("frame", s.name_loc))
        if s.dims:
            shape = self.array_shape(s.dims, ctx, "a frame array", "frame")
            if s.value is not None:
                raise self.err(s.value.loc, "a frame array is declared without a value; define "
                                            "its frames one by one, e.g. in a for loop")
            arr = NodeArray(s.name, [], shape=shape, frames=True)
            arr.slots = [tuple(self.new_slot(f"{n}.{p}", False, s.name_loc, arr) for p in "oxyz")
                         for n in self.element_names(s.name, shape)]
            self.declare(s.name, Symbol("nodearray", s.name_loc, arr))
            return
        if s.value is None:
            raise self.err(s.loc, f"a frame is declared with its value ('frame {s.name} = "
                                  f"frame(...);') or as an array ('frame {s.name}[N];')")
        slots = [self.new_slot(f"{s.name}.{p}", False, s.name_loc) for p in "oxyz"]
        self.declare(s.name, Symbol("frame", s.name_loc, slots))

    def loader_args(self, s: ast.DataDecl, ctx, want: str):
        e = s.value
        if not isinstance(e, ast.Call) or e.func != want:
            extra = ', column: "name"' if s.what == "weights" else ""
            raise self.err(e.loc, f'a {s.what} is loaded with {want}("file"{extra})')
        if not e.args or not isinstance(e.args[0], ast.Str):
            raise self.err(e.loc, f"{want}() needs the file name as a string")
        path = e.args[0].value
        full = os.path.normpath(os.path.join(os.path.dirname(e.loc.file), path))
        kwargs = {k.name: k for k in e.kwargs}
        extra = [a for a in e.args[1:]]
        if extra:
            raise self.err(extra[0].loc, f"{want}() takes the file name and named arguments")
        self.inputs.append(full)
        return full, kwargs, e

    def declare_data(self, s: ast.DataDecl, ctx):
        if s.what == "mesh":
            full, kwargs, e = self.loader_args(s, ctx, "obj")
            if kwargs:
                k = next(iter(kwargs.values()))
                raise self.err(k.loc, f"obj() has no argument '{k.name}'")
            if s.name in self.symbols:
                self.declare(s.name, Symbol("mesh", s.name_loc))
            mesh = data.read_obj(full, e.args[0].loc)
            arr = NodeArray(s.name, [], mesh=True)
            for i, p in enumerate(mesh.vertices):
                slot = self.new_slot(f"{s.name}[{i}]", True, s.name_loc, arr)
                slot.base.dep = ("fixed", p, None)
                slot.def_loc = s.loc
                arr.slots.append(slot)
            for poly in mesh.polygons:
                refs = [arr.slots[k] for k in poly]
                for k in range(1, len(refs) - 1):
                    self.triangles.append(((refs[0], refs[k], refs[k + 1]), s.loc))
            self.declare(s.name, Symbol("mesh", s.name_loc, arr))
        else:
            full, kwargs, e = self.loader_args(s, ctx, "csv")
            col = kwargs.pop("column", None)
            if kwargs:
                k = next(iter(kwargs.values()))
                raise self.err(k.loc, f"csv() has no argument '{k.name}' (it takes column:)")
            if col is None or not isinstance(col.value, ast.Str):
                raise self.err(e.loc, "weights need a column: csv(\"file\", column: \"name\")")
            if s.name in self.symbols:
                self.declare(s.name, Symbol("weights", s.name_loc))
            w = data.read_weights(full, col.value.value, e.args[0].loc, col.value.loc)
            self.declare(s.name, Symbol("weights", s.name_loc, WeightsV(s.name, w)))

    def run_block(self, stmts, ctx: Ctx):
        for st in stmts:
            if isinstance(st, (ast.Let, ast.FnDecl)):
                ok = self.guard(self.local_let, st, ctx, poison=st.name)
                if not ok:
                    ctx.scopes[-1][st.name] = _FAILED
            else:
                self.guard(self.stmt, st, ctx)

    def local_let(self, st, ctx):
        """A `let` or `fn` inside a block: visible in the rest of the block."""
        scope = ctx.scopes[-1]
        if st.name in scope and scope[st.name] is not _FAILED:
            raise self.err(st.name_loc, f"'{st.name}' is already defined in this block")
        self.check_new_name(st.name, st.name_loc)
        if isinstance(st, ast.FnDecl):
            scope[st.name] = self.make_fn(st, ctx)
            return
        scope[st.name] = self.eval(st.value, Ctx(ctx.scopes, ctx.layer, ctx.layer_name, st.name))

    def stmt(self, st, ctx: Ctx):
        top = not ctx.scopes and ctx.layer is None
        m = getattr(self, "s_" + type(st).__name__)
        m(st, ctx, top)

    def s_Let(self, st, ctx, top):
        sym = self.symbols.get(st.name)
        if sym is not None and sym.kind == "let":
            self.symbol_value(sym, st.name, st.name_loc, ctx)

    def s_FnDecl(self, st, ctx, top):
        """A top-level function was declared beforehand; here its body's names are checked,
        so that a misspelt name is reported even when nothing calls the function (blocks:
        see run_block)."""
        fn = self.declared(st.name, "fn").value
        for kind, name, loc, bound in self.names_used(fn.body, frozenset(fn.params)):
            if name in bound or name in self.poisoned:
                continue
            if kind == "name" and name not in self.symbols and name not in CONSTANTS:
                self.lookup(name, loc, Ctx([{p: None for p in fn.params}]))   # raises
            if kind == "call" and name not in ALL_FUNCS and name not in LOADERS and \
                    name not in self.symbols:
                raise self.err(loc, f"unknown function '{name}'{self.function_hint(name, ctx)}")

    def names_used(self, e, bound):
        """(kind, name, loc, names bound there) for every name and call under e; kind is
        "name" or "call"; comprehensions bind their variables."""
        stack = [(e, bound)]
        while stack:
            x, b = stack.pop()
            if isinstance(x, ast.Name):
                yield "name", x.id, x.loc, b
            elif isinstance(x, ast.Comprehension):
                inner = b | {x.var} | ({x.var2} if x.var2 else set())
                stack.append((x.elem, inner))
                if x.cond is not None:
                    stack.append((x.cond, inner))
                it = x.iterable
                stack.extend((y, b) for y in ([it.lo, it.hi] if isinstance(it, ast.RangeIter)
                                              else [it.expr]))
            elif isinstance(x, ast.Expr):
                if isinstance(x, ast.Call):
                    yield "call", x.func, x.func_loc, b
                for v in vars(x).values():
                    if isinstance(v, ast.Expr):
                        stack.append((v, b))
                    elif isinstance(v, tuple):
                        for y in v:
                            if isinstance(y, ast.Expr):
                                stack.append((y, b))
                            elif isinstance(y, ast.KwArg):
                                stack.append((y.value, b))

    def s_ParamDecl(self, st, ctx, top):
        if not top:
            raise self.err(st.loc, "parameters are declared at the top level of a file")

    def s_Import(self, st, ctx, top):
        raise self.err(st.loc, "imports stand at the top level of a file")

    def s_ModelDecl(self, st, ctx, top):  # pragma: no cover - parser keeps it apart
        pass

    def s_NodeDecl(self, st, ctx, top):
        if not top:
            self.declare_node(st, ctx)
        if st.value is None:
            return
        slot = self.declared(st.name, "node").value
        value = self.eval(st.value, Ctx(ctx.scopes, ctx.layer, ctx.layer_name, st.name))
        self.define_base(slot, value, ctx, st.loc)

    def s_FrameDecl(self, st, ctx, top):
        if not top:
            self.declare_frame(st, ctx)
        if st.dims:
            return
        slots = self.declared(st.name, "frame").value
        value = self.eval(st.value, Ctx(ctx.scopes, ctx.layer, ctx.layer_name, st.name))
        if not isinstance(value, FrameV):
            raise self.err(st.value.loc, f"a frame needs a frame value (frame(...), f.child(...), "
                                         f"rotate(f, ...)), not a {type_name(value)}")
        for slot, part in zip(slots, value.parts()):
            self.define_base(slot, part, ctx, st.loc, st.name)

    def s_DataDecl(self, st, ctx, top):
        if st.what == "landmarks":
            self.landmarks_from_file(st, ctx)
            return
        if not top:
            raise self.err(st.loc, f"a {st.what} is declared at the top level of a file")

    def landmarks_from_file(self, st, ctx):
        full, kwargs, e = self.loader_args(st, ctx, "csv")
        if kwargs:
            k = next(iter(kwargs.values()))
            raise self.err(k.loc, f"csv() of landmarks takes no '{k.name}': the table has the "
                                  "columns name and index")
        arr = self.lookup(st.name, st.name_loc, ctx)
        if not isinstance(arr, NodeArray) or arr.frames or len(arr.dims()) > 1:
            what = type_name(arr)
            if isinstance(arr, NodeArray) and not arr.frames:
                what = "node array of " + " x ".join(map(str, arr.dims()))
            raise self.err(st.name_loc, f"landmarks are read onto a mesh or a one-dimensional "
                                        f"node array, and '{st.name}' is a {what}")
        for name, idx, line in data.read_landmarks(full, e.args[0].loc):
            row = Location(full, line, 1)
            if not 0 <= idx < len(arr.slots):
                raise self.err(row, f"landmark '{name}': index {idx} is out of range for "
                                    f"'{arr.name}' ({len(arr.slots)} nodes)", Note(st.loc, "read here"))
            if not name.isidentifier():
                raise self.err(row, f"landmark name '{name}' is not a valid name",
                               Note(st.loc, "read here"))
            self.add_landmark(name, arr.slots[idx], row, st.loc)

    def add_landmark(self, name, ref, loc, note_loc=None):
        prev = self.landmark_names.get(name)
        if prev is not None:
            raise self.err(loc, f"landmark '{name}' is already defined",
                           Note(prev, "first defined here"))
        self.landmark_names[name] = loc
        self.landmarks.append((name, ref, loc))

    def s_Assign(self, st, ctx, top):
        target = self.lookup(st.name, st.name_loc, Ctx(ctx.scopes, None))
        sym = self.symbols.get(st.name)
        slots = None
        shown = st.name
        if isinstance(target, NodeArray):
            noun = "frame" if target.frames else "node"
            if not st.indices:
                brackets = "".join(f"[{c}]" for c in "ijk"[:len(target.dims())])
                raise self.err(st.name_loc, f"'{st.name}' is a {noun} array: assign its "
                                            f"elements ('{st.name}{brackets} = ...')")
            el = target
            for ix in st.indices:
                if not isinstance(el, NodeArray):
                    n = len(target.dims())
                    raise self.err(ix.loc, f"'{st.name}' has {n} dimension{'s' if n > 1 else ''}"
                                           f", so it takes {n} ind{'ices' if n > 1 else 'ex'}")
                el = self.index_array(el, ix, ctx)
            if isinstance(el, NodeArray):
                dims = el.dims()
                brackets = "".join(f"[{c}]" for c in "ijk"[:len(dims)])
                raise self.err(st.name_loc, f"'{el.name}' is an array of "
                                            f"{' x '.join(map(str, dims))} {noun}s: assign its "
                                            f"elements ('{el.name}{brackets} = ...')")
            is_frame = target.frames
            slots = list(el) if is_frame else [el]
            shown = slots[0].name.rsplit(".", 1)[0] if is_frame else slots[0].name
        elif sym is not None and sym.kind in ("node", "frame") and not st.indices:
            is_frame = sym.kind == "frame"
            slots = list(sym.value) if is_frame else [sym.value]
        elif sym is not None and sym.kind in ("node", "frame"):
            raise self.err(st.indices[0].loc, f"'{st.name}' is a {sym.kind}, not an array: "
                                              "it takes no index")
        else:
            raise self.err(st.name_loc, f"cannot assign to '{st.name}': it is a "
                                        f"{sym.kind if sym else type_name(target)}, not a node")
        value = self.eval(st.value, Ctx(ctx.scopes, ctx.layer, ctx.layer_name, slots[0].name))
        parts = [value]
        if is_frame:
            if not isinstance(value, FrameV):
                raise self.err(st.value.loc, f"'{shown}' is a frame, and this is a "
                                             f"{type_name(value)}")
            parts = list(value.parts())
        for slot, part in zip(slots, parts):
            if ctx.layer is None:
                self.define_base(slot, part, ctx, st.loc, shown if is_frame else None)
            else:
                self.assign_in_layer(slot, part, ctx, st.loc, shown if is_frame else None)

    def s_Layer(self, st, ctx, top):
        if ctx.layer is not None:
            raise self.err(st.loc, "layers cannot be nested")
        if not top:
            raise self.err(st.loc, "a layer stands at the top level of a file")
        prev = self.layer_names.get(st.name)
        if prev is not None:
            raise self.err(st.name_loc, f"layer '{st.name}' is already defined",
                           Note(prev, "first defined here"))
        self.layer_names[st.name] = st.name_loc
        self.layer_count += 1
        inner = Ctx([{}], self.layer_count, st.name, st.name)
        self.run_block(st.body, inner)

    def s_For(self, st, ctx, top):
        bindings = self.iterate(st.var, st.var2, st.iterable, ctx)
        outer = self.where
        try:
            for b in bindings:
                self.where = (outer or ()) + tuple(b.items())
                inner = Ctx(ctx.scopes + [dict(b)], ctx.layer, ctx.layer_name, ctx.owner)
                n = len(self.errors)
                self.run_block(st.body, inner)
                if len(self.errors) > n:
                    break       # one report per loop, not one per iteration
        finally:
            self.where = outer

    def s_If(self, st, ctx, top):
        if self.condition(st.cond, ctx):
            self.run_block(st.then, Ctx(ctx.scopes + [{}], ctx.layer, ctx.layer_name, ctx.owner))
        elif st.orelse:
            self.run_block(st.orelse, Ctx(ctx.scopes + [{}], ctx.layer, ctx.layer_name, ctx.owner))

    def normal_ref(self, e, ctx, what):
        v = self.eval(e, Ctx(ctx.scopes, None, "", ctx.owner))
        ref = v.plain_ref() if isinstance(v, Affine) else None
        if ref is None:
            raise self.err(e.loc, f"{what} takes normal nodes, and this is a "
                                  f"{'vector expression' if is_vec(v) else type_name(v)}")
        slot = ref if isinstance(ref, Slot) else ref.slot
        if slot is None or not slot.normal:
            name = slot.name if slot is not None else "this"
            raise self.err(e.loc, f"'{name}' is a ghost node; only normal nodes may appear in "
                                  f"{what}")
        return slot

    def s_Polygon(self, st, ctx, top):
        n = len(st.items)
        if st.kind == "quad" and n != 4:
            raise self.err(st.loc, f"a quad has four corners ('quad a, b, c, d;'), and this "
                                   f"one has {n}" +
                           (" (a triangle is 'triangle a, b, c;')" if n == 3 else ""))
        if st.kind == "triangle" and n != 3:
            raise self.err(st.loc, f"a triangle has three corners ('triangle a, b, c;'), and "
                                   f"this one has {n}" +
                           (" (four corners make a 'quad a, b, c, d;')" if n == 4 else ""))
        what = "the topology (triangle, quad)"
        slots = [self.normal_ref(x, ctx, what) for x in st.items]
        for i in range(len(slots)):
            for j in range(i + 1, len(slots)):
                if slots[i] is slots[j]:
                    raise self.err(st.items[j].loc, f"'{slots[j].name}' appears twice in this "
                                                    "polygon")
        for k in range(1, len(slots) - 1):
            self.triangles.append(((slots[0], slots[k], slots[k + 1]), st.loc))

    def s_LandmarkDecl(self, st, ctx, top):
        slot = self.normal_ref(st.value, ctx, "a landmark")
        self.add_landmark(st.name, slot, st.name_loc)

    def s_LodDecl(self, st, ctx, top):
        prev = self.lod_names.get(st.name)
        if prev is not None:
            raise self.err(st.name_loc, f"lod '{st.name}' is already defined",
                           Note(prev, "first defined here"))
        v = self.eval(st.value, Ctx(ctx.scopes, None, "", st.name))
        if not isinstance(v, ListV):
            raise self.err(st.value.loc, f"a lod is a list of normal nodes ([a, b, ...] or "
                                         f"[x[i] for i in ...]), not a {type_name(v)}")
        slots = []
        seen = set()
        for item in v.items:
            ref = item.plain_ref() if isinstance(item, Affine) else None
            slot = ref if isinstance(ref, Slot) else getattr(ref, "slot", None)
            if slot is None or not slot.normal:
                raise self.err(st.value.loc, "a lod holds normal nodes only, and this list has "
                                             f"{'a ghost node' if slot else 'a ' + type_name(item)}")
            if id(slot) not in seen:
                seen.add(id(slot))
                slots.append(slot)
        if not slots:
            raise self.err(st.value.loc, f"lod '{st.name}' is empty")
        self.lod_names[st.name] = st.name_loc
        self.lods.append((st.name, slots, st.loc))

    # whole file -------------------------------------------------------------------------------
    def rel(self, path: str) -> str:
        """`path` relative to the main file's directory; "" for the main file itself."""
        got = self.rel_memo.get(path)
        if got is None:
            main_dir = os.path.dirname(self.main_path)
            if os.path.normpath(path) == os.path.normpath(self.main_path):
                got = ""
            else:
                got = os.path.relpath(path, main_dir or ".")
            self.rel_memo[path] = got
        return got

    def run(self, stmts):
        ctx = Ctx([], None)
        for st in stmts:
            name = getattr(st, "name", None)
            self.guard(self.predeclare, st, ctx, poison=name)
        for st in stmts:
            if isinstance(st, ast.ParamDecl):
                continue
            if isinstance(st, ast.DataDecl) and st.what != "landmarks":
                continue
            self.guard(self.stmt, st, ctx)

    def finish(self, name: str) -> ir.Model:
        if not self.errors:       # after another error, an undefined node is its echo
            for slot in self.slots:
                if slot.def_loc is None:
                    name = slot.name
                    if slot.array is not None and slot.array.frames:
                        name = name.rsplit(".", 1)[0]      # a frame's node: name the frame
                    self.errors.append(Diagnostic(slot.decl_loc, f"'{name}' is declared but "
                                                                 "never defined"))
                    if slot.array is not None:
                        break     # one report per array
        if self.errors:
            # A mistake in a function body is met at every call: report it once.
            seen, unique = set(), []
            for d in self.errors:
                key = (d.loc, d.message)
                if key not in seen:
                    seen.add(key)
                    unique.append(d)
            raise DagError(unique)
        return Finisher(self, name).build()


_FAILED = object()
_MISS = object()
_CACHEABLE = (ast.Call, ast.Method, ast.Binary, ast.Tuple)


class Finisher:
    """Numbers the nodes in a topological order (finding cycles) and writes the IR."""

    def __init__(self, el: Elaborator, name: str):
        self.el = el
        self.name = name
        self.table = el.table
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
        el = self.el
        # Names and normal flags.
        all_vars: list[NodeVar] = []
        outputs_vars: list[NodeVar] = []
        for slot in el.slots:
            final = slot.final()
            slot.base.name = slot.name if final is slot.base else f"{slot.name}@base"
            for var in slot.versions:
                var.name = slot.name if var is final else f"{slot.name}@{var.label}"
            final.normal = slot.normal
            all_vars.append(slot.base)
            all_vars.extend(slot.versions)
            if slot.normal:
                outputs_vars.append(final)
        all_vars.extend(el.invented)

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
            nodes.append(ir.Node(var.name, var.normal, dep, loc.line, el.rel(loc.file), loc.col))

        out_index = {id(v): i for i, v in enumerate(outputs_vars)}

        def out(slot):
            return out_index[id(slot.final())]

        model = ir.Model(
            name=self.name,
            source=os.path.basename(el.main_path),
            params=el.params,
            scalars=new_ops,
            nodes=nodes,
            outputs=[v.id for v in outputs_vars],
            triangles=[tuple(out(s) for s in tri) for tri, _ in el.triangles],
            landmarks=[ir.Landmark(n, out(s)) for n, s, _ in el.landmarks],
            lods=[ir.Lod(n, [out(s) for s in slots]) for n, slots, _ in el.lods],
            inputs=list(dict.fromkeys(el.inputs)),
        )
        return model

    def cycle_error(self, cycle: list) -> DagError:
        # Start the report at the node defined first in the file.
        def key(v):
            return (v.loc.file != self.el.main_path, v.loc.line, v.loc.col)
        k = min(range(len(cycle)), key=lambda i: key(cycle[i]))
        cycle = cycle[k:] + cycle[:k]
        # cycle[i] reads cycle[i + 1]
        names = [self.display(v) for v in cycle]
        path = " -> ".join(names + [names[0]])
        notes = [Note(v.loc, f"'{self.display(v)}' is defined here") for v in cycle[1:]]
        return DagError(Diagnostic(cycle[0].loc, f"cycle: {path} (each node depends on the "
                                                 "next)", notes))
