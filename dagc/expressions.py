"""Expressions: the value of every expression of the language, in a context.

Names resolve through the scopes (dagc/scopes.py); operators and vector forms go to the
algebra (dagc/algebra.py); calls to the built-ins' registry (dagc/builtins.py) or to the
model's own functions, inlined here. Loop-invariant expressions are evaluated once per
layer context. Everything a loop, a condition, an index or a size needs is checked to be
a compile-time value here (`whole`, `const`, `condition`, `iterate`).
"""

from __future__ import annotations

import difflib

from . import ast
from .algebra import ZERO3, Algebra, fmt_number, vref
from .builtins import ALL_FUNCS, FRAME_METHODS, REGISTRY
from .diagnostics import DagError, Note, error
from .scopes import FAILED, Ctx, Poisoned, Scopes
from .values import (FnV, FrameV, ListV, Mat, NodeArray, ParamArray, Pending, Sc, StrV,
                     TupleV, WeightsV, is_scalar, is_vec, a_type, type_name)

MAX_LOOP_ITERATIONS = 10_000_000

_MISS = object()
_CACHEABLE = (ast.Call, ast.Method, ast.Binary, ast.Tuple)


class Expressions:
    def __init__(self, alg: Algebra, scopes: Scopes):
        self.alg = alg
        self.scopes = scopes
        self.invariant: dict = {}          # (id(expr), layer) -> value
        self.free: dict = {}               # id(expr) -> free names
        self.invariant_keep: list = []     # keeps the keyed expressions alive
        self.calls: list = []              # the functions being inlined, innermost last
        # The rule for each kind of expression.
        self.rules = {ast.Num: self.e_Num, ast.Str: self.e_Str, ast.Name: self.e_Name,
                      ast.Tuple: self.e_Tuple, ast.Cond: self.e_Cond,
                      ast.FnBlock: self.e_FnBlock,
                      ast.ListExpr: self.e_ListExpr, ast.Comprehension: self.e_Comprehension,
                      ast.Unary: self.e_Unary, ast.Binary: self.e_Binary,
                      ast.Attr: self.e_Attr, ast.Method: self.e_Method,
                      ast.Index: self.e_Index, ast.Call: self.e_Call}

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
                    hit = self.rules[t](e, ctx)
                    self.invariant[key] = hit
                    self.invariant_keep.append(e)
                return hit
        return self.rules[t](e, ctx)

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

    def e_FnBlock(self, e, ctx):
        scope: dict = {}
        inner = Ctx(ctx.scopes + [scope], ctx.layer, ctx.layer_name, ctx.owner)
        for st in e.lets:
            self.scopes.check_new_name(st.name, st.name_loc)
            if st.name in scope:
                raise error(st.name_loc, f"'{st.name}' is already bound in this block")
            scope[st.name] = self.eval(st.value, inner)
        return self.eval(e.value, inner)

    def e_Num(self, e, ctx):
        return e.value

    def e_Str(self, e, ctx):
        return StrV(e.value)

    def e_Name(self, e, ctx):
        return self.scopes.lookup(e.id, e.loc, ctx)

    def e_Tuple(self, e, ctx):
        vals = [self.eval(x, ctx) for x in e.items]
        for x, v in zip(e.items, vals):
            if not is_scalar(v):
                raise error(x.loc, f"a tuple holds scalars, but this is {a_type(v)}")
        if len(vals) == 3:
            return self.alg.vec_from_items(vals)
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
            v = self.eval(e.elem, inner)
            if e.nested:
                out.extend(v.items)      # the inner clause's array (parser.comprehension)
            else:
                out.append(v)
        return ListV(tuple(out))

    def condition(self, e, ctx) -> bool:
        v = self.eval(e, ctx)
        if not isinstance(v, bool):
            if isinstance(v, Sc):
                raise error(e.loc, "a condition must be known at compile time, but this "
                                      f"depends on {self.alg.describe_dependence(v)}")
            raise error(e.loc, f"a condition must be true or false (a comparison), "
                                  f"not {a_type(v)}")
        return v

    def const(self, e, ctx, what="this value") -> float:
        v = self.eval(e, ctx)
        if isinstance(v, Sc):
            raise error(e.loc, f"{what} must be a compile-time constant, but it depends on "
                                  f"{self.alg.describe_dependence(v)}")
        if not is_scalar(v):
            raise error(e.loc, f"{what} must be a number, not {a_type(v)}")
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
            raise error(e.loc, f"{what} must be a whole number, not {fmt_number(v)}")
        return int(v)

    def e_Unary(self, e, ctx):
        v = self.eval(e.operand, ctx)
        if e.op == "not":
            if not isinstance(v, bool):
                raise error(e.operand.loc, f"'not' needs true or false, not {a_type(v)}")
            return not v
        if e.op == "pos":
            if not (is_scalar(v) or is_vec(v)):
                raise error(e.loc, f"unary '+' needs a scalar or vec3, not {a_type(v)}")
            return v
        if is_scalar(v):
            return self.alg.sneg(v)
        if is_vec(v):
            return self.alg.vscale(-1.0, v, ctx, e.loc)
        if isinstance(v, Mat):
            return Mat(tuple(self.alg.sneg(x) for x in v.items))
        raise error(e.loc, f"cannot negate {a_type(v)}")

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
                raise error(e.left.loc, f"'{op}' needs true or false, not {a_type(a)}")
            if (op == "and" and not a) or (op == "or" and a):
                return a
            b = self.eval(e.right, ctx)
            if not isinstance(b, bool):
                raise error(e.right.loc, f"'{op}' needs true or false, not {a_type(b)}")
            return b
        a = self.eval(e.left, ctx)
        b = self.eval(e.right, ctx)
        for side, v in ((e.left, a), (e.right, b)):
            if isinstance(v, TupleV):
                raise error(side.loc, f"a tuple of {len(v.items)} values is not a vec3 "
                                         "(only parameter defaults may have other lengths)")
        if op in self.CMP:
            for side, v in ((e.left, a), (e.right, b)):
                if isinstance(v, Sc):
                    raise error(side.loc, "comparisons are made at compile time, but this "
                                             f"depends on {self.alg.describe_dependence(v)}")
                if not is_scalar(v):
                    raise error(side.loc, f"'{self.SYMBOL[op]}' compares numbers, not "
                                             f"{a_type(v)}")
            return self.CMP[op](float(a), float(b))
        if is_scalar(a) and is_scalar(b):
            return self.alg.sop(op, a, b, e.loc)
        if op in ("add", "sub") and is_vec(a) and is_vec(b):
            return self.alg.vadd(a, b, ctx, e.loc, 1.0 if op == "add" else -1.0)
        if op == "mul":
            if is_scalar(a) and is_vec(b):
                return self.alg.vscale(a, b, ctx, e.loc)
            if is_vec(a) and is_scalar(b):
                return self.alg.vscale(b, a, ctx, e.loc)
            if isinstance(a, Mat) and is_vec(b):
                return self.alg.point_map("affine", b, {"M": a.items, "t": ZERO3}, e.loc)
            if isinstance(a, Mat) and isinstance(b, Mat):
                return self.alg.matmul(a, b, e.loc)
            if is_scalar(a) and isinstance(b, Mat):
                return Mat(tuple(self.alg.sop("mul", a, x, e.loc) for x in b.items))
            if isinstance(a, Mat) and is_scalar(b):
                return Mat(tuple(self.alg.sop("mul", x, b, e.loc) for x in a.items))
        if op == "div" and is_vec(a) and is_scalar(b):
            return self.alg.vscale(self.alg.sop("div", 1.0, b, e.loc), a, ctx, e.loc)
        if op in ("add", "sub") and isinstance(a, Mat) and isinstance(b, Mat):
            return Mat(tuple(self.alg.sop(op, x, y, e.loc) for x, y in zip(a.items, b.items)))
        if isinstance(a, FrameV) or isinstance(b, FrameV):
            raise error(e.loc, f"'{self.SYMBOL[op]}' does not apply to frames; use "
                                  "translate(f, v), rotate(f, ...) or f.at(u, v, w)")
        raise error(e.loc, f"'{self.SYMBOL[op]}' cannot combine {a_type(a)} and "
                              f"{a_type(b)}")

    def e_Attr(self, e, ctx):
        v = self.eval(e.obj, ctx)
        name = e.name
        if isinstance(v, FrameV):
            if name in ("o", "x", "y", "z"):
                return getattr(v, name)
            if name in ("axis_x", "axis_y", "axis_z"):
                return self.alg.vadd(getattr(v, name[-1]), v.o, ctx, e.loc, -1.0)
            raise error(e.loc, f"a frame has no '{name}' (it has o, x, y, z, axis_x, axis_y, "
                                  "axis_z, at(u, v, w) and child(u, v, w))")
        if is_vec(v):
            if name in ("x", "y", "z"):
                return self.alg.components(v, ctx, e.loc)["xyz".index(name)]
            raise error(e.loc, f"a vec3 has no '{name}' (it has x, y, z)")
        raise error(e.loc, f"{a_type(v)} has no attribute '{name}'")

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
            raise error(index.loc, f"index {i} is out of range for '{arr.name}' ({what}: "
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
            return self.alg.frame_of(el, ctx.layer)
        return vref(el.visible(ctx.layer))

    def e_Method(self, e, ctx):
        v = self.eval(e.obj, ctx)
        method = FRAME_METHODS.get(e.name)
        if not isinstance(v, FrameV) or method is None:
            if isinstance(v, FrameV):
                close = difflib.get_close_matches(e.name, list(FRAME_METHODS), n=1)
                hint = f"; did you mean '{close[0]}'?" if close else ""
                raise error(e.loc, f"a frame has no method '{e.name}' (it has at, child, "
                                   f"rotate_x, rotate_y and rotate_z){hint}")
            raise error(e.loc, f"{a_type(v)} has no method '{e.name}'")
        return method(self, v, e, ctx)

    def e_Call(self, e: ast.Call, ctx):
        f = e.func
        for scope in reversed(ctx.scopes):
            if f in scope:
                v = scope[f]
                if v is FAILED:
                    raise Poisoned()
                if isinstance(v, FnV):
                    return self.call_fn(v, e, ctx)
                raise error(e.func_loc, f"'{f}' is {a_type(v)}, not a function")
        sym = self.scopes.symbols.get(f)
        if sym is not None and sym.kind == "fn":   # a user's function hides a built-in
            return self.call_fn(sym.value, e, ctx)
        builtin = REGISTRY.get(f)
        if builtin is not None:
            return builtin.call(self, e, ctx)
        if sym is not None:
            raise error(e.func_loc, f"'{f}' is a {sym.kind}, not a function")
        if f in self.scopes.poisoned:
            raise Poisoned()
        raise error(e.func_loc, f"unknown function '{f}'{self.function_hint(f, ctx)}")

    def e_Index(self, e, ctx):
        v = self.eval(e.obj, ctx)
        if isinstance(v, NodeArray):
            return self.element_value(self.index_array(v, e.index, ctx), ctx)
        if isinstance(v, ParamArray):
            i = self.whole(e.index, ctx)
            if not 0 <= i < v.size:
                raise error(e.index.loc, f"index {i} is out of range for parameter '{v.name}' "
                                            f"(size {v.size}: 0..{v.size - 1})")
            return self.alg.S("param", v.base + i)
        if isinstance(v, ListV):
            i = self.whole(e.index, ctx)
            if not 0 <= i < len(v.items):
                raise error(e.index.loc, f"index {i} is out of range (the array has "
                                            f"{len(v.items)} elements)")
            return v.items[i]
        if isinstance(v, WeightsV):
            i = self.whole(e.index, ctx)
            return v.weights.get(i, 0.0)
        raise error(e.loc, f"{a_type(v)} cannot be indexed")

    def function_hint(self, f: str, ctx) -> str:
        names = set(ALL_FUNCS) | {n for n, s in self.scopes.symbols.items() if s.kind == "fn"}
        for scope in ctx.scopes:
            names |= {n for n, v in scope.items() if isinstance(v, FnV)}
        close = difflib.get_close_matches(f, sorted(names), n=1)
        return f"; did you mean '{close[0]}'?" if close else ""

    def call_fn(self, fn: FnV, e: ast.Call, ctx):
        """Inline a user function: its body with the parameters bound to the arguments."""
        if fn in self.calls:
            chain = " -> ".join(g.name for g in self.calls[self.calls.index(fn):])
            raise error(e.func_loc, f"'{fn.name}' calls itself ({chain} -> {fn.name}); a "
                                       "function is inlined where it is called, so it cannot "
                                       "be recursive")
        n = len(fn.params)
        if len(e.args) > n:
            raise error(e.args[n].loc, f"{fn.name}() takes {n} argument"
                                          f"{'' if n == 1 else 's'} ({', '.join(fn.params)}), "
                                          f"but {len(e.args) + len(e.kwargs)} were given")
        got = dict(zip(fn.params, e.args))
        for kw in e.kwargs:
            if kw.name not in fn.params:
                close = difflib.get_close_matches(kw.name, fn.params, n=1)
                hint = f"; did you mean '{close[0]}'?" if close else \
                    f" (its arguments: {', '.join(fn.params) or 'none'})"
                raise error(kw.loc, f"{fn.name}() has no argument '{kw.name}'{hint}")
            if kw.name in got:
                raise error(kw.loc, f"{fn.name}() got the argument '{kw.name}' twice")
            got[kw.name] = kw.value
        for p in fn.params:
            if p not in got:
                raise error(e.loc, f"{fn.name}() is missing the argument '{p}'")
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

    def iterate(self, var, var2, it, ctx):
        self.scopes.check_new_name(var, it.loc)
        if var2 is not None:
            self.scopes.check_new_name(var2, it.loc)
        if isinstance(it, ast.RangeIter):
            lo = self.whole(it.lo, ctx, "a range bound")
            hi = self.whole(it.hi, ctx, "a range bound")
            if hi - lo > MAX_LOOP_ITERATIONS:
                raise error(it.loc, f"this range has {hi - lo} steps; at most "
                                       f"{MAX_LOOP_ITERATIONS} are allowed")
            if var2 is not None:
                raise error(it.loc, "a range gives one value per step: use 'for i in a..b'")
            return [{var: float(i)} for i in range(lo, hi)]
        v = self.eval(it.expr, ctx)
        if isinstance(v, WeightsV):
            if var2 is None:
                return [{var: float(i)} for i in v.weights]
            return [{var: float(i), var2: w} for i, w in v.weights.items()]
        if isinstance(v, NodeArray):
            if var2 is not None:
                raise error(it.loc, f"iterating over {type_name(v)} '{v.name}' gives its "
                                       "indices: use 'for i in ...'")
            return [{var: float(i)} for i in range(v.dims()[0])]
        if isinstance(v, ListV):
            if var2 is None:
                return [{var: x} for x in v.items]
            return [{var: float(i), var2: x} for i, x in enumerate(v.items)]
        if isinstance(v, Sc):
            raise error(it.expr.loc, "a loop runs at compile time, but this depends on "
                                        f"{self.alg.describe_dependence(v)}")
        raise error(it.expr.loc, f"cannot iterate over {a_type(v)} (use a range a..b, "
                                    "weights, a mesh, a node array or an array)")
