"""The DAG drawn as in the paper: nodes as circles (ghosts dashed), dependencies as diamonds,
parameters as boxes feeding the dependencies that read them."""

from __future__ import annotations

import os
import re
import shutil
import subprocess

from . import ir
from .diagnostics import DagError, Diagnostic, Location


def _q(s: str) -> str:
    return '"' + s.replace("\\", "\\\\").replace('"', '\\"') + '"'


def _scalar_reads(model: ir.Model, leaf: str) -> list[frozenset]:
    """Per scalar, the parameters (leaf "param") or nodes (leaf "comp") it reads, directly
    or through its operands (not through nodes)."""
    out: list[frozenset] = []
    for s in model.scalars:
        if s.op == leaf:
            out.append(frozenset([s.args[0]]))
        elif s.op in ("const", "param", "comp"):
            out.append(frozenset())
        else:
            acc = frozenset()
            for a in s.args:
                acc |= out[a]
            out.append(acc)
    return out


# The formats `dagc graph -o FILE` writes, by the file's extension.
FORMATS = (".dot", ".gv", ".svg", ".png", ".pdf")


def _inputs(model: ir.Model):
    """Per node: the nodes its dependency reads (in order) and the parameters it reads."""
    sp = _scalar_reads(model, "param")
    sn = _scalar_reads(model, "comp")
    out = []
    for n in model.nodes:
        params: set = set()
        nodes: list = list(dict.fromkeys(n.dep.node_inputs()))
        for s in n.dep.scalar_inputs():
            params |= sp[s]
            for k in sorted(sn[s]):
                if k not in nodes:
                    nodes.append(k)
        out.append((nodes, params))
    return out


def neighbourhood(model: ir.Model, focus: int, depth: int, inputs=None) -> set:
    """The nodes at most `depth` dependencies above or below node `focus`: what it reads
    (and what that reads ...) and what reads it."""
    inputs = inputs or _inputs(model)
    readers: list = [[] for _ in model.nodes]
    for i, (nodes, _) in enumerate(inputs):
        for k in nodes:
            readers[k].append(i)
    keep = {focus}
    for step in (lambda i: inputs[i][0], lambda i: readers[i]):
        frontier = {focus}
        for _ in range(depth):
            frontier = {k for i in frontier for k in step(i)} - keep
            keep |= frontier
    return keep


_INDEX = re.compile(r"\[[0-9]+\]")
_PART = re.compile(r"\.[oxyz](?=$|@|~)")       # a frame's four nodes
_INVENTED = re.compile(r"~[0-9]+$")           # an invented ghost goes with its owner


def group_name(name: str) -> str:
    """What a node is drawn as with --collapse: its array (with the layer version), its
    frame, or the node an invented ghost was made for.

    >>> group_name("skin[2][0][7]@bend"), group_name("joint[1][2].y~1"), group_name("o")
    ('skin[*][*][*]@bend', 'joint[*][*]', 'o')
    """
    return _PART.sub("", _INVENTED.sub("", _INDEX.sub("[*]", name)))


def to_dot(model: ir.Model, focus: int = None, depth: int = 2, collapse: bool = False) -> str:
    """The DAG in Graphviz's language. `focus`: only the nodes within `depth` dependencies
    of that node; `collapse`: one circle per array of nodes or frames (per layer version
    of it; a frame's nodes and invented ghosts go with it), one diamond for its
    dependencies, labelled with their kinds and counts."""
    inputs = _inputs(model)
    shown = range(len(model.nodes)) if focus is None else \
        sorted(neighbourhood(model, focus, depth, inputs))
    visible = set(shown)
    key = (lambda i: group_name(model.nodes[i].name)) if collapse else \
        (lambda i: model.nodes[i].name)
    pkey = (lambda i: group_name(model.params[i].name)) if collapse else \
        (lambda i: model.params[i].name)
    groups: dict = {}                       # key -> [node indices]
    for i in shown:
        groups.setdefault(key(i), []).append(i)
    gid = {k: g for g, k in enumerate(groups)}
    pgroups: dict = {}
    for i in shown:
        for k in inputs[i][1]:
            pgroups.setdefault(pkey(k), set()).add(k)
    lines = [f"digraph {_q(model.name)} {{",
             "  rankdir=BT;",
             '  node [fontname="Helvetica", fontsize=10];',
             '  edge [arrowsize=0.6];']
    pid = {}
    for k in sorted(pgroups, key=lambda k: min(pgroups[k])):
        pid[k] = len(pid)
        n = len(pgroups[k])
        label = k if n == 1 or not collapse else f"{k} ({n})"
        lines.append(f"  p{pid[k]} [label={_q(label)}, shape=box, style=rounded, "
                     f"color=gray40, fontcolor=gray25];")
    edges = set()
    for k, members in groups.items():
        g = gid[k]
        normal = any(model.nodes[i].normal for i in members)
        style = "solid" if normal else "dashed"
        # The label's line break is DOT's "\n", written after the quoted name.
        label = _q(k) if len(members) == 1 else \
            _q(k)[:-1] + f"\\n({len(members)} nodes)\""
        shape = "circle" if len(members) == 1 else "doublecircle"
        lines.append(f"  n{g} [label={label}, shape={shape}, style={style}];")
        kinds: dict = {}
        for i in members:
            kinds[model.nodes[i].dep.kind] = kinds.get(model.nodes[i].dep.kind, 0) + 1
        dep = ", ".join(kd if c == 1 else f"{kd} x{c}" for kd, c in kinds.items())
        lines.append(f"  d{g} [label={_q(dep)}, shape=diamond, fontsize=8, "
                     f"height=0.35, width=0.5];")
        lines.append(f"  d{g} -> n{g};")
        for i in members:
            nodes, params = inputs[i]
            for src in nodes:
                if src not in visible:
                    continue
                e = f"  n{gid[key(src)]} -> d{g};"
                if e not in edges:
                    edges.add(e)
                    lines.append(e)
            for src in sorted(params):
                e = f"  p{pid[pkey(src)]} -> d{g} [color=gray55];"
                if e not in edges:
                    edges.add(e)
                    lines.append(e)
    lines.append("}")
    return "\n".join(lines) + "\n"


def render(dot: str, out: str, fmt: str) -> None:
    exe = shutil.which("dot")
    if exe is None:
        raise DagError(Diagnostic(Location(out, 0, 0), f"Graphviz ('dot') is not installed, so "
                                                       f"no .{fmt} can be drawn; write a .dot "
                                                       "file instead"))
    # `out` is where the command line's output goes (dagc.outputs: a temporary renamed
    # over the file, or a device written in place).
    r = subprocess.run([exe, f"-T{fmt}", "-o", out], input=dot.encode(), capture_output=True)
    if r.returncode != 0:
        raise DagError(Diagnostic(Location(out, 0, 0), "Graphviz failed: " +
                                  r.stderr.decode(errors="replace").strip()))
