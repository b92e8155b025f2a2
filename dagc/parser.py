"""Parsing: .dag text -> lark tree -> AST (dagc/ast.py), with friendly syntax errors."""

from __future__ import annotations

import math
import os

from lark import Lark, Token, Transformer, v_args
from lark.exceptions import UnexpectedCharacters, UnexpectedEOF, UnexpectedInput, UnexpectedToken, VisitError

from . import ast
from .diagnostics import Diagnostic, DagError, Location, Note, SOURCES, read_text

GRAMMAR_PATH = os.path.join(os.path.dirname(__file__), "grammar.lark")

KEYWORDS = frozenset(
    "model import param static global local let node ghost frame mesh weights landmarks "
    "layer for in if else triangle quad landmark lod and or not fn".split()
)


def make_parser(strict: bool = False) -> Lark:
    with open(GRAMMAR_PATH, encoding="utf-8") as f:
        grammar = f.read()
    return Lark(grammar, parser="lalr", lexer="contextual", propagate_positions=True,
                maybe_placeholders=True, strict=strict, cache=not strict)


_PARSER = None


def _parser() -> Lark:
    global _PARSER
    if _PARSER is None:
        _PARSER = make_parser()
    return _PARSER


# What users call the terminals in messages.
_TERMINAL_NAMES = {"NAME": "a name", "NUMBER": "a number", "STRING": "a string",
                   "$END": "end of file"}


def _terminal_display(name: str) -> str:
    if name in _TERMINAL_NAMES:
        return _TERMINAL_NAMES[name]
    for t in _parser().terminals:
        if t.name == name and t.pattern.type == "str":
            return "'%s'" % t.pattern.value
    return name.lower()


def _token_display(tok: Token) -> str:
    if tok.type == "$END":
        return "end of file"
    if tok.type in ("NAME",) and tok.value in KEYWORDS:
        return "keyword '%s'" % tok.value
    return "'%s'" % tok.value


class _Builder(Transformer):
    """lark tree -> AST. Every rule has a method; an unknown rule is a bug."""

    def __init__(self, path: str, chain: tuple):
        super().__init__(visit_tokens=False)
        self.path = path
        self.chain = chain

    def __default__(self, data, children, meta):  # pragma: no cover - grammar/AST mismatch
        raise AssertionError(f"parser: no AST builder for rule {data!r}")

    # locations ---------------------------------------------------------------
    def _loc(self, meta) -> Location:
        if getattr(meta, "empty", True):
            return Location(self.path, 0, 0, chain=self.chain)
        return Location(self.path, meta.line, meta.column, meta.end_line, meta.end_column,
                        self.chain)

    def _tloc(self, tok: Token) -> Location:
        return Location(self.path, tok.line, tok.column, tok.end_line, tok.end_column, self.chain)

    def _name(self, tok: Token) -> str:
        if tok.value in KEYWORDS:
            raise DagError(Diagnostic(self._tloc(tok),
                                      f"'{tok.value}' is a reserved keyword and cannot be a name"))
        return str(tok.value)

    def _string(self, tok: Token) -> str:
        body = tok.value[1:-1]
        out = []
        i = 0
        while i < len(body):
            ch = body[i]
            if ch == "\\":
                nxt = body[i + 1]
                if nxt not in "\"\\":
                    loc = Location(self.path, tok.line, tok.column + i + 1, tok.line,
                                   tok.column + i + 3, self.chain)
                    raise DagError(Diagnostic(loc, f"unknown escape '\\{nxt}' in a string "
                                                   "(only \\\" and \\\\ are escapes)"))
                out.append(nxt)
                i += 2
            else:
                out.append(ch)
                i += 1
        return "".join(out)

    # file and statements --------------------------------------------------------
    @v_args(meta=True)
    def start(self, meta, children):
        model = None
        body = []
        for c in children:
            if isinstance(c, ast.ModelDecl):
                model = c
            elif c is not None:
                body.append(c)
        return ast.File(self.path, model, tuple(body))

    @v_args(meta=True)
    def model_decl(self, meta, ch):
        return ast.ModelDecl(self._loc(meta), self._name(ch[0]), self._tloc(ch[0]))

    @v_args(meta=True)
    def import_stmt(self, meta, ch):
        return ast.Import(self._loc(meta), self._string(ch[0]), self._tloc(ch[0]))

    @v_args(meta=True)
    def param_stmt(self, meta, ch):
        name, dims, kind, default, bounds, desc = ch
        lo, hi = bounds if bounds is not None else (None, None)
        return ast.ParamDecl(self._loc(meta), self._name(name), self._tloc(name), dims, kind,
                             default, lo, hi, self._string(desc) if desc is not None else "")

    def param_kind(self, ch):
        return str(ch[0])

    def dims(self, ch):
        return tuple(ch)

    def default(self, ch):
        return ch[0]

    def bounds(self, ch):
        return (ch[0], ch[1])

    @v_args(meta=True)
    def let_stmt(self, meta, ch):
        return ast.Let(self._loc(meta), self._name(ch[0]), self._tloc(ch[0]), ch[1])

    @v_args(meta=True)
    def node_stmt(self, meta, ch):
        return ast.NodeDecl(self._loc(meta), False, self._name(ch[0]), self._tloc(ch[0]), ch[1], ch[2])

    @v_args(meta=True)
    def ghost_stmt(self, meta, ch):
        return ast.NodeDecl(self._loc(meta), True, self._name(ch[0]), self._tloc(ch[0]), ch[1], ch[2])

    @v_args(meta=True)
    def frame_stmt(self, meta, ch):
        return ast.FrameDecl(self._loc(meta), self._name(ch[0]), self._tloc(ch[0]), ch[1], ch[2])

    @v_args(meta=True)
    def assign_stmt(self, meta, ch):
        return ast.Assign(self._loc(meta), self._name(ch[0]), self._tloc(ch[0]), ch[1], ch[2])

    def _data(self, what, meta, ch):
        return ast.DataDecl(self._loc(meta), what, self._name(ch[0]), self._tloc(ch[0]), ch[1])

    @v_args(meta=True)
    def mesh_stmt(self, meta, ch):
        return self._data("mesh", meta, ch)

    @v_args(meta=True)
    def weights_stmt(self, meta, ch):
        return self._data("weights", meta, ch)

    @v_args(meta=True)
    def landmarks_stmt(self, meta, ch):
        return self._data("landmarks", meta, ch)

    @v_args(meta=True)
    def layer_stmt(self, meta, ch):
        return ast.Layer(self._loc(meta), self._name(ch[0]), self._tloc(ch[0]), ch[1])

    def block(self, ch):
        return tuple(c for c in ch if c is not None)

    @v_args(meta=True)
    def for_stmt(self, meta, ch):
        var, var2, it, body = ch
        return ast.For(self._loc(meta), self._name(var),
                       self._name(var2) if var2 is not None else None, it, body)

    @v_args(meta=True)
    def if_stmt(self, meta, ch):
        cond, then, orelse = ch
        if orelse is None:
            orelse = ()
        elif isinstance(orelse, ast.If):
            orelse = (orelse,)
        return ast.If(self._loc(meta), cond, then, orelse)

    @v_args(meta=True)
    def triangle_stmt(self, meta, ch):
        return ast.Polygon(self._loc(meta), "triangle", tuple(ch[0]))

    @v_args(meta=True)
    def quad_stmt(self, meta, ch):
        return ast.Polygon(self._loc(meta), "quad", tuple(ch[0]))

    def corners(self, ch):
        return list(ch)

    @v_args(meta=True)
    def landmark_stmt(self, meta, ch):
        return ast.LandmarkDecl(self._loc(meta), self._name(ch[0]), self._tloc(ch[0]), ch[1])

    @v_args(meta=True)
    def lod_stmt(self, meta, ch):
        return ast.LodDecl(self._loc(meta), self._name(ch[0]), self._tloc(ch[0]), ch[1])

    @v_args(meta=True)
    def fn_block(self, meta, ch):
        return ast.FnBlock(self._loc(meta), tuple(ch[:-1]), ch[-1])

    @v_args(meta=True)
    def fn_stmt(self, meta, ch):
        params = tuple((self._name(t), self._tloc(t)) for t in (ch[1] or ()))
        return ast.FnDecl(self._loc(meta), self._name(ch[0]), self._tloc(ch[0]), params, ch[2])

    def fn_params(self, ch):
        return list(ch)

    @v_args(meta=True)
    def cond_expr(self, meta, ch):
        return ast.Cond(self._loc(meta), ch[0], ch[1], ch[2])

    @v_args(meta=True)
    def range_iter(self, meta, ch):
        return ast.RangeIter(self._loc(meta), ch[0], ch[1])

    @v_args(meta=True)
    def expr_iter(self, meta, ch):
        return ast.ExprIter(self._loc(meta), ch[0])

    # expressions -----------------------------------------------------------------
    def _binary(op):
        @v_args(meta=True)
        def build(self, meta, ch):
            return ast.Binary(self._loc(meta), op, ch[0], ch[1])
        return build

    or_op = _binary("or")
    and_op = _binary("and")
    eq = _binary("eq")
    ne = _binary("ne")
    lt = _binary("lt")
    le = _binary("le")
    gt = _binary("gt")
    ge = _binary("ge")
    add = _binary("add")
    sub = _binary("sub")
    mul = _binary("mul")
    div = _binary("div")
    mod = _binary("mod")
    pow = _binary("pow")

    def _unary(op):
        @v_args(meta=True)
        def build(self, meta, ch):
            return ast.Unary(self._loc(meta), op, ch[0])
        return build

    neg = _unary("neg")
    pos = _unary("pos")
    not_op = _unary("not")

    @v_args(meta=True)
    def attr(self, meta, ch):
        return ast.Attr(self._loc(meta), ch[0], str(ch[1]))

    @v_args(meta=True)
    def method(self, meta, ch):
        args, kwargs = self._split_args(ch[2])
        return ast.Method(self._loc(meta), ch[0], str(ch[1]), args, kwargs)

    @v_args(meta=True)
    def index(self, meta, ch):
        return ast.Index(self._loc(meta), ch[0], ch[1])

    @v_args(meta=True)
    def number(self, meta, ch):
        tok = ch[0]
        value = float(tok.value)
        if not math.isfinite(value):
            raise DagError(Diagnostic(self._tloc(tok), f"the number {tok.value} is not finite "
                                                       "(it overflows a double)"))
        return ast.Num(self._tloc(tok), value)

    @v_args(meta=True)
    def string(self, meta, ch):
        return ast.Str(self._tloc(ch[0]), self._string(ch[0]))

    @v_args(meta=True)
    def name(self, meta, ch):
        return ast.Name(self._tloc(ch[0]), self._name(ch[0]))

    @v_args(meta=True)
    def tuple(self, meta, ch):
        return ast.Tuple(self._loc(meta), tuple(ch))

    def _split_args(self, arglist):
        if arglist is None:
            return (), ()
        args, kwargs = [], []
        for a in arglist:
            if isinstance(a, ast.KwArg):
                kwargs.append(a)
            else:
                if kwargs:
                    raise DagError(Diagnostic(a.loc, "a positional argument cannot follow a "
                                                     "named argument"))
                args.append(a)
        return tuple(args), tuple(kwargs)

    @v_args(meta=True)
    def call(self, meta, ch):
        args, kwargs = self._split_args(ch[1])
        return ast.Call(self._loc(meta), self._name(ch[0]), self._tloc(ch[0]), args, kwargs)

    @v_args(meta=True)
    def frame_call(self, meta, ch):
        args, kwargs = self._split_args(ch[0])
        loc = self._loc(meta)
        return ast.Call(loc, "frame", Location(loc.file, loc.line, loc.col, loc.line, loc.col + 5,
                                               loc.chain), args, kwargs)

    def arglist(self, ch):
        return list(ch)

    @v_args(meta=True)
    def kwarg(self, meta, ch):
        return ast.KwArg(str(ch[0]), ch[1], self._tloc(ch[0]))

    @v_args(meta=True)
    def list(self, meta, ch):
        items = tuple(c for c in ch if c is not None)
        return ast.ListExpr(self._loc(meta), items)

    def comp_for(self, ch):
        return tuple(ch)          # var, var2, iterable, cond

    @v_args(meta=True)
    def comprehension(self, meta, ch):
        """[e for i in A for j in B]: the clauses nest left to right, as Python's, into
        one flat array (the inner comprehensions marked `nested`)."""
        elem, clauses = ch[0], ch[1:]
        loc = self._loc(meta)
        for k, (var, var2, it, cond) in enumerate(reversed(clauses)):
            elem = ast.Comprehension(loc, elem, self._name(var),
                                     self._name(var2) if var2 is not None else None, it,
                                     cond, nested=k > 0)
        return elem


_COMPARISONS = ("==", "!=", "<", "<=", ">", ">=")


def _follows_a_comparison(text: str, pos: int) -> bool:
    """Whether a comparison stands before `pos` in the same expression (not in a group
    of its own): `a < b < c` at the second '<'."""
    depth = 0
    i = pos - 1
    while i >= 0:
        c = text[i]
        if c in ")]":
            depth += 1
        elif c in "([":
            if depth == 0:
                return False
            depth -= 1
        elif depth == 0 and c in ";{},":
            return False
        elif depth == 0 and (c in "<>" or (c == "=" and i > 0 and text[i - 1] in "=!<>")):
            return True
        elif depth == 0 and c == "=":
            return False
        i -= 1
    return False


def _syntax_error(path: str, text: str, exc: UnexpectedInput, chain: tuple) -> Diagnostic:
    line = getattr(exc, "line", 0) or 0
    col = getattr(exc, "column", 0) or 0
    if isinstance(exc, UnexpectedCharacters):
        rest = text[exc.pos_in_stream:exc.pos_in_stream + 2]
        loc = Location(path, line, col, line, col + 1, chain)
        if rest == "/*":
            return Diagnostic(loc, "this block comment is never closed (no '*/' follows)")
        ch = text[exc.pos_in_stream]
        if ch == '"':
            return Diagnostic(loc, "this string is never closed (a '\"' is missing on this line)")
        return Diagnostic(loc, f"unexpected character {ch!r}")
    tok = getattr(exc, "token", None)
    if tok is not None and tok.type != "$END" and text.startswith("/*", tok.start_pos or 0):
        loc = Location(path, tok.line, tok.column, tok.line, tok.column + 2, chain)
        return Diagnostic(loc, "this block comment is never closed (no '*/' follows)")
    expected = sorted(getattr(exc, "expected", None) or getattr(exc, "accepts", None) or [])
    if isinstance(exc, UnexpectedEOF) or (tok is not None and tok.type == "$END"):
        lines = text.splitlines() or [""]
        line = len(lines)
        col = len(lines[-1]) + 1
        found = "end of file"
    else:
        found = _token_display(tok)
    loc = Location(path, line, col, line, col + max(1, len(str(tok)) if tok is not None and
                                                    tok.type != "$END" else 1), chain)
    names = [_terminal_display(e) for e in expected]
    if (tok is not None and tok.type != "$END" and tok.value in _COMPARISONS and
            _follows_a_comparison(text, tok.start_pos)):
        msg = (f"comparisons cannot be chained: write 'a {tok.value} b and b {tok.value} "
               f"c' instead of 'a {tok.value} b {tok.value} c'")
    elif "SEMICOLON" in expected:
        msg = f"expected ';' before {found}"
    elif "RBRACE" in expected and found == "end of file":
        msg = "expected '}' before end of file: a '{' is never closed"
    elif {"NAME", "NUMBER", "LPAR"} <= set(expected):
        msg = f"expected an expression before {found}"
    elif "RPAR" in expected and len(expected) <= 3:
        msg = f"expected ')' before {found}"
    elif names:
        shown = ", ".join(names[:8]) + (", ..." if len(names) > 8 else "")
        msg = f"unexpected {found}; expected one of: {shown}"
    else:
        msg = f"unexpected {found}"
    return Diagnostic(loc, msg)


def parse_text(text: str, path: str, chain: tuple = ()) -> ast.File:
    SOURCES.add(path, text)
    try:
        tree = _parser().parse(text)
    except UnexpectedInput as exc:
        raise DagError(_syntax_error(path, text, exc, chain)) from None
    try:
        return _Builder(path, chain).transform(tree)
    except RecursionError:
        raise DagError(Diagnostic(Location(path, 1, 1, chain=chain),
                                  "this file nests expressions too deeply")) from None
    except VisitError as exc:
        if isinstance(exc.orig_exc, DagError):
            raise exc.orig_exc from None
        raise


def parse_file(path: str, chain: tuple = (), at: Location = None) -> ast.File:
    """A .dag file parsed; `at` is where an import names it (None: the file given)."""
    text = read_text(path, at or Location(path, 0, 0))
    return parse_text(text, path, chain)
