"""Names: the symbol table of top-level definitions, block scopes, and lookup.

Top-level names (parameters, lets, nodes, frames, arrays, functions, data) are declared
before any statement runs, so a name may be used above its definition; a top-level `let`
is evaluated when first used. Block scopes (loops, ifs, layers, function calls) are dicts
in `Ctx.scopes`, innermost last. A definition that failed is `poisoned` (top level) or
bound to FAILED (blocks): using it raises Poisoned, which reports nothing more, so one
mistake makes one diagnostic.
"""

from __future__ import annotations

import difflib
import math
from dataclasses import dataclass
from typing import Callable, Optional

from .algebra import vref
from .builtins import ALL_FUNCS
from .diagnostics import Location, Note, error, warn
from .values import FnV, FrameV

# Built-in constants: names that mean a number wherever no local name hides them.
CONSTANTS = {"pi": math.pi, "true": True, "false": False}

# What a block binds a name to when its definition failed.
FAILED = object()


class Poisoned(Exception):
    """Raised where a value depends on a definition that already failed (no new message)."""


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


class Scopes:
    """The top-level symbols; lookups through a Ctx's block scopes first."""

    def __init__(self, evaluate: Callable):
        """`evaluate(expr, ctx)`: the value of a top-level let's expression, computed when
        the let is first used (the elaborator's Expressions.eval)."""
        self.symbols: dict[str, Symbol] = {}
        self.poisoned: set[str] = set()     # top-level names whose definition failed
        self.evaluate = evaluate
        # the value of a frame's four Slots (Algebra.frame_of); set by the elaborator
        self.frame_of: Callable = None

    def lookup(self, name: str, loc: Location, ctx: Ctx):
        for scope in reversed(ctx.scopes):
            if name in scope:
                v = scope[name]
                if v is FAILED:
                    raise Poisoned()       # its definition failed and was reported
                if isinstance(v, FnV):
                    raise error(loc, f"'{name}' is a function: call it with arguments "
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
            raise error(loc, f"unknown name '{name}'{hint}")
        return self.symbol_value(sym, name, loc, ctx)

    def symbol_value(self, sym: Symbol, name: str, loc: Location, ctx: Ctx):
        if sym.kind == "let":
            if sym.state == "pending":
                sym.state = "busy"
                try:
                    sym.value = self.evaluate(sym.expr, Ctx([], None, "", name))
                except BaseException:
                    sym.state = "failed"
                    raise
                sym.state = "ready"
            elif sym.state == "busy":
                raise error(sym.loc, f"'{name}' is defined in terms of itself")
            elif sym.state == "failed":
                raise Poisoned()
            return sym.value
        if sym.kind == "node":
            return vref(sym.value.visible(ctx.layer))
        if sym.kind == "frame":
            return self.frame_of(sym.value, ctx.layer)
        if sym.kind == "fn":
            fn = sym.value
            raise error(loc, f"'{name}' is a function: call it with arguments "
                                f"('{name}({', '.join(fn.params)})')")
        return sym.value

    def declared(self, name: str, kind: str) -> Symbol:
        """The symbol a declaration made; Poisoned when the declaration itself failed."""
        sym = self.symbols.get(name)
        if sym is None or sym.kind != kind:
            raise Poisoned()
        return sym

    def check_new_name(self, name: str, loc: Location):
        """A definition that takes a built-in constant's name hides it where the definition
        is visible (models written before 2026-12-15 define `let pi = ...;`): a warning."""
        if name in CONSTANTS:
            warn(loc, f"'{name}' hides the built-in constant '{name}' where this "
                      "definition is visible")

    def declare(self, name: str, sym: Symbol, keyword: str = None):
        self.check_new_name(name, sym.loc)
        prev = self.symbols.get(name)
        if prev is not None and prev.loc == sym.loc:
            raise error(sym.loc, f"'{name}' is declared inside a loop, so every iteration "
                                    f"declares it again; declare an array before the loop "
                                    f"('{keyword or sym.kind} {name}[N];') and assign "
                                    f"'{name}[i]'")
        if prev is not None:
            raise error(sym.loc, f"'{name}' is already defined",
                           Note(prev.loc, f"'{name}' was first defined here"))
        self.symbols[name] = sym
