"""Values of the elaborator and the scalar table they build.

Compile-time scalars are Python floats (and bools for conditions). Everything that depends
on parameters or node positions lives in a hash-consed scalar table (ScalarTable); a value
referring to it is an `Sc`. Vectors are kept in the most structured form that fits, so the
elaborator can map them onto the paper's dependencies:

- `Affine`: sum w * node + c + sum s * l (constant weights w on nodes, constant vectors l
  scaled by scalars s): fixed point, linear combination, add parameterized vector;
- `Pending`: a point-mapping dependency (rotate, transform, affine, scale) of an operand;
- `General`: three scalars (cross products, normalisation, scalar * node, ...).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Optional, Union


class ScalarTable:
    """A hash-consed DAG of scalar operations; ("comp", ref, axis) reads a node coordinate."""

    def __init__(self):
        self.ops: list[tuple] = []
        self.index: dict[tuple, int] = {}

    def add(self, op: str, *args) -> int:
        key = (op, *args)
        sid = self.index.get(key)
        if sid is None:
            sid = len(self.ops)
            self.ops.append(key)
            self.index[key] = sid
        return sid


@dataclass(frozen=True)
class Sc:
    """A scalar that is not a compile-time constant: an entry of the ScalarTable."""
    sid: int


Item = Union[float, Sc]      # a scalar operand: constant or table entry


@dataclass
class Affine:
    lin: dict                      # ref -> weight (refs: NodeVar or Slot objects)
    c: tuple = (0.0, 0.0, 0.0)
    terms: list = field(default_factory=list)    # [(sid, (l1, l2, l3))]
    node = None                    # the invented ghost made for it, once one was needed

    def is_const(self) -> bool:
        return not self.lin and not self.terms

    def plain_ref(self):
        """The node, when this is exactly one node (weight 1, nothing added)."""
        if len(self.lin) == 1 and not self.terms and self.c == (0.0, 0.0, 0.0):
            (ref, w), = self.lin.items()
            if w == 1.0:
                return ref
        return None


@dataclass
class General:
    items: tuple                   # three Items
    # The node this value was made into, once one was needed (see Elaborator.materialize):
    # a value used many times (a `let`) becomes one invented ghost, not one per use.
    node = None


@dataclass
class Pending:
    """A point-mapping dependency not yet bound to a node. `p` is the operand vector."""
    kind: str                      # rotate transform affine scale
    p: object                      # a vector value
    fields: dict                   # axis/angle/center/R/M/t/s -> Item or tuple of Items
    node = None                    # as General.node


Vec = Union[Affine, General, Pending]


@dataclass
class Mat:
    items: tuple                   # 9 Items, row-major
    rotation: bool = False         # known to be a rotation (rotation(...) and products)


@dataclass
class Quat:
    items: tuple                   # w x y z


@dataclass
class FrameV:
    o: object
    x: object
    y: object
    z: object
    # Known orthonormal and right-handed (unit axes, x cross y = z) wherever its points
    # are computable: a frame of the default axes, and what child, translate, rotate and
    # a transform by a rotation make of one. A turn of such a frame about one of its own
    # axes by a constant angle is a constant combination of its points (Algebra.turn).
    rigid: bool = False

    def parts(self):
        return (self.o, self.x, self.y, self.z)


@dataclass
class TupleV:
    """A tuple whose length is not 3: only allowed as a parameter default."""
    items: tuple


@dataclass
class ListV:
    items: tuple


@dataclass
class StrV:
    value: str


@dataclass
class ParamArray:
    name: str
    base: int
    size: int


@dataclass
class NodeArray:
    """An array of nodes or of frames, of one or more dimensions (`node skin[5][3][8];`).

    `slots` holds the elements row-major: a Slot per node, or a tuple of four Slots
    (o, x, y, z) per frame. Indexing the first dimension of a multi-dimensional array
    gives the sub-array `name[i]` (a view of the same slots)."""
    name: str
    slots: list
    mesh: bool = False
    shape: tuple = ()              # the dimensions; () for one dimension of len(slots)
    frames: bool = False

    def dims(self) -> tuple:
        return self.shape or (len(self.slots),)


@dataclass
class FnV:
    """A function `fn name(a, b) = body;`: inlined at each call, its body evaluated with
    the parameters bound to the arguments, in the scopes where it was defined."""
    name: str
    params: tuple                  # parameter names
    body: object                   # ast.Expr
    scopes: list                   # the enclosing block scopes at the definition
    loc: object


@dataclass
class WeightsV:
    name: str
    weights: dict                  # index -> weight (non-zero only, sorted)


def type_name(v) -> str:
    if isinstance(v, bool):
        return "bool"
    if isinstance(v, (float, int, Sc)):
        return "scalar"
    if isinstance(v, (Affine, General, Pending)):
        return "vec3"
    if isinstance(v, Mat):
        return "mat3"
    if isinstance(v, Quat):
        return "quat"
    if isinstance(v, FrameV):
        return "frame"
    if isinstance(v, TupleV):
        return f"tuple of {len(v.items)}"
    if isinstance(v, ListV):
        return "array"
    if isinstance(v, StrV):
        return "string"
    if isinstance(v, ParamArray):
        return "parameter array"
    if isinstance(v, NodeArray):
        return "mesh" if v.mesh else "frame array" if v.frames else "node array"
    if isinstance(v, FnV):
        return "function"
    if isinstance(v, WeightsV):
        return "weights"
    return type(v).__name__


def a_noun(name: str) -> str:
    """A type's name with its article, for messages: 'a scalar', 'an array', 'weights'."""
    if name == "weights":
        return name
    return ("an " if name[:1] in "aeiou" else "a ") + name


def a_type(v) -> str:
    return a_noun(type_name(v))


def is_scalar(v) -> bool:
    return isinstance(v, Sc) or (isinstance(v, (float, int)) and not isinstance(v, bool))


def is_vec(v) -> bool:
    return isinstance(v, (Affine, General, Pending))
