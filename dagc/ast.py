"""The abstract syntax tree of a .dag file: frozen dataclasses, each with its Location.

Built by dagc/parser.py from lark's parse tree; read by dagc/sema.py.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Optional

from .diagnostics import Location


@dataclass(frozen=True, eq=False)
class Expr:
    loc: Location


@dataclass(frozen=True, eq=False)
class Num(Expr):
    value: float


@dataclass(frozen=True, eq=False)
class Str(Expr):
    value: str


@dataclass(frozen=True, eq=False)
class Name(Expr):
    id: str


@dataclass(frozen=True, eq=False)
class Tuple(Expr):
    items: tuple


@dataclass(frozen=True, eq=False)
class ListExpr(Expr):
    items: tuple


@dataclass(frozen=True, eq=False)
class Comprehension(Expr):
    elem: Expr
    var: str
    var2: Optional[str]
    iterable: "Iterable"
    cond: Optional[Expr]
    nested: bool = False      # its elements are arrays to flatten: `for ... for ...`


@dataclass(frozen=True, eq=False)
class FnBlock(Expr):
    """A function's block body `{ let a = ...; let b = ...; EXPR }`: the lets in order,
    each visible in the rest of the block, then the value."""
    lets: tuple          # ast.Let
    value: Expr


@dataclass(frozen=True, eq=False)
class KwArg:
    name: str
    value: Expr
    loc: Location


@dataclass(frozen=True, eq=False)
class Call(Expr):
    func: str
    func_loc: Location
    args: tuple          # positional Exprs
    kwargs: tuple        # KwArgs


@dataclass(frozen=True, eq=False)
class Method(Expr):
    obj: Expr
    name: str
    args: tuple
    kwargs: tuple


@dataclass(frozen=True, eq=False)
class Attr(Expr):
    obj: Expr
    name: str


@dataclass(frozen=True, eq=False)
class Index(Expr):
    obj: Expr
    index: Expr


@dataclass(frozen=True, eq=False)
class Unary(Expr):
    op: str              # "neg", "pos", "not"
    operand: Expr


@dataclass(frozen=True, eq=False)
class Binary(Expr):
    op: str              # add sub mul div mod pow eq ne lt le gt ge and or
    left: Expr
    right: Expr


@dataclass(frozen=True, eq=False)
class Cond(Expr):
    """`if c { a } else { b }`: the branch the compile-time condition picks."""
    cond: Expr
    then: Expr
    orelse: Expr


@dataclass(frozen=True, eq=False)
class Iterable:
    loc: Location


@dataclass(frozen=True, eq=False)
class RangeIter(Iterable):
    lo: Expr
    hi: Expr


@dataclass(frozen=True, eq=False)
class ExprIter(Iterable):
    expr: Expr


# Statements ---------------------------------------------------------------------------

@dataclass(frozen=True, eq=False)
class Stmt:
    loc: Location


@dataclass(frozen=True, eq=False)
class ModelDecl(Stmt):
    name: str
    name_loc: Location


@dataclass(frozen=True, eq=False)
class Import(Stmt):
    path: str
    path_loc: Location


@dataclass(frozen=True, eq=False)
class ParamDecl(Stmt):
    name: str
    name_loc: Location
    dims: tuple          # size Exprs, () for a scalar
    kind: str
    default: Optional[Expr]
    lo: Optional[Expr]
    hi: Optional[Expr]
    description: str


@dataclass(frozen=True, eq=False)
class Let(Stmt):
    name: str
    name_loc: Location
    value: Expr


@dataclass(frozen=True, eq=False)
class NodeDecl(Stmt):
    ghost: bool
    name: str
    name_loc: Location
    dims: tuple          # size Exprs, () for one node
    value: Optional[Expr]


@dataclass(frozen=True, eq=False)
class FrameDecl(Stmt):
    name: str
    name_loc: Location
    dims: tuple          # size Exprs, () for one frame
    value: Optional[Expr]


@dataclass(frozen=True, eq=False)
class Assign(Stmt):
    name: str
    name_loc: Location
    indices: tuple       # index Exprs: `a[i][j] = ...`
    value: Expr


@dataclass(frozen=True, eq=False)
class DataDecl(Stmt):
    """mesh / weights / landmarks NAME = loader(...);"""
    what: str            # "mesh", "weights", "landmarks"
    name: str
    name_loc: Location
    value: Expr


@dataclass(frozen=True, eq=False)
class Layer(Stmt):
    name: str
    name_loc: Location
    body: tuple


@dataclass(frozen=True, eq=False)
class For(Stmt):
    var: str
    var2: Optional[str]
    iterable: Iterable
    body: tuple


@dataclass(frozen=True, eq=False)
class If(Stmt):
    cond: Expr
    then: tuple
    orelse: tuple        # () or (If,) or statements of the else block


@dataclass(frozen=True, eq=False)
class Polygon(Stmt):
    kind: str            # "triangle" or "quad"
    items: tuple         # the corners: 3 for a triangle, 4 for a quad (checked later)


@dataclass(frozen=True, eq=False)
class LandmarkDecl(Stmt):
    name: str
    name_loc: Location
    value: Expr


@dataclass(frozen=True, eq=False)
class LodDecl(Stmt):
    name: str
    name_loc: Location
    value: Expr


@dataclass(frozen=True, eq=False)
class FnDecl(Stmt):
    """`fn NAME(a, b) = EXPR;`: a pure function, inlined at every call."""
    name: str
    name_loc: Location
    params: tuple        # (name, Location) per parameter
    body: Expr


@dataclass(frozen=True, eq=False)
class File:
    path: str
    model: Optional[ModelDecl]
    body: tuple
