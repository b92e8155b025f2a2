"""Semantic checking and elaboration: statements, AST -> geometric IR (dagc/ir.py).

The elaborator runs the compile-time part of the language (declarations, loops, ifs,
layers, data files, topology, landmarks, lods), applies the layer semantics, and defines
every node from the value of its expression. The parts it is made of:

- dagc/scopes.py: names, the symbol table and block scopes;
- dagc/expressions.py: the value of every expression;
- dagc/algebra.py: scalar folding, vector forms, and the dependency that computes a node;
- dagc/builtins.py: the registry of built-in functions and frame methods;
- dagc/nodes.py: the nodes (slots, versions, invented ghosts);
- dagc/irbuild.py: numbering the nodes and writing the IR.

Errors are collected per statement so that several independent mistakes are reported
together, and a failed definition poisons its name so that it is reported once.
"""

from __future__ import annotations

import itertools
import math
import os
from typing import Optional

from . import ast, data, ir
from .algebra import Algebra, fmt_number
from .builtins import ALL_FUNCS, LOADERS
from .diagnostics import DagError, Diagnostic, Location, Note, error, warn
from .expressions import Expressions
from .irbuild import IRBuilder
from .nodes import NodeGraph, NodeVar, Slot
from .scopes import CONSTANTS, FAILED, Ctx, Poisoned, Scopes, Symbol
from .values import (Affine, FnV, FrameV, ListV, NodeArray, ParamArray, ScalarTable, Sc,
                     TupleV, WeightsV, a_noun, a_type, is_scalar, is_vec,
                     type_name)

MAX_ARRAY_ELEMENTS = 10_000_000


class Elaborator:
    def __init__(self, main_path: str, inputs=(), errors=()):
        """`inputs`: the files read so far (the model and its imports), in order;
        `errors`: diagnostics found before elaboration (in imports), reported first."""
        self.main_path = main_path
        self.errors: list[Diagnostic] = list(errors)
        self.inputs: list[str] = list(inputs)
        self.params: list[ir.Param] = []
        self.graph = NodeGraph()
        self.alg = Algebra(ScalarTable(), self.graph, self.params)
        # Lets are evaluated by the expressions, which look names up in the scopes.
        self.scopes = Scopes(lambda e, ctx: self.x.eval(e, ctx))
        self.x = Expressions(self.alg, self.scopes)
        self.scopes.frame_of = self.alg.frame_of
        self.triangles: list[tuple] = []        # (refs..., loc)
        self.landmarks: list[tuple] = []        # (name, ref, loc)
        self.lods: list[tuple] = []             # (name, [refs], loc)
        self.lod_names: dict[str, Location] = {}
        self.landmark_names: dict[str, Location] = {}
        self.layer_names: dict[str, Location] = {}
        self.layer_count = 0
        self.rel_memo: dict = {}
        self.where = None                  # the enclosing loops' variables: ((name, v), ...)
        # The rule for each kind of statement.
        self.rules = {ast.Let: self.s_Let, ast.FnDecl: self.s_FnDecl,
                      ast.ParamDecl: self.s_ParamDecl, ast.Import: self.s_Import,
                      ast.ModelDecl: self.s_ModelDecl, ast.NodeDecl: self.s_NodeDecl,
                      ast.FrameDecl: self.s_FrameDecl, ast.DataDecl: self.s_DataDecl,
                      ast.Assign: self.s_Assign, ast.Layer: self.s_Layer, ast.For: self.s_For,
                      ast.If: self.s_If, ast.Polygon: self.s_Polygon,
                      ast.LandmarkDecl: self.s_LandmarkDecl, ast.LodDecl: self.s_LodDecl}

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
            self.scopes.poisoned.add(poison)
        return False

    @staticmethod
    def describe_where(where) -> str:
        """The loop variables' values, as 'i = 2, j = 0' (numbers only)."""
        parts = [f"{n} = {fmt_number(v)}" for n, v in where or ()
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
            raise error(loc, f"{msg}; outside a layer a {what} is defined once", note)
        ctx = Ctx(ctx.scopes, ctx.layer, ctx.layer_name, slot.name)
        self.alg.define_var(slot.base, value, ctx, loc)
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
            raise error(loc, f"{msg}; a layer assigns a {what} at most once", note)
        var = NodeVar(slot, ctx.layer_name, loc, ctx.layer)
        var.where = self.where
        inner = Ctx(ctx.scopes, ctx.layer, ctx.layer_name, f"{slot.name}@{ctx.layer_name}")
        self.alg.define_var(var, value, inner, loc)
        slot.versions.append(var)

    def predeclare(self, stmt, ctx):
        """Top-level declarations, so that names may be used above their definition."""
        if isinstance(stmt, ast.Let):
            self.scopes.declare(stmt.name, Symbol("let", stmt.name_loc, expr=stmt.value, state="pending"))
        elif isinstance(stmt, ast.ParamDecl):
            self.declare_param(stmt, ctx)
        elif isinstance(stmt, ast.NodeDecl):
            self.declare_node(stmt, ctx)
        elif isinstance(stmt, ast.FrameDecl):
            self.declare_frame(stmt, ctx)
        elif isinstance(stmt, ast.DataDecl) and stmt.what in ("mesh", "weights"):
            self.declare_data(stmt, ctx)
        elif isinstance(stmt, ast.FnDecl):
            self.scopes.declare(stmt.name, Symbol("fn", stmt.name_loc, self.make_fn(stmt, ctx)))

    def make_fn(self, st: ast.FnDecl, ctx) -> FnV:
        if st.name in LOADERS:
            raise error(st.name_loc, f"'{st.name}' is a built-in function and cannot be "
                                        "redefined")
        if st.name in ALL_FUNCS:
            warn(st.name_loc, f"'{st.name}' hides the built-in function '{st.name}' "
                              "where this definition is visible")
        seen = set()
        for p, loc in st.params:
            self.scopes.check_new_name(p, loc)
            if p in seen:
                raise error(loc, f"'{st.name}' has two parameters named '{p}'")
            seen.add(p)
        return FnV(st.name, tuple(p for p, _ in st.params), st.body, list(ctx.scopes), st.loc)

    def array_shape(self, dims, ctx, what: str, noun: str) -> tuple:
        """The compile-time dimensions of an array declaration."""
        shape = []
        for d in dims:
            n = self.x.whole(d, ctx, f"{what} size")
            if n < 1:
                raise error(d.loc, f"{what} needs at least one {noun}")
            shape.append(n)
        total = math.prod(shape)
        if total > MAX_ARRAY_ELEMENTS:
            raise error(dims[0].loc, f"this array has {total} elements; at most "
                                        f"{MAX_ARRAY_ELEMENTS} are allowed")
        return tuple(shape)

    @staticmethod
    def element_names(name: str, shape: tuple):
        """name[0][0], name[0][1], ...: every element of an array, row-major."""
        for idx in itertools.product(*(range(n) for n in shape)):
            yield name + "".join(f"[{i}]" for i in idx)

    def per_element(self, e, ctx, name: str, size, what: str) -> list:
        """A parameter's default or bound: a number for every element, or for an array a
        tuple with one number per element (`param q[7] : global = 0 in [lo, hi];` with
        tuples lo, hi of 7 joint limits)."""
        n = size or 1
        v = self.x.eval(e, ctx)
        if isinstance(v, Sc):
            raise error(e.loc, f"{what} must be a compile-time constant, but this depends "
                                  f"on {self.alg.describe_dependence(v)}")
        if is_scalar(v):
            return [float(v)] * n
        if isinstance(v, (TupleV, Affine)) and size is not None:
            items = v.items if isinstance(v, TupleV) else (v.c if v.is_const() else None)
            if items is None or not all(is_scalar(x) and not isinstance(x, Sc)
                                        for x in items):
                raise error(e.loc, f"{what} must be compile-time numbers")
            if len(items) != n:
                noun = "its default" if what == "a default" else "this bound"
                raise error(e.loc, f"'{name}' has {n} elements but {noun} has {len(items)}")
            return [float(x) for x in items]
        raise error(e.loc, f"{what} must be a number{' or a tuple' if size else ''}, not "
                              f"{a_type(v)}")

    def declare_param(self, s: ast.ParamDecl, ctx):
        if s.name in self.scopes.symbols:
            self.scopes.declare(s.name, Symbol("param", s.name_loc))   # raises: already defined
        size = None
        if len(s.dims) > 1:
            raise error(s.dims[1].loc, "a parameter array has one dimension (the parameter "
                                          "vector is flat: declare 'param "
                                          f"{s.name}[N]' and index it 'i * n + j')")
        if s.dims:
            size = self.x.whole(s.dims[0], ctx, "a parameter array size")
            if size < 1:
                raise error(s.dims[0].loc, "a parameter array needs at least one element")
        n = size or 1
        defaults = [0.0] * n
        if s.default is not None:
            defaults = self.per_element(s.default, ctx, s.name, size, "a default")
        lo = hi = None
        if s.lo is not None:
            lo = self.per_element(s.lo, ctx, s.name, size, "a bound")
            hi = self.per_element(s.hi, ctx, s.name, size, "a bound")
            for i in range(n):
                if lo[i] > hi[i]:
                    el = f" of '{s.name}[{i}]'" if size is not None and \
                        (len(set(lo)) > 1 or len(set(hi)) > 1) else ""
                    raise error(s.lo.loc, f"the lower bound {fmt_number(lo[i])}{el} is above "
                                             f"the upper bound {fmt_number(hi[i])}")
            for i, d in enumerate(defaults):
                if not lo[i] <= d <= hi[i]:
                    raise error(s.default.loc if s.default is not None else s.name_loc,
                                   f"the default {fmt_number(d)} of '{s.name}"
                                   f"{f'[{i}]' if size is not None else ''}' is outside its "
                                   f"bounds [{fmt_number(lo[i])}, {fmt_number(hi[i])}]")
        base = len(self.params)
        for i in range(n):
            name = f"{s.name}[{i}]" if size is not None else s.name
            self.params.append(ir.Param(name, s.kind, defaults[i],
                                        None if lo is None else lo[i],
                                        None if hi is None else hi[i], s.description,
                                        s.loc.line, self.rel(s.loc.file)))
        value = ParamArray(s.name, base, n) if size is not None else self.alg.S("param", base)
        self.scopes.declare(s.name, Symbol("param", s.name_loc, value))

    def declare_node(self, s: ast.NodeDecl, ctx):
        if s.name in self.scopes.symbols:
            self.scopes.declare(s.name, Symbol("node", s.name_loc), "ghost" if s.ghost else "node")
        if s.dims:
            shape = self.array_shape(s.dims, ctx, "a node array", "node")
            if s.value is not None:
                raise error(s.value.loc, "a node array is declared without a value; define "
                                            "its nodes one by one, e.g. in a for loop")
            arr = NodeArray(s.name, [], shape=shape)
            arr.slots = [self.graph.new_slot(n, not s.ghost, s.name_loc, arr)
                         for n in self.element_names(s.name, shape)]
            self.scopes.declare(s.name, Symbol("nodearray", s.name_loc, arr))
        else:
            slot = self.graph.new_slot(s.name, not s.ghost, s.name_loc)
            self.scopes.declare(s.name, Symbol("node", s.name_loc, slot),
                         "ghost" if s.ghost else "node")

    def declare_frame(self, s: ast.FrameDecl, ctx):
        if s.name in self.scopes.symbols:
            self.scopes.declare(s.name, Symbol("frame", s.name_loc))
        if s.dims:
            shape = self.array_shape(s.dims, ctx, "a frame array", "frame")
            if s.value is not None:
                raise error(s.value.loc, "a frame array is declared without a value; define "
                                            "its frames one by one, e.g. in a for loop")
            arr = NodeArray(s.name, [], shape=shape, frames=True)
            arr.slots = [tuple(self.graph.new_slot(f"{n}.{p}", False, s.name_loc, arr) for p in "oxyz")
                         for n in self.element_names(s.name, shape)]
            self.scopes.declare(s.name, Symbol("nodearray", s.name_loc, arr))
            return
        if s.value is None:
            raise error(s.loc, f"a frame is declared with its value ('frame {s.name} = "
                                  f"frame(...);') or as an array ('frame {s.name}[N];')")
        slots = [self.graph.new_slot(f"{s.name}.{p}", False, s.name_loc) for p in "oxyz"]
        self.scopes.declare(s.name, Symbol("frame", s.name_loc, slots))

    def loader_args(self, s: ast.DataDecl, ctx, want: str):
        e = s.value
        if not isinstance(e, ast.Call) or e.func != want:
            extra = ', column: "name"' if s.what == "weights" else ""
            loaded = "weights are" if s.what == "weights" else f"a {s.what} is"
            raise error(e.loc, f'{loaded} loaded with {want}("file"{extra})')
        if not e.args or not isinstance(e.args[0], ast.Str):
            raise error(e.loc, f"{want}() needs the file name as a string")
        path = e.args[0].value
        full = os.path.normpath(os.path.join(os.path.dirname(e.loc.file), path))
        kwargs = {k.name: k for k in e.kwargs}
        extra = [a for a in e.args[1:]]
        if extra:
            raise error(extra[0].loc, f"{want}() takes the file name and named arguments")
        self.inputs.append(full)
        return full, kwargs, e

    def declare_data(self, s: ast.DataDecl, ctx):
        if s.what == "mesh":
            full, kwargs, e = self.loader_args(s, ctx, "obj")
            if kwargs:
                k = next(iter(kwargs.values()))
                raise error(k.loc, f"obj() has no argument '{k.name}'")
            if s.name in self.scopes.symbols:
                self.scopes.declare(s.name, Symbol("mesh", s.name_loc))
            mesh = data.read_obj(full, e.args[0].loc)
            arr = NodeArray(s.name, [], mesh=True)
            for i, p in enumerate(mesh.vertices):
                slot = self.graph.new_slot(f"{s.name}[{i}]", True, s.name_loc, arr)
                slot.base.dep = ("fixed", p, None)
                slot.def_loc = s.loc
                arr.slots.append(slot)
            for poly in mesh.polygons:
                refs = [arr.slots[k] for k in poly]
                for k in range(1, len(refs) - 1):
                    self.triangles.append(((refs[0], refs[k], refs[k + 1]), s.loc))
            self.scopes.declare(s.name, Symbol("mesh", s.name_loc, arr))
        else:
            full, kwargs, e = self.loader_args(s, ctx, "csv")
            col = kwargs.pop("column", None)
            if kwargs:
                k = next(iter(kwargs.values()))
                raise error(k.loc, f"csv() has no argument '{k.name}' (it takes column:)")
            if col is None or not isinstance(col.value, ast.Str):
                raise error(e.loc, "weights need a column: csv(\"file\", column: \"name\")")
            if s.name in self.scopes.symbols:
                self.scopes.declare(s.name, Symbol("weights", s.name_loc))
            w = data.read_weights(full, col.value.value, e.args[0].loc, col.value.loc)
            self.scopes.declare(s.name, Symbol("weights", s.name_loc, WeightsV(s.name, w)))

    def run_block(self, stmts, ctx: Ctx):
        for st in stmts:
            if isinstance(st, (ast.Let, ast.FnDecl)):
                ok = self.guard(self.local_let, st, ctx, poison=st.name)
                if not ok:
                    ctx.scopes[-1][st.name] = FAILED
            else:
                self.guard(self.stmt, st, ctx)

    def local_let(self, st, ctx):
        """A `let` or `fn` inside a block: visible in the rest of the block."""
        scope = ctx.scopes[-1]
        if st.name in scope and scope[st.name] is not FAILED:
            raise error(st.name_loc, f"'{st.name}' is already defined in this block")
        self.scopes.check_new_name(st.name, st.name_loc)
        if isinstance(st, ast.FnDecl):
            scope[st.name] = self.make_fn(st, ctx)
            return
        scope[st.name] = self.x.eval(st.value, Ctx(ctx.scopes, ctx.layer, ctx.layer_name, st.name))

    def s_Let(self, st, ctx, top):
        sym = self.scopes.symbols.get(st.name)
        if sym is not None and sym.kind == "let":
            self.scopes.symbol_value(sym, st.name, st.name_loc, ctx)

    def s_FnDecl(self, st, ctx, top):
        """A top-level function was declared beforehand; here its body's names are checked,
        so that a misspelt name is reported even when nothing calls the function (blocks:
        see run_block)."""
        fn = self.scopes.declared(st.name, "fn").value
        for kind, name, loc, bound in self.names_used(fn.body, frozenset(fn.params)):
            if name in bound or name in self.scopes.poisoned:
                continue
            if kind == "name" and name not in self.scopes.symbols and name not in CONSTANTS:
                self.scopes.lookup(name, loc, Ctx([{p: None for p in fn.params}]))   # raises
            if kind == "call" and name not in ALL_FUNCS and name not in LOADERS and \
                    name not in self.scopes.symbols:
                raise error(loc, f"unknown function '{name}'{self.x.function_hint(name, ctx)}")

    def names_used(self, e, bound):
        """(kind, name, loc, names bound there) for every name and call under e; kind is
        "name" or "call"; comprehensions bind their variables."""
        stack = [(e, bound)]
        while stack:
            x, b = stack.pop()
            if isinstance(x, ast.Name):
                yield "name", x.id, x.loc, b
            elif isinstance(x, ast.FnBlock):
                # each let is visible in the lets after it and in the value
                seen = b
                for st in x.lets:
                    stack.append((st.value, seen))
                    seen = seen | {st.name}
                stack.append((x.value, seen))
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
            raise error(st.loc, "parameters are declared at the top level of a file")

    def s_Import(self, st, ctx, top):
        raise error(st.loc, "imports stand at the top level of a file")

    def s_ModelDecl(self, st, ctx, top):  # pragma: no cover - parser keeps it apart
        pass

    def s_NodeDecl(self, st, ctx, top):
        if not top:
            self.declare_node(st, ctx)
        if st.value is None:
            return
        slot = self.scopes.declared(st.name, "node").value
        value = self.x.eval(st.value, Ctx(ctx.scopes, ctx.layer, ctx.layer_name, st.name))
        self.define_base(slot, value, ctx, st.loc)

    def s_FrameDecl(self, st, ctx, top):
        if not top:
            self.declare_frame(st, ctx)
        if st.dims:
            return
        slots = self.scopes.declared(st.name, "frame").value
        value = self.x.eval(st.value, Ctx(ctx.scopes, ctx.layer, ctx.layer_name, st.name))
        if not isinstance(value, FrameV):
            raise error(st.value.loc, f"a frame needs a frame value (frame(...), f.child(...), "
                                         f"rotate(f, ...)), not {a_type(value)}")
        for slot, part in zip(slots, value.parts()):
            self.define_base(slot, part, ctx, st.loc, st.name)
        self.alg.define_frame(st.name, slots, value)

    def s_DataDecl(self, st, ctx, top):
        if st.what == "landmarks":
            self.landmarks_from_file(st, ctx)
            return
        if not top:
            declared = "weights are" if st.what == "weights" else f"a {st.what} is"
            raise error(st.loc, f"{declared} declared at the top level of a file")

    def landmarks_from_file(self, st, ctx):
        full, kwargs, e = self.loader_args(st, ctx, "csv")
        if kwargs:
            k = next(iter(kwargs.values()))
            raise error(k.loc, f"csv() of landmarks takes no '{k.name}': the table has the "
                                  "columns name and index")
        arr = self.scopes.lookup(st.name, st.name_loc, ctx)
        if not isinstance(arr, NodeArray) or arr.frames or len(arr.dims()) > 1:
            what = type_name(arr)
            if isinstance(arr, NodeArray) and not arr.frames:
                what = "node array of " + " x ".join(map(str, arr.dims()))
            raise error(st.name_loc, f"landmarks are read onto a mesh or a one-dimensional "
                                        f"node array, and '{st.name}' is {a_noun(what)}")
        for name, idx, line in data.read_landmarks(full, e.args[0].loc):
            row = Location(full, line, 1)
            if not 0 <= idx < len(arr.slots):
                raise error(row, f"landmark '{name}': index {idx} is out of range for "
                                    f"'{arr.name}' ({len(arr.slots)} nodes)", Note(st.loc, "read here"))
            if not name.isidentifier():
                raise error(row, f"landmark name '{name}' is not a valid name",
                               Note(st.loc, "read here"))
            self.add_landmark(name, arr.slots[idx], row, st.loc)

    def add_landmark(self, name, ref, loc, note_loc=None):
        prev = self.landmark_names.get(name)
        if prev is not None:
            raise error(loc, f"landmark '{name}' is already defined",
                           Note(prev, "first defined here"))
        self.landmark_names[name] = loc
        self.landmarks.append((name, ref, loc))

    def s_Assign(self, st, ctx, top):
        target = self.scopes.lookup(st.name, st.name_loc, Ctx(ctx.scopes, None))
        sym = self.scopes.symbols.get(st.name)
        slots = None
        shown = st.name
        if isinstance(target, NodeArray):
            noun = "frame" if target.frames else "node"
            if not st.indices:
                brackets = "".join(f"[{c}]" for c in "ijk"[:len(target.dims())])
                raise error(st.name_loc, f"'{st.name}' is a {noun} array: assign its "
                                            f"elements ('{st.name}{brackets} = ...')")
            el = target
            for ix in st.indices:
                if not isinstance(el, NodeArray):
                    n = len(target.dims())
                    raise error(ix.loc, f"'{st.name}' has {n} dimension{'s' if n > 1 else ''}"
                                           f", so it takes {n} ind{'ices' if n > 1 else 'ex'}")
                el = self.x.index_array(el, ix, ctx)
            if isinstance(el, NodeArray):
                dims = el.dims()
                brackets = "".join(f"[{c}]" for c in "ijk"[:len(dims)])
                raise error(st.name_loc, f"'{el.name}' is an array of "
                                            f"{' x '.join(map(str, dims))} {noun}s: assign its "
                                            f"elements ('{el.name}{brackets} = ...')")
            is_frame = target.frames
            slots = list(el) if is_frame else [el]
            shown = slots[0].name.rsplit(".", 1)[0] if is_frame else slots[0].name
        elif sym is not None and sym.kind in ("node", "frame") and not st.indices:
            is_frame = sym.kind == "frame"
            slots = list(sym.value) if is_frame else [sym.value]
        elif sym is not None and sym.kind in ("node", "frame"):
            raise error(st.indices[0].loc, f"'{st.name}' is a {sym.kind}, not an array: "
                                              "it takes no index")
        else:
            raise error(st.name_loc, f"cannot assign to '{st.name}': it is "
                                        f"{a_noun(sym.kind if sym else type_name(target))}, "
                                        "not a node")
        value = self.x.eval(st.value, Ctx(ctx.scopes, ctx.layer, ctx.layer_name, slots[0].name))
        parts = [value]
        if is_frame:
            if not isinstance(value, FrameV):
                raise error(st.value.loc, f"'{shown}' is a frame, and this is "
                                             f"{a_type(value)}")
            parts = list(value.parts())
        for slot, part in zip(slots, parts):
            if ctx.layer is None:
                self.define_base(slot, part, ctx, st.loc, shown if is_frame else None)
            else:
                self.assign_in_layer(slot, part, ctx, st.loc, shown if is_frame else None)
        if is_frame and ctx.layer is None:
            self.alg.define_frame(st.name, slots, value)

    def s_Layer(self, st, ctx, top):
        if ctx.layer is not None:
            raise error(st.loc, "layers cannot be nested")
        if not top:
            raise error(st.loc, "a layer stands at the top level of a file")
        prev = self.layer_names.get(st.name)
        if prev is not None:
            raise error(st.name_loc, f"layer '{st.name}' is already defined",
                           Note(prev, "first defined here"))
        self.layer_names[st.name] = st.name_loc
        self.layer_count += 1
        inner = Ctx([{}], self.layer_count, st.name, st.name)
        self.run_block(st.body, inner)

    def s_For(self, st, ctx, top):
        bindings = self.x.iterate(st.var, st.var2, st.iterable, ctx)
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
        if self.x.condition(st.cond, ctx):
            self.run_block(st.then, Ctx(ctx.scopes + [{}], ctx.layer, ctx.layer_name, ctx.owner))
        elif st.orelse:
            self.run_block(st.orelse, Ctx(ctx.scopes + [{}], ctx.layer, ctx.layer_name, ctx.owner))

    def normal_ref(self, e, ctx, what):
        v = self.x.eval(e, Ctx(ctx.scopes, None, "", ctx.owner))
        ref = v.plain_ref() if isinstance(v, Affine) else None
        if ref is None:
            raise error(e.loc, f"{what} takes normal nodes, and this is "
                                  f"{'a vector expression' if is_vec(v) else a_type(v)}")
        slot = ref if isinstance(ref, Slot) else ref.slot
        if slot is None or not slot.normal:
            name = slot.name if slot is not None else "this"
            raise error(e.loc, f"'{name}' is a ghost node; only normal nodes may appear in "
                                  f"{what}")
        return slot

    def s_Polygon(self, st, ctx, top):
        n = len(st.items)
        if st.kind == "quad" and n != 4:
            raise error(st.loc, f"a quad has four corners ('quad a, b, c, d;'), and this "
                                   f"one has {n}" +
                           (" (a triangle is 'triangle a, b, c;')" if n == 3 else ""))
        if st.kind == "triangle" and n != 3:
            raise error(st.loc, f"a triangle has three corners ('triangle a, b, c;'), and "
                                   f"this one has {n}" +
                           (" (four corners make a 'quad a, b, c, d;')" if n == 4 else ""))
        what = "the topology (triangle, quad)"
        slots = [self.normal_ref(x, ctx, what) for x in st.items]
        for i in range(len(slots)):
            for j in range(i + 1, len(slots)):
                if slots[i] is slots[j]:
                    raise error(st.items[j].loc, f"'{slots[j].name}' appears twice in this "
                                                    "polygon")
        for k in range(1, len(slots) - 1):
            self.triangles.append(((slots[0], slots[k], slots[k + 1]), st.loc))

    def s_LandmarkDecl(self, st, ctx, top):
        slot = self.normal_ref(st.value, ctx, "a landmark")
        self.add_landmark(st.name, slot, st.name_loc)

    def s_LodDecl(self, st, ctx, top):
        prev = self.lod_names.get(st.name)
        if prev is not None:
            raise error(st.name_loc, f"lod '{st.name}' is already defined",
                           Note(prev, "first defined here"))
        v = self.x.eval(st.value, Ctx(ctx.scopes, None, "", st.name))
        if not isinstance(v, ListV):
            raise error(st.value.loc, f"a lod is a list of normal nodes ([a, b, ...] or "
                                         f"[x[i] for i in ...]), not {a_type(v)}")
        slots = []
        seen = set()
        for item in v.items:
            ref = item.plain_ref() if isinstance(item, Affine) else None
            slot = ref if isinstance(ref, Slot) else getattr(ref, "slot", None)
            if slot is None or not slot.normal:
                raise error(st.value.loc, "a lod holds normal nodes only, and this list has "
                                             f"{'a ghost node' if slot else a_type(item)}")
            if id(slot) not in seen:
                seen.add(id(slot))
                slots.append(slot)
        if not slots:
            raise error(st.value.loc, f"lod '{st.name}' is empty")
        self.lod_names[st.name] = st.name_loc
        self.lods.append((st.name, slots, st.loc))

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
        self.alg.layered = _assigned_in_layers(stmts)
        for st in stmts:
            name = getattr(st, "name", None)
            self.guard(self.predeclare, st, ctx, poison=name)
        for st in stmts:
            if isinstance(st, ast.ParamDecl):
                continue
            if isinstance(st, ast.DataDecl) and st.what != "landmarks":
                continue
            self.guard(self.stmt, st, ctx)

    def stmt(self, st, ctx: Ctx):
        top = not ctx.scopes and ctx.layer is None
        self.rules[type(st)](st, ctx, top)

    def finish(self, name: str) -> ir.Model:
        if not self.errors:       # after another error, an undefined node is its echo
            for slot in self.graph.slots:
                if slot.def_loc is None:
                    shown = slot.name
                    if slot.array is not None and slot.array.frames:
                        shown = shown.rsplit(".", 1)[0]      # a frame's node: name the frame
                    self.errors.append(Diagnostic(slot.decl_loc, f"'{shown}' is declared but "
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
        return IRBuilder(name, self.main_path, self.alg.table, self.graph, self.params,
                         self.triangles, self.landmarks, self.lods, self.inputs,
                         self.rel).build()


def _assigned_in_layers(stmts) -> set:
    """The names a layer assigns, anywhere in its body (frames among them)."""
    out = set()

    def walk(body, in_layer):
        for st in body:
            if isinstance(st, ast.Layer):
                walk(st.body, True)
            elif isinstance(st, ast.For):
                walk(st.body, in_layer)
            elif isinstance(st, ast.If):
                walk(st.then, in_layer)
                walk(st.orelse, in_layer)
            elif in_layer and isinstance(st, (ast.Assign, ast.FrameDecl)):
                out.add(st.name)
    walk(stmts, False)
    return out
