"""The printer: the kernel IR (kir.py) as C++, laid out as clang-format's Google style
would lay it out. The one place where the back end's functions become text."""

from __future__ import annotations

from . import kir
from .names import cpp_comment, cpp_double

LINE = 80

_CALL = {"sin": "std::sin", "cos": "std::cos", "tan": "std::tan", "asin": "std::asin",
         "acos": "std::acos", "atan": "std::atan", "exp": "std::exp", "log": "std::log",
         "sqrt": "std::sqrt", "abs": "std::abs", "trunc": "std::trunc", "pow": "std::pow",
         "mod": "std::fmod", "min": "std::min", "max": "std::max", "atan2": "std::atan2"}
_INFIX = {"add": "+", "sub": "-", "mul": "*", "div": "/"}
CMATH_OPS = frozenset(op for op, fn in _CALL.items() if op not in ("min", "max"))


def expression(op: str, a: list) -> str:
    """C++ for one operation on operand texts (names, literals, table reads).

    >>> expression("mul", ["a", "0.5"]), expression("atan2", ["y", "x"])
    ('a * 0.5', 'std::atan2(y, x)')
    >>> expression("selle", ["a", "b", "x", "0.0"])
    'a <= b ? x : 0.0'
    """
    if op in _INFIX:
        return f"{a[0]} {_INFIX[op]} {a[1]}"
    if op == "neg":
        return f"-({a[0]})" if a[0].startswith("-") else f"-{a[0]}"
    if op in _CALL:
        return f"{_CALL[op]}({', '.join(a)})"
    if op == "sign":
        return f"{a[0]} > 0.0 ? 1.0 : ({a[0]} < 0.0 ? -1.0 : 0.0)"
    if op == "selle":
        return f"{a[0]} <= {a[1]} ? {a[2]} : {a[3]}"
    if op == "selge":
        return f"{a[0]} >= {a[1]} ? {a[2]} : {a[3]}"
    raise ValueError(f"no C++ for {op!r}")  # pragma: no cover


_PRECEDENCE = {"+": 1, "-": 1, "*": 2}


def expr(e: kir.Expr, outer: int = 0) -> str:
    """An expression as C++ (`outer`: the precedence of the operator around it)."""
    t = type(e)
    if t is kir.Sym:
        return e.name
    if t is kir.Num:
        return cpp_double(e.value)
    if t is kir.Int:
        return str(e.value)
    if t is kir.At:
        return f"{expr(e.base, 3)}[{expr(e.index)}]"
    if t is kir.Call:
        return expression(e.op, [expr(a) for a in e.args])
    if t is kir.Bin:
        p = _PRECEDENCE[e.op]
        text = f"{expr(e.a, p)} {e.op} {expr(e.b, p + (e.op == '-'))}"
        return f"({text})" if p < outer else text
    if t is kir.Member:
        return f"{e.owner}::{e.name}"
    if t is kir.Cond:
        text = f"{expr(e.test, 1)} ? {expr(e.a, 1)} : {expr(e.b, 1)}"
        return f"({text})" if outer else text
    if t is kir.Cmp:
        return f"{expr(e.a, 1)} {e.op} {expr(e.b, 1)}"
    raise TypeError(f"no C++ for {e!r}")  # pragma: no cover


def wrap(line: str, indent: int) -> str:
    """One statement at `indent`, broken after `=` like clang-format when too long.

    >>> print(wrap("const double a = b * c;", 2))
      const double a = b * c;
    >>> print(wrap("const double " + "a" * 40 + " = " + "b" * 30 + " * c;", 2))
      const double aaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaa =
          bbbbbbbbbbbbbbbbbbbbbbbbbbbbbb * c;
    """
    pad = " " * indent
    if "\n" in line:          # laid out already (a conditional on two lines)
        return "\n".join(pad + x for x in line.split("\n"))
    if len(pad) + len(line) <= LINE or " = " not in line:
        return pad + line
    head, tail = line.split(" = ", 1)
    cont = pad + " " * (len(line) - len(line.lstrip()) + 4)
    if len(cont) + len(tail) <= LINE:
        return f"{pad}{head} =\n{cont}{tail}"
    # Break the right-hand side at its operators (rare: very long names).
    parts = tail.split(" ")
    out_lines = [f"{pad}{head} ="]
    cur = cont
    for p in parts:
        if cur.strip() and len(cur) + 1 + len(p) > LINE:
            out_lines.append(cur.rstrip())
            cur = cont + p
        else:
            cur = cur + (" " if cur.strip() else "") + p
    out_lines.append(cur)
    return "\n".join(out_lines)


def signature(prefix: str, args: str, suffix: str = " {") -> str:
    """A function head broken like clang-format's Google style when too long.

    >>> print(signature("void F(", "int a, int b"))
    void F(int a, int b) {
    """
    one = f"{prefix}{args}){suffix}"
    if len(one) <= LINE:
        return one
    parts = [a.strip() for a in args.split(",")]
    pad = " " * len(prefix)
    if all(len(pad) + len(p) + 2 + len(suffix) <= LINE for p in parts):
        lines, cur = [], prefix
        for i, p in enumerate(parts):
            tail = "," if i < len(parts) - 1 else ")" + suffix
            piece = p + tail
            if cur not in (prefix,) and len(cur) + 1 + len(piece) > LINE:
                lines.append(cur.rstrip())
                cur = pad + piece
            else:
                cur = cur + ("" if cur == prefix else " ") + piece
        lines.append(cur)
        return "\n".join(lines)
    pad = "    "
    lines, cur = [prefix.rstrip()], pad
    for i, p in enumerate(parts):
        tail = "," if i < len(parts) - 1 else ")" + suffix
        piece = p + tail
        if cur.strip() and len(cur) + 1 + len(piece) > LINE:
            lines.append(cur.rstrip())
            cur = pad + piece
        else:
            cur = cur + (" " if cur.strip() else "") + piece
    lines.append(cur)
    return "\n".join(lines)


def _at(base: kir.Expr, offset: int) -> str:
    return expr(kir.add(base, offset))


def _def(s: kir.Def, indent: int) -> list:
    line = f"{s.ctype} {s.name} = {expr(s.value)};"
    v = s.value
    if isinstance(v, kir.Cond) and indent + len(line) > LINE:
        # The conditional on two lines, `:` under `?`, as clang-format lays it out.
        head = f"{s.ctype} {s.name} = {expr(v.test, 1)} ? "
        return [wrap(f"{head}{expr(v.a, 1)}\n{' ' * (len(head) - 2)}: {expr(v.b, 1)};",
                     indent)]
    return [wrap(line, indent)]


def statement(s: kir.Stmt, indent: int) -> list:
    """The lines of one statement at `indent` columns."""
    pad = " " * indent
    t = type(s)
    if t is kir.Def:
        return _def(s, indent)
    if t is kir.Store:
        return [wrap(f"{expr(s.target)} = {expr(s.value)};", indent)]
    if t is kir.ZeroFill:
        size = f"{s.count} * sizeof(double)" if s.count > 1 else "sizeof(double)"
        return [f"{pad}std::memset({_at(s.base, s.offset)}, 0, {size});"]
    if t is kir.Stream:
        if len(s.values) == 2:
            return [wrap(f"StreamPair({_at(s.base, s.offset)}, {expr(s.values[0])}, "
                         f"{expr(s.values[1])});", indent)]
        return [wrap(f"StreamOne({_at(s.base, s.offset)}, {expr(s.values[0])});", indent)]
    if t is kir.Fence:
        return [f"{pad}StreamFence();" + (f"  // {cpp_comment(s.comment)}" if s.comment else "")]
    if t is kir.If:
        if s.init is not None:
            head = f"if ({s.init.ctype} {s.init.name} = {expr(s.init.value)}; {expr(s.test)}) {{"
        else:
            head = f"if ({expr(s.test)}) {{"
        out = [pad + head] + statements(s.then, indent + 2)
        if s.otherwise:
            out += [pad + "} else {"] + statements(s.otherwise, indent + 2)
        return out + [pad + "}"]
    if t is kir.For:
        v = s.var
        return ([f"{pad}for (int {v} = 0; {v} < {expr(s.count)}; ++{v}) {{"] +
                statements(s.body, indent + 2) + [pad + "}"])
    if t is kir.Buffer:
        if not s.heap:
            return [f"{pad}double {s.name}[{expr(s.size)}];"]
        return [wrap(f"std::unique_ptr<double[]> {s.name}_storage(new double[{expr(s.size)}]);",
                     indent),
                f"{pad}double* const {s.name} = {s.name}_storage.get();"]
    if t is kir.Block:
        return ([f"{pad}// {cpp_comment(c)}" for c in s.comments] +
                statements(s.body, indent))
    raise TypeError(f"no C++ for {s!r}")  # pragma: no cover


def statements(stmts, indent: int) -> list:
    """Statements in order; each Block set apart from what comes before it by a blank
    line."""
    out = []
    for s in stmts:
        if isinstance(s, kir.Block) and out:
            out.append("")
        out.extend(statement(s, indent))
    return out


def arguments(fn: kir.Function) -> str:
    """The argument list; an argument the body does not use keeps its name in a comment."""
    used = fn.symbols()
    return ", ".join(f"{ctype} {name}" if name in used else f"{ctype} /*{name}*/"
                     for ctype, name in fn.args)


def function(fn: kir.Function) -> str:
    """A whole function: its comment, head and body."""
    head = [f"// {cpp_comment(fn.comment)}"] if fn.comment else []
    if not fn.body:
        return "\n".join(head + [signature(f"void {fn.name}(", arguments(fn), " {}")]) + "\n"
    body = []
    for s in fn.body:
        # A Fence at the end stands apart, like a Block.
        if (isinstance(s, (kir.Block, kir.Fence))) and body:
            body.append("")
        body.extend(statement(s, 2))
    return "\n".join(head + [signature(f"void {fn.name}(", arguments(fn))] + body + ["}"]) + "\n"
