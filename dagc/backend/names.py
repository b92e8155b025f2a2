"""Names and literals for C++: every name and string of a model goes through here.

Nothing from a model reaches the generated code unescaped: identifiers are rebuilt from
letters, digits and underscores only; strings become C++ literals with every character
outside printable ASCII (and `"`, `\\`, `?`) escaped; comments keep printable ASCII and
spell everything else as <U+XXXX>, so no `*/`, newline or trailing backslash can end a
comment early.
"""

from __future__ import annotations

import math
import re

CPP_KEYWORDS = frozenset("""
alignas alignof and and_eq asm auto bitand bitor bool break case catch char char8_t
char16_t char32_t class compl concept const consteval constexpr constinit const_cast
continue co_await co_return co_yield decltype default delete do double dynamic_cast else
enum explicit export extern false float for friend goto if inline int long mutable
namespace new noexcept not not_eq nullptr operator or or_eq private protected public
register reinterpret_cast requires return short signed sizeof static static_assert
static_cast struct switch template this thread_local throw true try typedef typeid
typename union unsigned using virtual void volatile wchar_t while xor xor_eq
NULL assert errno
""".split())

_IDENT = re.compile(r"^[A-Za-z_][A-Za-z0-9_]*$")


def is_identifier(s: str) -> bool:
    """A plain C++ identifier that is not a keyword.

    >>> is_identifier("dag_models"), is_identifier("int"), is_identifier("a-b")
    (True, False, False)
    """
    return bool(_IDENT.match(s)) and s not in CPP_KEYWORDS


def valid_namespace(ns: str) -> bool:
    """`a` or `a::b`, each part an identifier without a double underscore.

    >>> valid_namespace("dag_models"), valid_namespace("a::b"), valid_namespace("a;b")
    (True, True, False)
    """
    parts = ns.split("::")
    return all(is_identifier(p) and "__" not in p and not p.startswith("_") for p in parts)


def sanitize(s: str, max_len: int = 32) -> str:
    """An identifier made of the letters and digits of `s` (never reserved: no leading
    underscore, no double underscore).

    >>> sanitize("face[12]@jaw_open"), sanitize("j0.x"), sanitize("9lives"), sanitize("*/")
    ('face_12_jaw_open', 'j0_x', 'n9lives', 'v')
    """
    t = re.sub(r"[^A-Za-z0-9]+", "_", s).strip("_")
    if not t:
        t = "v"
    if t[0].isdigit():
        t = "n" + t
    t = t[:max_len].rstrip("_")
    return t


def camel_case(name: str) -> str:
    """The C++ struct name of a model.

    >>> camel_case("pose_patch"), camel_case("cube"), camel_case("face2d_v1")
    ('PosePatch', 'Cube', 'Face2dV1')
    """
    parts = [p for p in re.split(r"[^A-Za-z0-9]+", name) if p]
    out = "".join(p[0].upper() + p[1:] for p in parts) or "Model"
    if out[0].isdigit():
        out = "M" + out
    return out


def generated_files(model_name: str) -> tuple:
    """The files `dagc compile` writes for a model: (header, source).

    >>> generated_files("pose_patch")
    ('pose_patch.h', 'pose_patch.cc')
    """
    return f"{model_name}.h", f"{model_name}.cc"


def cpp_string(s: str) -> str:
    """A C++ string literal whose value is `s` encoded as UTF-8.

    >>> print(cpp_string('a"b\\\\c'))
    "a\\"b\\\\c"
    >>> print(cpp_string("*/\\n??="))
    "*/\\n\\?\\?="
    >>> print(cpp_string("é"))
    "\\303\\251"
    """
    out = ['"']
    for b in s.encode("utf-8"):
        ch = chr(b)
        if ch == '"':
            out.append('\\"')
        elif ch == "\\":
            out.append("\\\\")
        elif ch == "?":
            out.append("\\?")
        elif ch == "\n":
            out.append("\\n")
        elif 0x20 <= b < 0x7F:
            out.append(ch)
        else:
            out.append("\\%03o" % b)
    out.append('"')
    return "".join(out)


def cpp_comment(s: str, max_len: int = 200) -> str:
    """Text safe inside a `//` comment: printable ASCII, anything else as <U+XXXX>.

    >>> cpp_comment("a */ b\\nc\\\\")
    'a */ b<U+000A>c<U+005C>'
    """
    out = []
    for ch in s:
        o = ord(ch)
        if 0x20 <= o < 0x7F and ch != "\\":
            out.append(ch)
        elif ch == "\t":
            out.append(" ")
        else:
            out.append("<U+%04X>" % o)
    t = "".join(out).rstrip()
    if len(t) > max_len:
        t = t[: max_len - 3].rstrip() + "..."
    return t


def cpp_double(v: float) -> str:
    """A double literal that reads back exactly, in the fewest digits (Python's shortest
    round-trip form, the exponent without padding). Zero is `0.0` whatever its sign: the
    generated code does not tell signed zeros apart (spec/generated-api.md).

    >>> cpp_double(1.0), cpp_double(0.35), cpp_double(1e-05), cpp_double(-0.0)
    ('1.0', '0.35', '1e-5', '0.0')
    >>> cpp_double(2.5e+16), cpp_double(float("inf"))
    ('2.5e16', 'HUGE_VAL')
    """
    if math.isinf(v):
        return "HUGE_VAL" if v > 0 else "-HUGE_VAL"
    if math.isnan(v):  # pragma: no cover - the front end rejects non-finite constants
        raise ValueError("NaN constant")
    text = repr(float(v) + 0.0)          # + 0.0: -0.0 becomes 0.0
    if "e" in text:
        mantissa, exponent = text.split("e")
        text = f"{mantissa}e{int(exponent)}"
    return text


def strip_indices(name: str) -> str:
    """The name a node has in every iteration of a loop: `face[12]@pose` -> `face@pose`.

    >>> strip_indices("face[12]@jaw_open"), strip_indices("c[3]")
    ('face@jaw_open', 'c')
    """
    return re.sub(r"\[[^\]]*\]", "", name)


class Names:
    """Maps model names to identifier hints (uniqueness is the emitter's job)."""

    def node_ident(self, name: str) -> str:
        return sanitize(name)

    def loop_ident(self, name: str) -> str:
        return sanitize(strip_indices(name))

    def param_ident(self, name: str) -> str:
        return sanitize(name)


class Scope:
    """Allocates unique identifiers in one C++ function."""

    def __init__(self, reserved=()):
        self.used = set(CPP_KEYWORDS) | set(reserved)
        self.count: dict = {}

    def take(self, hint: str) -> str:
        base = hint if is_identifier(hint) else sanitize(hint)
        if base not in self.used:
            self.used.add(base)
            return base
        k = self.count.get(base, 1)
        while True:
            k += 1
            cand = f"{base}_{k}"
            if cand not in self.used:
                self.count[base] = k
                self.used.add(cand)
                return cand
