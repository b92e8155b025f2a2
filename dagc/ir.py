"""The geometric IR: parameters, a shared scalar DAG, nodes with dependencies, topology.

This is the plain data that semantic checking produces and that every later stage
(reference evaluator, back end, `dagc ir` for the runtime's interpreter) reads. Its JSON
form is documented in spec/ir.md.
"""

from __future__ import annotations

import io
import json
from dataclasses import dataclass, field
from typing import Optional

from . import deps

FORMAT = "dagc-ir"
VERSION = 1

PARAM_KINDS = ("static", "global", "local")

# Scalar operators by arity (see spec/ir.md for their meaning and derivatives).
UNARY_OPS = ("neg", "sin", "cos", "tan", "asin", "acos", "atan", "exp", "log", "sqrt", "abs")
BINARY_OPS = ("add", "sub", "mul", "div", "pow", "mod", "min", "max", "atan2")

DEP_KINDS = deps.KIND_NAMES     # each described in dagc/deps.py


@dataclass
class Param:
    name: str            # "rot[2]" for array elements
    kind: str            # one of PARAM_KINDS
    default: float
    lo: Optional[float] = None
    hi: Optional[float] = None
    description: str = ""
    line: int = 0
    file: str = ""


@dataclass(frozen=True, slots=True)
class Scalar:
    """One entry of the shared scalar DAG.

    op is "const" (args = (value,)), "param" (args = (index,)), "comp" (args =
    (node, axis)), or an operator of UNARY_OPS / BINARY_OPS whose args are scalar ids.
    """
    op: str
    args: tuple


class Dep:
    """A dependency: how one node is computed. Its kind's descriptor (dagc/deps.py, also
    `dep.spec`) says which fields it has (`dep.p`, `dep.axis`, `dep.terms`...) and in
    which order its operands are read; `args` holds the field values in field order."""

    __slots__ = ("kind", "args", "spec")

    def __init__(self, kind: str, **fields):
        self.spec = deps.kind(kind)
        self.kind = self.spec.name
        self.args = self.spec.make(**fields)

    def __getattr__(self, name):
        spec = object.__getattribute__(self, "spec")
        i = spec.index.get(name)
        if i is None:
            raise AttributeError(f"a {spec.name!r} dependency has no field {name!r}")
        return self.args[i]

    def __eq__(self, other) -> bool:
        return isinstance(other, Dep) and (self.kind, self.args) == (other.kind, other.args)

    def __hash__(self) -> int:
        return hash((self.kind, self.args))

    def __repr__(self) -> str:
        fields = ", ".join(f"{f.name}={v!r}" for f, v in zip(self.spec.fields, self.args))
        return f"Dep({self.kind!r}, {fields})"

    def operands(self) -> tuple:
        """(nodes, scalars, numbers): the operands in operand order (dagc/deps.py)."""
        return self.spec.split(self.args)

    def node_inputs(self) -> list:
        """Nodes this dependency reads directly (not through scalars)."""
        return self.spec.node_inputs(self.args)

    def scalar_inputs(self) -> list:
        """Scalars this dependency reads directly."""
        return self.spec.scalar_inputs(self.args)

    def numbers(self) -> list:
        """Its constants (weights, offsets, vectors) in operand order."""
        return self.spec.numbers(self.args)

    def to_json(self) -> dict:
        return self.spec.to_json(self.args)

    @staticmethod
    def from_json(d: dict) -> "Dep":
        dep = Dep.__new__(Dep)
        dep.spec = deps.kind(d["kind"])
        dep.kind = dep.spec.name
        dep.args = dep.spec.from_json(d)
        return dep


@dataclass(slots=True)
class Node:
    name: str
    normal: bool
    dep: Dep
    line: int = 0
    file: str = ""      # "" for the main model file
    col: int = 0


@dataclass
class Lod:
    name: str
    nodes: list[int]    # positions in Model.outputs


@dataclass
class Landmark:
    name: str
    node: int           # position in Model.outputs


@dataclass
class Model:
    name: str
    source: str = ""
    params: list[Param] = field(default_factory=list)
    scalars: list[Scalar] = field(default_factory=list)
    nodes: list[Node] = field(default_factory=list)
    outputs: list[int] = field(default_factory=list)
    triangles: list[tuple[int, int, int]] = field(default_factory=list)
    landmarks: list[Landmark] = field(default_factory=list)
    lods: list[Lod] = field(default_factory=list)
    inputs: list[str] = field(default_factory=list)   # every file read (model, imports, data)
    # The text of the source lines that define nodes: {(file, line): text}, file as in
    # Node.file ("" for the main file).
    lines: dict = field(default_factory=dict)

    @property
    def num_params(self) -> int:
        return len(self.params)

    def param_index(self, name: str) -> int:
        for i, p in enumerate(self.params):
            if p.name == name:
                return i
        raise KeyError(name)

    def to_json(self) -> dict:
        return {
            **self.to_json_header(),
            "params": list(self._param_rows()),
            "scalars": [[s.op, *s.args] for s in self.scalars],
            "nodes": [self._node_json(n) for n in self.nodes],
            "outputs": list(self.outputs),
            "triangles": [list(t) for t in self.triangles],
            "landmarks": [{"name": l.name, "node": l.node} for l in self.landmarks],
            "lods": [{"name": l.name, "nodes": list(l.nodes)} for l in self.lods],
            "lines": self._line_rows(),
        }

    def _line_rows(self) -> list:
        return [[f, n, t] for (f, n), t in sorted(self.lines.items())]

    def dumps(self) -> str:
        out = io.StringIO()
        self.write_json(out)
        return out.getvalue()

    def write_json(self, f) -> None:
        """The JSON of to_json(), written piece by piece (a million-node model never
        exists as one dict): a key per line, and one line per parameter, scalar and node."""
        d = self.to_json_header()
        f.write("{\n")
        first = True

        def key(k):
            nonlocal first
            f.write(("" if first else ",\n") + json.dumps(k) + ": ")
            first = False

        for k, v in d.items():
            key(k)
            f.write(json.dumps(v))
        for k, rows in (("params", self._param_rows()), ("scalars", ([s.op, *s.args]
                                                                      for s in self.scalars)),
                        ("nodes", (self._node_json(n) for n in self.nodes)),
                        ("outputs", None), ("triangles", (list(t) for t in self.triangles)),
                        ("landmarks", ({"name": l.name, "node": l.node} for l in self.landmarks)),
                        ("lods", ({"name": l.name, "nodes": list(l.nodes)} for l in self.lods)),
                        ("lines", self._line_rows())):
            key(k)
            if rows is None:
                f.write(json.dumps(self.outputs))
                continue
            f.write("[")
            sep = "\n "
            for row in rows:
                f.write(sep + json.dumps(row))
                sep = ",\n "
            f.write("\n]" if sep != "\n " else "]")
        f.write("\n}\n")

    def to_json_header(self) -> dict:
        return {"format": FORMAT, "version": VERSION, "model": self.name, "source": self.source}

    def _param_rows(self):
        for p in self.params:
            yield {"name": p.name, "kind": p.kind, "default": p.default, "lo": p.lo,
                   "hi": p.hi, "description": p.description}

    @staticmethod
    def _node_json(n: "Node") -> dict:
        d = {"name": n.name, "normal": n.normal, "line": n.line, "dep": n.dep.to_json()}
        if n.file:
            d["file"] = n.file
        return d

    @staticmethod
    def from_json(d: dict) -> "Model":
        if d.get("format") != FORMAT or d.get("version") != VERSION:
            raise ValueError("not a dagc IR file of version %d" % VERSION)
        return Model(
            name=d["model"],
            source=d.get("source", ""),
            params=[Param(p["name"], p["kind"], float(p["default"]), p.get("lo"), p.get("hi"),
                          p.get("description", "")) for p in d["params"]],
            scalars=[Scalar(s[0], tuple(s[1:])) for s in d["scalars"]],
            nodes=[Node(n["name"], bool(n["normal"]), Dep.from_json(n["dep"]), n.get("line", 0),
                        n.get("file", "")) for n in d["nodes"]],
            outputs=list(d["outputs"]),
            triangles=[tuple(t) for t in d["triangles"]],
            landmarks=[Landmark(l["name"], l["node"]) for l in d["landmarks"]],
            lods=[Lod(l["name"], list(l["nodes"])) for l in d["lods"]],
            lines={(f, int(n)): t for f, n, t in d.get("lines", ())},
        )
