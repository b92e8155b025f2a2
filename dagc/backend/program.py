"""Plan and lowering of a whole model: the program that every kernel is cut from.

`build_program` runs the IR-level plan (clusters, loop groups, unit order), lowers every
unit (a loop body, or a straight-line cluster into the one flat graph), decides which
roots are stored in scratch storage (those read by another unit) and where, and the
sparse Jacobian pattern of every output node.
"""

from __future__ import annotations

from dataclasses import dataclass, field

from .. import ir
from .frames import analyse as analyse_frames
from .lower import Body, FlatLowering, Layout, lower_loop
from .names import Names
from .plan import LOOP_MIN, NEVER, make_plan
from .ssa import STAGE_OF_KIND, Graph


@dataclass
class FlatUnit:
    root: int
    val: list


@dataclass
class LoopUnit:
    body: Body
    id: int = 0


@dataclass
class Program:
    model: ir.Model
    plan: object
    g: Graph
    flat: FlatLowering
    units: list
    layouts: dict                 # root -> Layout
    materialized: set             # roots stored in scratch
    scratch_off: dict             # root -> offset of its entries in scratch
    scratch_size: int
    unit_of: dict                 # root -> index in units
    row_cols: list                # per output row (3 * node + axis): its parameters
    reports: list = field(default_factory=list)   # (pass name, summary)
    options: "Options" = None

    @property
    def loops(self) -> list:
        return [u for u in self.units if isinstance(u, LoopUnit)]


# The default of Options.stream_bytes: past about this size the output no longer stays in
# the caches, and streaming it out is faster than the reads for ownership of ordinary
# stores. Measured (tests/bench/README.md): the 10k-node grid (2.9 MB) is faster with
# ordinary stores (14.3 against 15.5 ns per node), the 100k-node grid (29 MB) streamed
# (17.6 against 19.2); 8 MiB is between them.
STREAM_BYTES = 8 << 20


@dataclass(frozen=True)
class Options:
    """Switches for testing the passes against each other (defaults: all on)."""
    fold: bool = True            # constant folding and algebraic simplification
    cse: bool = True             # hash-consing
    loop_min: int = LOOP_MIN     # smallest group emitted as a loop (0: never loop)
    # "dfs": each block depth-first from its stores, or in creation order when that is
    # tighter; "reverse": the same from the stores reversed; "none": creation order
    # always (no schedule pass: tests/bench measures the pass against it)
    schedule: str = "dfs"
    # A model whose dense Jacobian (3N x P doubles) is larger than this many bytes writes
    # its Jacobian with non-temporal stores (kernels.py, "Streamed stores"); -1: never.
    stream_bytes: int = STREAM_BYTES
    seeds: bool = True           # rotation angles of several parameters as seeds (lower.py)
    frames: bool = True          # nodes of moving frames as o + A c (frames.py, lower.py)
    # with frames: the derivatives by the pose's rotation from each node's position,
    # w_k x (p - t), not carried through the chain (lower.py, "The pose")
    pose_spin: bool = True
    # and by the joint angles, z_j x (p - o_j) (lower.py, "The joints")
    joint_spin: bool = True


def lod_roots(model: ir.Model, plan) -> list:
    """Per lod, the roots it needs: its nodes and every root they read."""
    out = []
    for lod in model.lods:
        needed = {model.outputs[i] for i in lod.nodes}
        stack = list(needed)
        while stack:
            for m in plan.clusters[stack.pop()].reads:
                if m not in needed:
                    needed.add(m)
                    stack.append(m)
        out.append(needed)
    return out


def straight_line_why(rep: dict) -> str:
    """Why the straight-line roots (nodes computed with their own code, not in a loop)
    are not in loops, in the model's terms."""
    why = rep.get("straight_line_why") or {}
    parts = []
    if why.get("alone"):
        parts.append(f"{why['alone']} computed unlike any other node (a loop repeats "
                     "one computation over nodes made the same way: the same dependency "
                     "kinds wired alike, in the same frame, with the same parameters)")
    if why.get("few"):
        least = " or ".join(str(k) for k in sorted(why["least"]))
        parts.append(f"{why['few']} in groups of nodes made the same way smaller than a "
                     f"loop needs to pay ({least} nodes)")
    if why.get("constant"):
        parts.append(f"{why['constant']} constant (their positions are numbers in the "
                     "code)")
    return ": " + "; ".join(parts) if parts else ""


def build_program(model: ir.Model, options: Options = Options()) -> Program:
    loop_min = options.loop_min if options.loop_min > 0 else NEVER
    frames = analyse_frames(model) if options.frames else None
    plan = make_plan(model, loop_min, frames)
    g = Graph([STAGE_OF_KIND[p.kind] for p in model.params], fold=options.fold,
              cse=options.cse)
    flat = FlatLowering(plan, g, Names())
    flat.seeds = options.seeds
    flat.pose_spin = options.pose_spin
    flat.joint_spin = options.joint_spin
    if frames is not None:
        flat.frames = frames
    units: list = []
    in_lods = lod_roots(model, plan)
    for u in plan.units:
        if u.looped:
            # The members each lod needs first (lod 0's, then lod 1's among the rest...),
            # so that a lod's iterations of the loop are a prefix of them.
            members = sorted(u.members, key=lambda r: tuple(r not in s for s in in_lods))
            for part in lower_loop(flat, members, u.loop_min):
                if isinstance(part, Body):
                    units.append(LoopUnit(part))
                else:
                    units.append(FlatUnit(part, flat.lower_cluster(part)))
        else:
            r = u.members[0]
            units.append(FlatUnit(r, flat.lower_cluster(r)))
    loop_id = 0
    unit_of = {}
    for i, u in enumerate(units):
        if isinstance(u, LoopUnit):
            u.id = loop_id
            loop_id += 1
            for r in u.body.members:
                unit_of[r] = i
        else:
            unit_of[u.root] = i

    materialized = set(flat.loaded)
    for u in units:
        if isinstance(u, LoopUnit):
            for roots in u.body.ext:
                materialized.update(roots)
    scratch_off = {}
    size = 0
    for u in units:
        roots = u.body.members if isinstance(u, LoopUnit) else [u.root]
        if any(r in materialized for r in roots):
            for r in roots:
                materialized.add(r)
                scratch_off[r] = size
                size += len(flat.layouts[r].entries)

    row_cols = []
    for n in model.outputs:
        lay: Layout = flat.layouts[n]
        rows = [[], [], []]
        for a, p in lay.entries[3:]:
            rows[a].append(p)
        row_cols.extend(rows)

    prog = Program(model, plan, g, flat, units, flat.layouts, materialized, scratch_off,
                   size, unit_of, row_cols, options=options)
    rep = plan.report
    prog.reports.append(("plan", (
        f"{rep['roots']} roots in {rep['signatures']} shapes; "
        f"{rep['looped_roots']} in {rep['loops']} loops, "
        f"{rep['straight_line_roots']} straight-line" + straight_line_why(rep))))
    body_values = sum(len(u.body.g.ops) for u in prog.loops)
    columns = sum(len(u.body.g.columns) for u in prog.loops)
    prog.reports.append(("lower", (
        f"{len(g.ops)} flat values, {body_values} values in {len(prog.loops)} loop bodies, "
        f"{columns} table columns; {len(materialized)} nodes passed between loops and "
        f"straight-line code through scratch memory ({size} doubles: their positions "
        f"and derivatives)")))
    folded = g.report["folded"] + sum(u.body.g.report["folded"] for u in prog.loops)
    simplified = g.report["simplified"] + sum(u.body.g.report["simplified"] for u in prog.loops)
    prog.reports.append(("fold", f"{folded} operations folded to constants or tables, "
                                 f"{simplified} simplified (x*1, x+0, x*0, -(-x), ...)"))
    cse = g.report["cse"] + sum(u.body.g.report["cse"] for u in prog.loops)
    hoisted = sum(u.body.g.report["hoisted"] for u in prog.loops)
    prog.reports.append(("cse", f"{cse} repeated operations shared, {hoisted} loop-invariant "
                                f"operations hoisted out of loops"))
    return prog
