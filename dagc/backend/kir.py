"""The kernel IR: the generated functions as typed expressions and statements.

kernels.py builds it, printer.py is the one place that turns it into C++, and what a
function needs is read from it, never from C++ text: the arguments it uses (`symbols`),
the headers (`features`), the values it defines before their uses (tests).

Expressions
    Sym       a name: a local, an argument, a table, a constant of the file
    Num       a double literal; Int an int literal
    At        base[index]
    Bin       int or pointer arithmetic: `positions + 3 * n`, `kPrepFlat + 4`
    Call      one scalar operation of the SSA (add, mul, sin, selle, ...)
    Cond      test ? a : b
    Cmp       a op b on ints (n >= 0)
    Member    Struct::name (a member of the generated struct)
Statements
    Def       a const local: `const double t0 = ...;`, `double* const jac = ...;`
    Store     target = value;
    ZeroFill  `count` structural zeros at base + offset (std::memset)
    Stream    non-temporal stores of values at base + offset, in pairs (StreamPair)
    Fence     the end of the streamed stores (StreamFence)
    If        if (init; test) { then } else { otherwise }
    For       for (int var = 0; var < count; ++var) { body }
    Block     a commented group of statements (a node, a loop), set apart by a blank line
    Buffer    a local array of doubles: on the stack, or on the heap when large
A Function is a name, a comment, typed arguments and a body.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Iterator, Optional


class Expr:
    __slots__ = ()

    def symbols(self) -> Iterator[str]:
        return iter(())

    def parts(self) -> tuple:
        return ()

    def walk(self) -> Iterator["Expr"]:
        yield self
        for p in self.parts():
            yield from p.walk()


@dataclass(frozen=True, slots=True)
class Sym(Expr):
    name: str

    def symbols(self):
        yield self.name


@dataclass(frozen=True, slots=True)
class Num(Expr):
    value: float


@dataclass(frozen=True, slots=True)
class Int(Expr):
    value: int


@dataclass(frozen=True, slots=True)
class Member(Expr):
    owner: str
    name: str


@dataclass(frozen=True, slots=True)
class At(Expr):
    base: Expr
    index: Expr

    def parts(self):
        return (self.base, self.index)


@dataclass(frozen=True, slots=True)
class Bin(Expr):
    op: str            # "+", "-" or "*"
    a: Expr
    b: Expr

    def parts(self):
        return (self.a, self.b)


@dataclass(frozen=True, slots=True)
class Call(Expr):
    op: str            # an SSA operation (ssa.ARITY)
    args: tuple

    def parts(self):
        return self.args


@dataclass(frozen=True, slots=True)
class Cond(Expr):
    test: Expr
    a: Expr
    b: Expr

    def parts(self):
        return (self.test, self.a, self.b)


@dataclass(frozen=True, slots=True)
class Cmp(Expr):
    op: str            # ">=", "!=", ...
    a: Expr
    b: Expr

    def parts(self):
        return (self.a, self.b)


def expr_symbols(e: Expr) -> Iterator[str]:
    for x in e.walk():
        yield from x.symbols()


def add(*xs) -> Expr:
    """a + b + ..., numbers as Int, 0 dropped: `add(Sym("prep"), 4)`."""
    terms = [Int(x) if isinstance(x, int) else x for x in xs]
    terms = [t for t in terms if not (isinstance(t, Int) and t.value == 0)] or [Int(0)]
    out = terms[0]
    for t in terms[1:]:
        out = Bin("+", out, t)
    return out


def mul(*xs) -> Expr:
    terms = [Int(x) if isinstance(x, int) else x for x in xs]
    out = terms[0]
    for t in terms[1:]:
        out = Bin("*", out, t)
    return out


def at(base, *index) -> Expr:
    """base[i][j]: `at(Sym("kLoop3Rows"), Sym("set"), Sym("i"))`; ints become Int."""
    out = Sym(base) if isinstance(base, str) else base
    for i in index:
        out = At(out, Int(i) if isinstance(i, int) else i)
    return out


# -- statements --------------------------------------------------------------------------

class Stmt:
    __slots__ = ()

    def exprs(self) -> tuple:
        return ()

    def children(self) -> tuple:
        return ()

    def walk(self) -> Iterator["Stmt"]:
        yield self
        for c in self.children():
            yield from c.walk()

    def symbols(self) -> Iterator[str]:
        for e in self.exprs():
            yield from expr_symbols(e)


@dataclass(frozen=True, slots=True)
class Def(Stmt):
    ctype: str         # "const double", "const int", "double* const", ...
    name: str
    value: Expr

    def exprs(self):
        return (self.value,)


@dataclass(frozen=True, slots=True)
class Store(Stmt):
    target: Expr
    value: Expr

    def exprs(self):
        return (self.target, self.value)


@dataclass(frozen=True, slots=True)
class ZeroFill(Stmt):
    base: Expr
    offset: int
    count: int

    def exprs(self):
        return (self.base,)


@dataclass(frozen=True, slots=True)
class Stream(Stmt):
    base: Expr
    offset: int
    values: tuple      # one or two

    def exprs(self):
        return (self.base, *self.values)


@dataclass(frozen=True, slots=True)
class Fence(Stmt):
    comment: str = ""


@dataclass(frozen=True, slots=True)
class If(Stmt):
    test: Expr
    then: tuple
    otherwise: tuple = ()
    init: Optional[Def] = None      # if (init; test)

    def exprs(self):
        return (self.test,) + ((self.init.value,) if self.init else ())

    def children(self):
        return self.then + self.otherwise


@dataclass(frozen=True, slots=True)
class For(Stmt):
    var: str
    count: Expr
    body: tuple

    def exprs(self):
        return (self.count,)

    def children(self):
        return self.body


@dataclass(frozen=True, slots=True)
class Block(Stmt):
    comments: tuple
    body: tuple

    def children(self):
        return self.body


@dataclass(frozen=True, slots=True)
class Buffer(Stmt):
    name: str
    size: Expr
    heap: bool = False

    def exprs(self):
        return (self.size,)


@dataclass(frozen=True)
class Function:
    name: str
    comment: str
    args: tuple        # ((ctype, name), ...)
    body: tuple

    def statements(self) -> Iterator[Stmt]:
        for s in self.body:
            yield from s.walk()

    def symbols(self) -> set:
        """Every name the body uses (an argument it does not use is left unnamed)."""
        out = set()
        for s in self.statements():
            out.update(s.symbols())
            if isinstance(s, If) and s.init is not None:
                out.update(s.init.symbols())
        return out


def features(functions) -> set:
    """What the functions need beyond plain C++: "memset", "stream", "heap", "minmax",
    "cmath" (a <cmath> function or HUGE_VAL)."""
    from .printer import CMATH_OPS
    out = set()
    for fn in functions:
        for s in fn.statements():
            if isinstance(s, ZeroFill):
                out.add("memset")
            elif isinstance(s, (Stream, Fence)):
                out.add("stream")
            elif isinstance(s, Buffer) and s.heap:
                out.add("heap")
            for e in s.exprs():
                for x in e.walk():
                    if isinstance(x, Call):
                        if x.op in ("min", "max"):
                            out.add("minmax")
                        elif x.op in CMATH_OPS:
                            out.add("cmath")
                    elif isinstance(x, Num) and x.value in (float("inf"), -float("inf")):
                        out.add("cmath")
    return out
