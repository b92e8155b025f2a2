"""The nodes an elaboration makes: named slots, their versions, invented ghosts.

A `Slot` is a named node (`face[3]`, `joint[1][2].y`): its base definition and one
`NodeVar` per layer that assigns it. Invented ghosts are NodeVars without a slot. Each
NodeVar becomes one IR node (dagc/irbuild.py numbers them).
"""

from __future__ import annotations

from typing import Optional


class NodeVar:
    """One version of a node: becomes one IR node."""
    __slots__ = ("slot", "label", "layer", "loc", "dep", "id", "name", "normal", "where")

    def __init__(self, slot, label, loc, layer=0):
        self.slot = slot          # owning Slot, or None for an invented ghost
        self.label = label        # name for invented ghosts / version suffix (layer name)
        self.layer = layer        # index of the layer that made this version; 0: none
        self.loc = loc
        # (kind, fields, p) once defined: fields a dict of Items and refs (for "fixed" the
        # point itself); p the operand node of point-mapping dependencies, else None. The
        # fields of a point mapping are shared by every node it maps.
        self.dep = None
        self.id = -1
        self.name = label
        self.normal = False
        # The loop variables' values when it was defined: ((name, value), ...) or None.
        self.where = None


class Slot:
    """A named node: its base definition and the versions layers give it."""
    __slots__ = ("name", "normal", "decl_loc", "base", "versions", "def_loc", "array")

    def __init__(self, name, normal, decl_loc, array=None):
        self.name = name
        self.normal = normal
        self.decl_loc = decl_loc
        self.base = NodeVar(self, "base", decl_loc)
        self.versions: list[NodeVar] = []     # one per layer that assigned it, in order
        self.def_loc = None
        self.array = array

    def final(self) -> NodeVar:
        return self.versions[-1] if self.versions else self.base

    def visible(self, layer: Optional[int]):
        """The reference a name means: final outside layers, the earlier version inside."""
        if layer is None:
            return self
        v = self.base
        for var in self.versions:
            if var.layer < layer:
                v = var
        return v


def resolve(ref) -> NodeVar:
    return ref.final() if isinstance(ref, Slot) else ref


class NodeGraph:
    """Every node of the model being elaborated: the slots in declaration order (their
    order is the output order) and the invented ghosts in the order they were made."""

    def __init__(self):
        self.slots: list[Slot] = []
        self.invented: list[NodeVar] = []
        self.anon_counter: dict[str, int] = {}

    def new_slot(self, name, normal, loc, array=None) -> Slot:
        s = Slot(name, normal, loc, array)
        self.slots.append(s)
        return s

    def invent(self, owner: str, loc) -> NodeVar:
        """A new ghost named after the node it is made for (`tip~1`), not yet recorded:
        `add` it once defined, so that ghosts it needs come first."""
        n = self.anon_counter.get(owner, 0) + 1
        self.anon_counter[owner] = n
        return NodeVar(None, f"{owner}~{n}", loc)

    def add(self, var: NodeVar) -> None:
        self.invented.append(var)
