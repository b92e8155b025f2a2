"""The DAG drawn as in the paper: nodes as circles (ghosts dashed), dependencies as diamonds,
parameters as boxes feeding the dependencies that read them."""

from __future__ import annotations

import os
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


def to_dot(model: ir.Model) -> str:
    sp = _scalar_reads(model, "param")
    sn = _scalar_reads(model, "comp")
    lines = [f"digraph {_q(model.name)} {{",
             "  rankdir=BT;",
             '  node [fontname="Helvetica", fontsize=10];',
             '  edge [arrowsize=0.6];']
    for i, p in enumerate(model.params):
        lines.append(f"  p{i} [label={_q(p.name)}, shape=box, style=rounded, color=gray40, "
                     f"fontcolor=gray25];")
    for i, n in enumerate(model.nodes):
        style = "solid" if n.normal else "dashed"
        lines.append(f"  n{i} [label={_q(n.name)}, shape=circle, style={style}];")
        lines.append(f"  d{i} [label={_q(n.dep.kind)}, shape=diamond, fontsize=8, "
                     f"height=0.35, width=0.5];")
        lines.append(f"  d{i} -> n{i};")
        params: set = set()
        nodes: list = list(dict.fromkeys(n.dep.node_inputs()))
        for s in n.dep.scalar_inputs():
            params |= sp[s]
            for k in sorted(sn[s]):
                if k not in nodes:
                    nodes.append(k)
        for k in nodes:
            lines.append(f"  n{k} -> d{i};")
        for k in sorted(params):
            lines.append(f"  p{k} -> d{i} [color=gray55];")
    lines.append("}")
    return "\n".join(lines) + "\n"


def render(dot: str, out: str, fmt: str) -> None:
    exe = shutil.which("dot")
    if exe is None:
        raise DagError(Diagnostic(Location(out, 0, 0), f"Graphviz ('dot') is not installed, so "
                                                       f"no .{fmt} can be drawn; write a .dot "
                                                       "file instead"))
    tmp = os.path.join(os.path.dirname(os.path.abspath(out)), f".{os.path.basename(out)}.tmp")
    r = subprocess.run([exe, f"-T{fmt}", "-o", tmp], input=dot.encode(), capture_output=True)
    if r.returncode != 0:
        raise DagError(Diagnostic(Location(out, 0, 0), "Graphviz failed: " +
                                  r.stderr.decode(errors="replace").strip()))
    os.replace(tmp, out)
