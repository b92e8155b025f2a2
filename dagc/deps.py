"""The dependency kinds of the IR, each described once.

A kind's descriptor (`Kind`) is everything dagc knows about it:

- its **fields**: named operands, each of one form (a node, a scalar, a vector of
  scalars, numbers, weighted node terms, parameterised vectors). They give the JSON shape
  of spec/ir.md, the storage of `ir.Dep`, and the *operand order*: the flat lists of a
  dependency's node, scalar and number operands (`Kind.split`), fixed-size fields first
  in field order, then the variable-length ones. Every pass that walks operands (the
  plan, the lowering's loop tables, the graph, the C++ interpreter) uses that order;
- its **position formula**, written once over an *algebra* (`position(A, o)`: `o` holds
  the operands by field name, `A` does the arithmetic). The reference evaluator runs it
  on dual numbers, the back end on SSA values with their derivatives (`lower`, which may
  specialise it: a constant rotation axis folds to a constant matrix), the benchmark on
  CasADi and SymForce expressions;
- its **singular inputs**: when its formula has no value, and what every evaluator does
  then (spec/ir.md, "Singular inputs").

The C++ interpreter reads the IR through `runtime/src/dep_kinds.h`, which `cpp_header`
writes from these descriptors (`tools/update-generated`; a test fails when it is stale),
and its formulas are checked against the reference evaluator on every kind.

This module is plain Python: the front end, the back end and the tests all import it.
"""

from __future__ import annotations

from collections import namedtuple
from dataclasses import dataclass, field

# Operand forms.
NODE = "node"          # a node index
SCALAR = "scalar"      # a scalar index
SCALARS = "scalars"    # `size` scalar indices: a vector, a matrix (row-major)
NUMBERS = "numbers"    # `size` numbers
TERMS = "terms"        # [(weight, node), ...]: a number and a node each
VECTORS = "vectors"    # [(scalar, (l1, l2, l3)), ...]: a scalar and three numbers each

FORMS = (NODE, SCALAR, SCALARS, NUMBERS, TERMS, VECTORS)
VARIABLE = (TERMS, VECTORS)


@dataclass(frozen=True)
class Field:
    name: str
    form: str
    size: int = 1            # SCALARS, NUMBERS: how many
    doc: str = ""
    default: tuple = None    # NUMBERS: the value when the JSON leaves the field out
    hint: str = ""           # C++ names of its scalars: "axis_{a}", "r{r}{c}", "angle"
    nonzero: bool = False    # SCALARS: a zero vector is a singular input
    rotation: bool = False   # SCALARS (9): a rotation matrix (not checked)

    def names(self) -> list:
        """The C++ name hints of the field's scalars, in order."""
        if not self.hint:
            return []
        if self.form == SCALARS and self.size == 9:
            return [self.hint.format(r=r, c=c) for r in range(3) for c in range(3)]
        if self.form == SCALARS:
            return [self.hint.format(a="xyz"[a]) for a in range(self.size)]
        return [self.hint]


@dataclass(frozen=True)
class Kind:
    name: str
    fields: tuple
    formula: str             # the position, as spec/ir.md shows it
    position: object         # (algebra, operands) -> [x, y, z]
    lowering: object = None  # the back end's version of `position` (default: it)
    singular: str = ""       # spec/ir.md: when the inputs are singular, what happens
    doc: str = ""
    # derived
    index: dict = field(default_factory=dict, compare=False)
    operands: type = None

    def __post_init__(self):
        assert all(f.form in FORMS for f in self.fields), self.name
        set_ = object.__setattr__
        set_(self, "index", {f.name: i for i, f in enumerate(self.fields)})
        set_(self, "operands", namedtuple(f"{self.name}_operands",
                                          [f.name for f in self.fields]))
        nodes = [f for f in self.fields if f.form == NODE]
        scalars = [f for f in self.fields if f.form in (SCALAR, SCALARS)]
        numbers = [f for f in self.fields if f.form == NUMBERS]
        set_(self, "fixed_nodes", len(nodes))
        set_(self, "fixed_scalars", sum(f.size for f in scalars))
        set_(self, "fixed_numbers", sum(f.size for f in numbers))
        variable = [f for f in self.fields if f.form in VARIABLE]
        # A variable-length field's count follows from the length of the operand lists.
        assert len({f.form for f in variable}) == len(variable), self.name
        set_(self, "variable", tuple(variable))
        offsets, n, s, k = {}, 0, 0, 0
        for f in self.fields:
            if f.form == NODE:
                offsets[f.name], n = n, n + 1
            elif f.form in (SCALAR, SCALARS):
                offsets[f.name], s = s, s + f.size
            elif f.form == NUMBERS:
                offsets[f.name], k = k, k + f.size
        set_(self, "offsets", offsets)   # fixed-size fields: start in their operand list
        # Per operand list, the fields that contribute, fixed-size ones first.
        order = sorted(range(len(self.fields)), key=lambda i: self.fields[i].form in VARIABLE)
        parts = {"node": [], "scalar": [], "number": []}
        for i in order:
            form = self.fields[i].form
            if form == NODE:
                parts["node"].append(f"a[{i}]")
            elif form == SCALAR:
                parts["scalar"].append(f"a[{i}]")
            elif form == SCALARS:
                parts["scalar"].append(f"*a[{i}]")
            elif form == NUMBERS:
                parts["number"].append(f"*a[{i}]")
            elif form == TERMS:
                parts["node"].append(f"*[n for _, n in a[{i}]]")
                parts["number"].append(f"*[w for w, _ in a[{i}]]")
            else:
                parts["scalar"].append(f"*[s for s, _ in a[{i}]]")
                parts["number"].append(f"*[x for _, l in a[{i}] for x in l]")
        for name, key in (("node_inputs", "node"), ("scalar_inputs", "scalar"),
                          ("numbers", "number")):
            set_(self, name, eval(f"lambda a: [{', '.join(parts[key])}]"))  # noqa: S307
        params = []
        for f in self.fields:
            if f.default is not None:
                params.append(f"{f.name}={f.default!r}")
            elif f.form in VARIABLE:
                params.append(f"{f.name}=()")
            else:
                params.append(f.name)
        names = ", ".join(f.name for f in self.fields)
        set_(self, "make", eval(f"lambda {', '.join(params)}: ({names},)"))  # noqa: S307

    # -- the operand order -----------------------------------------------------------
    def split(self, args: tuple) -> tuple:
        """(nodes, scalars, numbers): a dependency's operands in operand order."""
        return self.node_inputs(args), self.scalar_inputs(args), self.numbers(args)

    # node_inputs(args), scalar_inputs(args), numbers(args): the three operand lists,
    # each a function made for the kind in __post_init__ (they run for every node, many
    # times, in the plan and the lowering).

    def view(self, nodes: list, scalars: list, numbers: list):
        """The operands by field name (`o.p`, `o.axis`, `o.terms`) from their flat lists
        in operand order, whatever their values are (numbers, duals, SSA values)."""
        out = [None] * len(self.fields)
        later = []
        for i, f in enumerate(self.fields):
            form = f.form
            if form in VARIABLE:
                later.append(i)
                continue
            at = self.offsets[f.name]
            if form == NODE:
                out[i] = nodes[at]
            elif form == SCALAR:
                out[i] = scalars[at]
            elif form == SCALARS:
                out[i] = scalars[at:at + f.size]
            else:
                out[i] = numbers[at:at + f.size]
        k = self.fixed_numbers
        for i in later:
            if self.fields[i].form == TERMS:
                t = len(nodes) - self.fixed_nodes
                out[i] = [(numbers[k + j], nodes[self.fixed_nodes + j]) for j in range(t)]
                k += t
            else:
                v = len(scalars) - self.fixed_scalars
                out[i] = [(scalars[self.fixed_scalars + j], numbers[k + 3 * j:k + 3 * j + 3])
                          for j in range(v)]
                k += 3 * v
        return self.operands(*out)

    def scalar_hints(self, count: int) -> list:
        """C++ name hints of the `count` scalar operands, in operand order."""
        out = []
        for f in self.fields:
            if f.form in (SCALAR, SCALARS):
                out.extend(f.names())
        var = [f for f in self.variable if f.form == VECTORS]
        while len(out) < count:
            out.append(var[0].hint if var and var[0].hint else "")
        return out

    def lower(self, A, o) -> list:
        return (self.lowering or self.position)(A, o)

    # -- JSON ------------------------------------------------------------------------
    def to_json(self, args: tuple) -> dict:
        d = {"kind": self.name}
        for f, v in zip(self.fields, args):
            if f.form in (NODE, SCALAR):
                d[f.name] = v
            elif f.form in (SCALARS, NUMBERS):
                d[f.name] = list(v)
            elif f.form == TERMS:
                d[f.name] = [[w, n] for w, n in v]
            else:
                d[f.name] = [[s, list(l)] for s, l in v]
        return d

    def from_json(self, d: dict) -> tuple:
        out = []
        for f in self.fields:
            if f.name in d:
                v = d[f.name]
            elif f.default is not None:
                v = f.default
            else:
                raise ValueError(f"dependency {self.name!r}: missing field {f.name!r}")
            out.append(_convert(f, v))
        return tuple(out)

    # make(**fields): the args tuple from keyword fields (ir.Dep(kind, p=..., axis=...)),
    # defaults filled in; made for the kind in __post_init__ (the front end makes one per
    # node). Unlike from_json it trusts its caller's types.


def _convert(f: Field, v):
    form = f.form
    if form in (NODE, SCALAR):
        return int(v)
    if form == SCALARS:
        v = tuple(v)
        if len(v) != f.size:
            raise ValueError(f"{f.name}: {f.size} scalars expected, got {len(v)}")
        return v if all(type(x) is int for x in v) else tuple(int(x) for x in v)
    if form == NUMBERS:
        v = tuple(float(x) for x in v)
        if len(v) != f.size:
            raise ValueError(f"{f.name}: {f.size} numbers expected, got {len(v)}")
        return v
    if form == TERMS:
        return tuple((float(w), int(n)) for w, n in v)
    return tuple((int(s), tuple(float(x) for x in l)) for s, l in v)


# -- helpers over an algebra ---------------------------------------------------------
# An algebra has add, sub, mul, div, neg, sqrt, sin, cos on its values, `const(x)` for a
# number, `is_constant(x)` (a value known at code generation; False in the evaluators)
# and `singular(x, message)`: x == 0 is a singular input (the reference evaluator raises
# `Singular(message)`, the C++ evaluators compute on, to NaN).

class Singular(ValueError):
    """A dependency's inputs are singular (spec/ir.md): `dagc eval` reports the node."""


def total(A, xs: list):
    acc = xs[0]
    for x in xs[1:]:
        acc = A.add(acc, x)
    return acc


def dot(A, a, b):
    return total(A, [A.mul(a[i], b[i]) for i in range(3)])


def cross(A, a, b) -> list:
    return [A.sub(A.mul(a[1], b[2]), A.mul(a[2], b[1])),
            A.sub(A.mul(a[2], b[0]), A.mul(a[0], b[2])),
            A.sub(A.mul(a[0], b[1]), A.mul(a[1], b[0]))]


# -- the kinds -------------------------------------------------------------------------

def _fixed(A, o):
    return list(o.c)


def _linear(A, o):
    return [total(A, [A.mul(w, p[a]) for w, p in o.terms] + [o.c[a]]) for a in range(3)]


def _add_vector(A, o):
    return [total(A, [A.mul(w, p[a]) for w, p in o.terms] + [o.c[a]] +
                  [A.mul(s, l[a]) for s, l in o.vectors]) for a in range(3)]


def _rotate(A, o):
    # Rodrigues: c + v cos + (k x v) sin + k (k . v)(1 - cos), v = p - c, k = axis / |axis|
    axis, c = o.axis, o.center
    n2 = dot(A, axis, axis)
    A.singular(n2, "its rotation axis has zero length")
    norm = A.sqrt(n2)
    k = [A.div(x, norm) for x in axis]
    v = [A.sub(o.p[a], c[a]) for a in range(3)]
    cos, sin = A.cos(o.angle), A.sin(o.angle)
    kxv = cross(A, k, v)
    # v's part along k stays and the rest turns: c + w + (v - w) cos + (k x v) sin with
    # w = k (k . v), the same as Rodrigues' c + v cos + (k x v) sin + w (1 - cos) but
    # exact about a coordinate axis (the coordinate along it is c + v, its other
    # coordinates' derivatives in it exactly 0), where that form leaves 1e-17.
    kdv = dot(A, k, v)
    w = [A.mul(k[a], kdv) for a in range(3)]
    return [total(A, [c[a], w[a], A.mul(A.sub(v[a], w[a]), cos), A.mul(kxv[a], sin)])
            for a in range(3)]


def _rotate_lowering(A, o):
    if not all(A.is_constant(x) for x in o.axis):
        return _rotate(A, o)
    # A constant axis: R = k k^T + (I - k k^T) cos + [k]x sin has constant coefficients,
    # most of them 0 or 1 for a coordinate axis, so they fold away.
    axis, c = o.axis, o.center
    n2 = dot(A, axis, axis)
    A.singular(n2, "its rotation axis has zero length")
    norm = A.sqrt(n2)
    k = [A.div(x, norm) for x in axis]
    v = [A.sub(o.p[a], c[a]) for a in range(3)]
    cos, sin = A.cos(o.angle), A.sin(o.angle)
    one, zero = A.const(1.0), A.const(0.0)
    skew = [[zero, A.neg(k[2]), k[1]], [k[2], zero, A.neg(k[0])], [A.neg(k[1]), k[0], zero]]
    out = []
    for i in range(3):
        terms = []
        for j in range(3):
            kk = A.mul(k[i], k[j])
            rest = A.sub(one if i == j else zero, kk)
            rij = total(A, [kk, A.mul(rest, cos), A.mul(skew[i][j], sin)])
            terms.append(A.mul(rij, v[j]))
        out.append(A.add(c[i], total(A, terms)))
    return out


def _matrix(field_name):
    def position(A, o):
        m, p, t = getattr(o, field_name), o.p, o.t
        return [total(A, [A.mul(m[3 * a + j], p[j]) for j in range(3)] + [t[a]])
                for a in range(3)]
    return position


def _scale(A, o):
    c = o.center
    return [A.add(c[a], A.mul(o.s, A.sub(o.p[a], c[a]))) for a in range(3)]


def _expr(A, o):
    return list(o.v)


ZEROS = (0.0, 0.0, 0.0)

KINDS = {k.name: k for k in (
    Kind("fixed", (Field("c", NUMBERS, 3, "the position"),),
         "`c`", _fixed),
    Kind("linear", (Field("terms", TERMS, doc="`[[w, n], ...]`, at least one"),
                    Field("c", NUMBERS, 3, "added (default 0)", default=ZEROS)),
         "`sum w * p_n + c`", _linear),
    Kind("add_vector", (Field("terms", TERMS, doc="`[[w, n], ...]`"),
                        Field("c", NUMBERS, 3, "added (default 0)", default=ZEROS),
                        Field("vectors", VECTORS, doc="`[[s, [l1, l2, l3]], ...]`, at least "
                                                      "one", hint="amount")),
         "`sum w * p_n + c + sum s * l`", _add_vector),
    Kind("rotate", (Field("p", NODE, doc="the node turned"),
                    Field("axis", SCALARS, 3, "direction (normalised)", hint="axis_{a}",
                          nonzero=True),
                    Field("angle", SCALAR, doc="radians", hint="angle"),
                    Field("center", SCALARS, 3, "a point on the axis", hint="center_{a}")),
         "Rodrigues: `c + v cos a + (k x v) sin a + k (k . v)(1 - cos a)`, `v = p_p - c`, "
         "`k = axis / |axis|`", _rotate, _rotate_lowering,
         singular="`axis` is zero (`axis . axis == 0`): the rotation is undefined"),
    Kind("transform", (Field("p", NODE, doc="the node moved"),
                       Field("R", SCALARS, 9, "row-major, a rotation", hint="r{r}{c}",
                             rotation=True),
                       Field("t", SCALARS, 3, "translation", hint="shift_{a}")),
         "`R p_p + t`", _matrix("R")),
    Kind("affine", (Field("p", NODE, doc="the node moved"),
                    Field("M", SCALARS, 9, "row-major", hint="m{r}{c}"),
                    Field("t", SCALARS, 3, "translation", hint="shift_{a}")),
         "`M p_p + t`", _matrix("M")),
    Kind("scale", (Field("p", NODE, doc="the node scaled"),
                   Field("s", SCALAR, doc="factor", hint="factor"),
                   Field("center", SCALARS, 3, "the fixed point", hint="center_{a}")),
         "`c + s (p_p - c)`", _scale),
    Kind("expr", (Field("v", SCALARS, 3, "the coordinates"),),
         "`(v0, v1, v2)`: any other vector expression, in scalars", _expr),
)}

KIND_NAMES = tuple(KINDS)


def kind(name: str) -> Kind:
    k = KINDS.get(name)
    if k is None:
        raise ValueError(f"unknown dependency kind {name!r}")
    return k


# -- documentation and the C++ interpreter's view --------------------------------------

_FORM_TEXT = {NODE: "node", SCALAR: "scalar", SCALARS: "{size} scalars",
              NUMBERS: "{size} numbers", TERMS: "terms", VECTORS: "vectors"}


def spec_table() -> str:
    """The table of dependency kinds in spec/ir.md (between its markers)."""
    rows = ["| kind | fields | position | singular inputs |", "|---|---|---|---|"]
    for k in KINDS.values():
        fields = ", ".join(
            f"`{f.name}` ({_FORM_TEXT[f.form].format(size=f.size)}"
            + (f": {f.doc}" if f.doc else "") + ")" for f in k.fields)
        cells = [f"`{k.name}`", fields, k.formula, k.singular or "none"]
        rows.append("| " + " | ".join(c.replace("|", "\\|") for c in cells) + " |")
    return "\n".join(rows) + "\n"


def _camel(name: str) -> str:
    return "".join(p[:1].upper() + p[1:] for p in name.split("_"))


_CPP_FORM = {NODE: "kNode", SCALAR: "kScalar", SCALARS: "kScalars", NUMBERS: "kNumbers",
             TERMS: "kTerms", VECTORS: "kVectors"}


def cpp_header() -> str:
    """runtime/src/dep_kinds.h: the kinds as the C++ interpreter reads them."""
    width = max(len(k.fields) for k in KINDS.values())
    out = [
        "// Generated by dagc from the dependency kinds of dagc/deps.py",
        "// (tools/update-generated) -- do not edit.",
        "//",
        "// Each dependency kind of spec/ir.md: its fields (JSON names and forms) and",
        "// where its fixed-size operands start in a node's operand lists. A node's",
        "// operands are in operand order: its node, scalar and number operands, each",
        "// list with the fixed-size fields first (in field order), then the",
        "// variable-length ones (terms: a number and a node each; vectors: a scalar",
        "// and three numbers each).",
        "#ifndef DAG_SRC_DEP_KINDS_H_",
        "#define DAG_SRC_DEP_KINDS_H_",
        "",
        "#include <cstdint>",
        "",
        "namespace dag {",
        "namespace internal {",
        "",
        "enum class DepKind : std::uint8_t {",
    ]
    out += [f"  k{_camel(k)}," for k in KINDS]
    out += [
        "};",
        "",
        "enum class FieldForm : std::uint8_t {",
        "  kNode,     // a node index",
        "  kScalar,   // a scalar index",
        "  kScalars,  // `size` scalar indices",
        "  kNumbers,  // `size` numbers (zeros when `optional` and missing)",
        "  kTerms,    // [[weight, node], ...]",
        "  kVectors,  // [[scalar, [l1, l2, l3]], ...]",
        "};",
        "",
        "struct FieldSpec {",
        "  const char* name;",
        "  FieldForm form;",
        "  int size;",
        "  bool optional;",
        "};",
        "",
        "struct KindSpec {",
        "  const char* name;",
        "  DepKind kind;",
        "  int num_fields;",
        f"  FieldSpec fields[{width}];",
        "  int fixed_nodes;    // node operands before the variable-length ones",
        "  int fixed_scalars;  // scalar operands before the variable-length ones",
        "  int fixed_numbers;  // number operands before the variable-length ones",
        "};",
        "",
        "// clang-format off",
        "inline constexpr KindSpec kKindSpecs[] = {",
    ]
    for k in KINDS.values():
        out.append(f'    {{"{k.name}", DepKind::k{_camel(k.name)}, {len(k.fields)},')
        for i, f in enumerate(k.fields):
            optional = "true" if f.default is not None else "false"
            out.append(f'     {"{" if i == 0 else " "}{{"{f.name}", FieldForm::{_CPP_FORM[f.form]}, '
                       f'{f.size}, {optional}}}{"}," if i == len(k.fields) - 1 else ","}')
        out.append(f"     {k.fixed_nodes}, {k.fixed_scalars}, {k.fixed_numbers}}},")
    out += ["};", "// clang-format on", ""]
    out.append("// Where each fixed-size field starts in its operand list (nodes, scalars or")
    out.append("// numbers).")
    for k in KINDS.values():
        fixed = [f for f in k.fields if f.form not in VARIABLE]
        out.append(f"struct {_camel(k.name)}Operands {{")
        rows = []
        for f in fixed:
            which = {NODE: "node", SCALAR: "scalar", SCALARS: f"{f.size} scalars",
                     NUMBERS: f"{f.size} numbers"}[f.form]
            name = _camel(f.name) if f.name.islower() else f.name
            rows.append((f"  static constexpr int k{name} = {k.offsets[f.name]};", which))
        if k.variable:
            rows.append(("  // then " + ", then ".join(f.name for f in k.variable), ""))
        width = max(len(r) for r, c in rows if c) if any(c for _, c in rows) else 0
        for r, c in rows:
            out.append(f"{r:<{width}}  // {c}" if c else r)
        out.append("};")
        out.append("")
    out += ["}  // namespace internal", "}  // namespace dag", "",
            "#endif  // DAG_SRC_DEP_KINDS_H_", ""]
    return "\n".join(out)
