"""Lowering the geometric IR to scalar SSA with forward-mode derivatives.

Every node becomes three `Dual`s (x, y, z with their non-zero partial derivatives), each
dependency by its formula of spec/ir.md and the chain rule through its inputs. Two
lowerings share `lower_dep`:

- `FlatLowering` writes straight-line code into the model's one flat `Graph`: clusters
  emitted without a loop, and every value that a loop body uses but that does not vary
  from iteration to iteration (the pose's rotation matrix and its derivatives, a shared
  pivot) — so those are computed once, not per node.
- `BodyLowering` writes the body of one loop: it walks the group's clusters in lockstep,
  position by position. Where every member has the same scalar or node the body refers
  to the flat value (`inv`); where only constants differ they become table columns
  (`tab`, folded further per row at generation time); where members read different
  roots, the body loads them from scratch storage through a per-iteration offset
  (`load` of an "ext" slot).

A root computed in a loop is read elsewhere from scratch storage; `Layout` says which
entries (position, then the Jacobian row by row in parameter order) a root stores.

Seeds: the angle of a rotation that depends on several parameters (a glove joint's
`gain[k] * (raw[k] - offset[k])`) is differentiated as a variable of its own, a *seed*:
every value downstream carries one derivative with respect to the angle instead of one
per parameter, and the output nodes expand it by the chain rule (d/dp = d/dangle *
dangle/dp). A seed's key in a Dual is a number past the parameters (`FlatLowering.seed`);
only output nodes are expanded, so a stored ghost may hold seed entries.

Frames (frames.py): a node that the analysis places in a moving frame is lowered as
`o + A c` from that frame's origin and axes, which are computed once per frame, in the
flat graph, from the parent frame's (`FlatLowering.frame_value`): a turn about the
frame's own axis is `A Rot_local(angle)`, not a rotation of each node about a normalised
axis. In a loop the local coordinates `c` are table columns.

The pose: when every moving frame hangs from one posed frame, `o = t`, `A = M` with M a
rotation (a quaternion's), whose parameters q_k nothing else reads, every node of the
chain is `p = t + M l` with `l` free of the q_k, so `dp/dq_k = (dM/dq_k) M^T (p - t)`,
and `(dM/dq_k) M^T` is antisymmetric (M M^T = I for every q): `dp/dq_k = w_k x (p - t)`
with the *spin* `w_k`, three numbers per q_k computed once (`FlatLowering.pose`). The
frames then carry no derivatives by the q_k (a turn of the chain would multiply four more
3x3 derivatives by its rotation), and each node takes its own from its position (for a
blend, `p - (sum w) t - c`): 39 operations a node instead of 72 for a point of one
frame (`o' + A' c` per derivative and coordinate), about twice that for the mean of two.

The joints: the same holds for every turn j of the chain, a rotation by its angle about
its axis z_j (a column of its frame's A, in the world) through its origin o_j: a node
that hangs from it moves by dp/dangle_j = z_j x (p - o_j) (for a blend, the parts below
the turn, less their weights times o_j), and nothing below reads the angle. When every
moving frame is a chain of turns from the pose (or the world), the frames carry no
derivatives at all but the translation's (`FlatLowering.joints`), and each node takes
one cross product per joint it hangs from: 12 operations instead of 18, and none of the
chain's 3 x 3 products by every joint angle above. (With few nodes per frame, as the
tests' two fingers with 4 a segment, the frames' shared derivatives were cheaper: 7 %
more operations there; 10 % fewer on the benchmark's hand, 20 % on the glove's.)

Neither `p - t` nor `p - o_j` is computed as a difference of positions
(`FlatLowering.framed`): at a translation of metres that rounds to 1e-12 mm in entries
that are 0 exactly (a point on a joint's axis) and costs the other entries the digits of
the translation. Each frame's origin is also kept relative to the pose
(`frame_offset`, `o - t`, summed from the chain's steps `o_child - o_parent`), `p - t`
is that plus `A c`, and a joint's lever is summed up the chain from the node's own frame
(`A c`, then each turn's step). The derivatives are then the same numbers wherever the
model is, and a point on its own turn's axis (a joint's origin, which the front end
places in the turn) has no derivative by that turn at all.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from .. import deps, ir
from .frames import IDENTITY, Frames
from .plan import Plan
from .structure import param_sets
from .ssa import (STAGE_CONST, STAGE_OF_KIND, Dual, Graph, _combine, dadd, dmul, dneg,
                  dparam, dsub, dsum, dual_op)

AXES = "xyz"
# Where a rotation's angle is among its scalar operands (dagc/deps.py).
ANGLE = deps.KINDS["rotate"].offsets["angle"]


@dataclass(frozen=True)
class Layout:
    """Which entries a node stores: [(axis, -1)] * 3 for the position, then
    (axis, param) for each structurally non-zero Jacobian entry; and their stages."""
    entries: tuple
    stages: tuple


def node_layout(g: Graph, val: list) -> Layout:
    entries = [(a, -1) for a in range(3)]
    values = [val[a].v for a in range(3)]
    for a in range(3):
        for p, v in val[a].d.items():
            entries.append((a, p))
            values.append(v)
    return Layout(tuple(entries), tuple(g.stage[v] for v in values))


def node_values(val: list) -> list:
    """The values of a node in its layout order."""
    out = [val[a].v for a in range(3)]
    for a in range(3):
        out.extend(val[a].d.values())
    return out


def rotation_const_axis(g: Graph, k, cos: Dual, sin: Dual) -> list:
    """Rot(k, angle) = k k^T + (I - k k^T) cos + [k]x sin for a constant unit axis `k`
    (numbers), as 9 Duals row-major: constant coefficients, most of them 0 or 1 for a
    coordinate axis, so they fold away."""
    skew = [[0.0, -k[2], k[1]], [k[2], 0.0, -k[0]], [-k[1], k[0], 0.0]]
    out = []
    for i in range(3):
        for j in range(3):
            a = g.mul(g.const(k[i]), g.const(k[j]))
            b = g.sub(g.const(1.0 if i == j else 0.0), a)
            out.append(dsum(g, [Dual(a), dmul(g, Dual(b), cos),
                                dmul(g, Dual(g.const(skew[i][j])), sin)]))
    return out


def affine_point(g: Graph, o: list, A: list, c: list) -> list:
    """o + A c: a point at local coordinates `c` (3 Duals: numbers or table columns) of
    the frame with origin `o` (3 Duals) and axes `A` (9 Duals, row-major: column j is
    axis j)."""
    return [dsum(g, [o[a]] + [dmul(g, c[j], A[3 * a + j]) for j in range(3)])
            for a in range(3)]


def blend_point(g: Graph, parts: list, c: list) -> list:
    """sum over frames of w o + A s, plus c: `parts` [(o, A, w, s)] with w a Dual and s
    3 Duals (numbers or table columns), c 3 Duals."""
    out = []
    for a in range(3):
        terms = [c[a]]
        for o, A, w, s in parts:
            terms.append(dmul(g, w, o[a]))
            terms += [dmul(g, s[j], A[3 * a + j]) for j in range(3)]
        out.append(dsum(g, terms))
    return out


class SsaAlgebra:
    """The arithmetic of the kinds' formulas (dagc/deps.py) on SSA values with their
    derivatives: each operation a `Dual` of the graph, folded and shared as it is made."""

    def __init__(self, g: Graph):
        self.g = g
        self.guards: list = []       # singular(): terms that are NaN at a singular input

    def const(self, x: float) -> Dual:
        return Dual(self.g.const(x))

    def add(self, a, b): return dadd(self.g, a, b)
    def sub(self, a, b): return dsub(self.g, a, b)
    def mul(self, a, b): return dmul(self.g, a, b)
    def neg(self, a): return dneg(self.g, a)
    def div(self, a, b): return dual_op(self.g, "div", [a, b])
    def sqrt(self, a): return dual_op(self.g, "sqrt", [a])
    def sin(self, a): return dual_op(self.g, "sin", [a])
    def cos(self, a): return dual_op(self.g, "cos", [a])

    def is_constant(self, a) -> bool:
        """Known when the code is generated: a number, or a table column of a loop."""
        return not a.d and self.g.stage[a.v] == STAGE_CONST

    def singular(self, a, message: str) -> None:
        """At a singular input the C++ computes on to NaN (spec/ir.md) -- in every
        coordinate and derivative, which the rewrites that hold for finite operands only
        (0 * y, 0 / y, x - x) would not keep: the term a / a - 1 (0, or NaN where a is
        0) that lower_dep adds to each of them. Nothing for a constant that is not 0."""
        g = self.g
        if self.is_constant(a) and not g.is_const(a.v, 0.0):
            return
        self.guards.append(g.sub(g.div(a.v, a.v), g.const(1.0)))


def lower_dep(g: Graph, kind: str, nodes: list, sc: list, k: list) -> list:
    """The node value (three Duals) of a dependency by its kind's lowering (dagc/deps.py).
    `nodes`, `sc`, `k`: its node values, scalar Duals and number Duals (constants or table
    columns) in operand order."""
    spec = deps.kind(kind)
    A = SsaAlgebra(g)
    val = spec.lower(A, spec.view(nodes, sc, k))
    for h in A.guards:
        val = [Dual(g.add(d.v, h), {p: g.add(x, h) for p, x in d.d.items()}) for d in val]
    return val


def _hint_node(g: Graph, val: list, base: str, params: list) -> None:
    for a in range(3):
        g.set_hint(val[a].v, f"{base}_{AXES[a]}")
        for p, d in val[a].d.items():
            g.set_hint(d, f"{base}_{AXES[a]}_d_{params[p]}")


def _hint_dep(g: Graph, kind: str, sc: list, params: list, outer: Graph = None) -> None:
    """Names for a dependency's scalars from its kind's field hints (dagc/deps.py): the
    pose matrix r00..r22, rotation angles, factors..."""
    names = deps.kind(kind).scalar_hints(len(sc))

    def hint(v, name):
        if outer is not None and g.ops[v] == "inv":
            outer.set_hint(g.args[v][0], name)     # a loop invariant: named outside
        else:
            g.set_hint(v, name)
    for d, name in zip(sc, names):
        if not name:
            continue
        hint(d.v, name)
        for p, x in d.d.items():
            hint(x, f"{name}_d_{params[p]}")


class FlatLowering:
    """Lowers straight-line clusters and loop invariants into one flat graph."""

    def __init__(self, plan: Plan, g: Graph, names):
        self.plan = plan
        self.model = plan.model
        self.g = g
        self.names = names                 # naming helpers (backend.names)
        self.scalar_memo: dict = {}        # scalar id -> Dual
        self.node_memo: dict = {}          # node id -> value (3 Duals)
        self.layouts: dict = {}            # root -> Layout (roots computed so far)
        self.loop_roots: set = set()       # roots computed inside loops
        self.loop_of: dict = {}            # loop root -> (Body, iteration)
        self.loaded: set = set()           # loop roots the flat code reads
        self.param_names = [names.param_ident(p.name) for p in self.model.params]
        self.seed_of: dict = {}            # scalar id -> seed key
        self.seed_expansion: dict = {}     # seed key -> {param: d angle / d param}
        self.param_sets = None             # structure.param_sets, when first needed
        self.seeds = True                  # Options.seeds
        self.frames = Frames()             # frames.analyse(model), or none (Options.frames)
        self.frame_memo: dict = {}         # frame id -> (origin, axes)
        self.pose_spin = True              # Options.pose_spin
        self._pose = False                 # not decided yet (FlatLowering.pose)
        self.joint_spin = True             # Options.joint_spin
        self._joints = None                # not decided yet (FlatLowering.joints)
        self.turn_d: dict = {}             # turn frame id -> its angle's derivatives
        self.offset_memo: dict = {}        # frame id -> o - t (FlatLowering.frame_offset)

    def pose(self):
        """(frame id, {q_k: spin w_k as 3 flat values}, t as 3 flat values) of the posed
        frame that every moving frame and every blend hangs from (the module docstring),
        or None: no such frame, its rotation not proven, or its parameters read
        elsewhere in the chain."""
        if self._pose is not False:
            return self._pose
        self._pose = None
        frames = self.frames.frames
        used = set(self.frames.turned)
        for n in self.frames.blended:
            b = self.frames.blend_of(n)
            if b is not None:
                used.update(fid for fid, _, _ in b[0])
        if not self.pose_spin or not used:
            return None

        def root(fid):
            while fid > 0 and frames[fid].parent > 0:
                fid = frames[fid].parent
            return fid
        roots = {root(fid) for fid in used}
        if len(roots) != 1:
            return None
        top = roots.pop()
        f = frames[top]
        if top <= 0 or f.kind != "map" or top not in self.frames.orthonormal:
            return None
        M = [self.scalar(x) for x in f.m]
        Q = sorted({k for x in M for k in x.d})
        P = self.model.num_params
        if not Q or any(k >= P for k in Q):
            return None

        def free(sids) -> bool:
            return not any(k in Q for s in sids for k in self.scalar(s).d)
        if not free(f.t):
            return None
        for fid, fr in enumerate(frames):
            if fid != top and fid > 0 and root(fid) == top and not (
                    free([fr.angle]) if fr.kind == "turn" else free(list(fr.m) + list(fr.t))):
                return None
        g = self.g
        name = self.names.node_ident(f.name)
        spin = {}
        for k in Q:
            # W = (dM/dq_k) M^T; w = (W21, W02, W10)
            def W(a, b):
                terms = [dmul(g, Dual(M[3 * a + j].d[k]), Dual(M[3 * b + j].v))
                         for j in range(3) if k in M[3 * a + j].d]
                return dsum(g, terms) if terms else Dual(g.const(0.0))
            w = [W(2, 1), W(0, 2), W(1, 0)]
            for a in range(3):
                g.set_hint(w[a].v, f"{name}_spin_{AXES[a]}_d_{self.param_names[k]}")
            spin[k] = [x.v for x in w]
        self._pose = (top, spin, [self.scalar(x).v for x in f.t])
        return self._pose

    def joints(self) -> bool:
        """Whether the nodes take their derivatives by the joint angles from their
        positions, z_j x (p - o_j) (the module docstring): every moving frame a chain of
        turns from the pose (or the world), every blend of such frames; decided once."""
        if self._joints is None:
            self._joints = self._joints_apply()
        return self._joints

    def _joints_apply(self) -> bool:
        if not self.joint_spin:
            return False
        frames = self.frames.frames
        pose = self.pose()
        top = pose[0] if pose is not None else 0
        for fid in self.frames.turned:
            f = fid
            while f != top:
                if f <= 0 or frames[f].kind != "turn":
                    return False
                f = frames[f].parent
        for n in self.frames.blended:
            b = self.frames.blend_of(n)
            if b is not None and any(fid != top and fid not in self.frames.turned
                                     for fid, _, _ in b[0]):
                return False
        return True

    def frame_offset(self, fid: int):
        """The origin of frame `fid` less the pose's translation (the world origin when
        there is no pose), 3 Duals, computed from the chain's own short offsets
        (`o_child - o_parent = A_parent centre`) rather than as a difference of world
        positions metres out; None for a frame that is not a chain of turns from the pose
        (or the world)."""
        if fid in self.offset_memo:
            return self.offset_memo[fid]
        f = self.frames.frames[fid]
        pose = self.pose()
        zero = Dual(self.g.const(0.0))
        if pose is None and fid in self.frames.turned:
            got = self.frame_value(fid)[0]     # the world's origin: o itself
        elif fid == 0 or (pose is not None and fid == pose[0]):
            got = [zero] * 3
        elif f.kind == "turn":
            parent = self.frame_offset(f.parent)
            got = None if parent is None else [
                dadd(self.g, parent[a], step) for a, step in enumerate(self._step(fid))]
        else:
            got = None
        if got is not None and fid > 0 and (pose is None or fid != pose[0]):
            for a in range(3):
                self.g.set_hint(got[a].v, f"{self.names.node_ident(f.name)}_o_rel_{AXES[a]}")
        self.offset_memo[fid] = got
        return got

    def _step(self, fid: int) -> list:
        """o_F - o_parent of the turn F: its centre in the parent's axes (3 Duals)."""
        f = self.frames.frames[fid]
        _, pA = self.frame_value(f.parent)
        g = self.g
        step = [dsum(g, [dmul(g, Dual(g.const(f.center[j])), pA[3 * a + j])
                         for j in range(3) if f.center[j] != 0.0] or [Dual(g.const(0.0))])
                for a in range(3)]
        for a in range(3):
            g.set_hint(step[a].v, f"{self.names.node_ident(f.name)}_step_{AXES[a]}")
        return step

    def on_axis(self, fid: int, rows) -> bool:
        """Whether local coordinates `rows` (one tuple per node or loop row) of frame `fid`
        all lie on the axis of the turn that makes it: such a point does not move with
        the turn's angle (a joint's origin and axis point, which the front end leaves
        where they are, are placed in the turn; frames.py)."""
        f = self.frames.frames[fid]
        if f.kind != "turn":
            return False
        return all(s[b] == 0.0 for s in rows for b in range(3) if f.turn_axis[b] == 0.0)

    def framed(self, g: Graph, parts: list, c: list, wsum: Dual, name: str, inv=None,
               single: bool = False) -> list:
        """A node placed by frames.py: `c + sum over parts of (w o_F + A_F s)`, with its
        derivatives. `parts`: [(frame id, w, s, on_axis)] with w a Dual, s 3 Duals (numbers
        or table columns) and on_axis whether s lies on the axis of the turn F
        (FlatLowering.on_axis); `wsum` the sum of the weights; `single`: one frame, w 1,
        c 0. `g` is the flat graph or a loop body's, `inv` maps a flat Dual into it;
        `name`: the node's C++ name.

        With the pose's spin or the joints' (the module docstring), every derivative by a
        rotation is taken from the node's position relative to the rotation's origin,
        and that difference is made of the chain's own offsets: `p - wsum t - c =
        sum (w (o_F - t) + A_F s)` (FlatLowering.frame_offset), and for a joint
        j above F the lever `sum (w (o_F - o_j) + A_F s)` (FlatLowering._jointed).
        Nothing is then a difference of world coordinates, which at a translation of
        metres would round to about 1e-12 mm in derivatives that are 0 exactly."""
        into = inv or (lambda d: d)
        pose = self.pose()
        offsets = [self.frame_offset(fid) for fid, _, _, _ in parts] \
            if pose is not None or self.joints() else [None]
        if any(o is None for o in offsets):
            frames = []
            for fid, w, s, _ in parts:
                o, A = self.frame_value(fid)
                frames.append(([into(x) for x in o], [into(x) for x in A], w, s))
            if single:
                val = affine_point(g, frames[0][0], frames[0][1], parts[0][2])
            else:
                val = blend_point(g, frames, c)
            return self.spun(g, val, wsum, c, name, inv)
        As, local = [], []
        for (fid, w, s, _), lo in zip(parts, offsets):
            _, A = self.frame_value(fid)
            A = [into(x) for x in A]
            As.append([dsum(g, [dmul(g, s[j], A[3 * a + j]) for j in range(3)])
                       for a in range(3)])
            local.append([dadd(g, dmul(g, w, into(lo[a])), As[-1][a]) for a in range(3)])
        rel = [dsum(g, [part[a] for part in local]) for a in range(3)]
        if single:      # o + A c: a position costs no more than before
            o = self.frame_value(parts[0][0])[0]
            val = [dadd(g, into(o[a]), As[0][a]) for a in range(3)]
        elif pose is not None:
            t = [into(self.scalar(x)) for x in self.frames.frames[pose[0]].t]
            val = [dsum(g, [c[a], dmul(g, wsum, t[a]), rel[a]]) for a in range(3)]
        else:
            val = [dadd(g, c[a], rel[a]) for a in range(3)]
        if pose is not None:
            for a in range(3):
                g.set_hint(rel[a].v, f"{name}_rel_{AXES[a]}")
        if self.joints():
            val = self._jointed(g, val, parts, As, name, into)
        if pose is None:
            return val
        return self._spin(g, val, [Dual(x.v) for x in rel], into)

    def _jointed(self, g: Graph, val: list, parts: list, As: list, name: str, into) -> list:
        """`val` with its derivatives by the angles of the turns it hangs from (the frames
        carry none: FlatLowering.joints): for turn j, z_j x lever_j, z_j its axis in the
        world and lever_j the parts below it relative to its origin o_j,
        `sum (w (o_F - o_j) + A_F s)`. The levers are summed up the chain from the
        deepest turn, each the one below it plus that turn's weight times its step
        (`o_child - o_j`, FlatLowering._step), so that no lever is a difference of
        positions. A part on the axis of its own turn has no lever there, and a turn that
        only such parts hang from no derivative at all."""
        frames = self.frames.frames
        own: dict = {}                        # turn -> the parts in that frame
        for i, (fid, _, _, _) in enumerate(parts):
            if frames[fid].kind == "turn":
                own.setdefault(fid, []).append(i)
        below: dict = {}                      # turn -> the turns it is the parent of
        turns = set()                         # every turn a part hangs from
        for fid in own:
            f = fid
            while frames[f].kind == "turn" and f not in turns:
                turns.add(f)
                if frames[frames[f].parent].kind == "turn":
                    below.setdefault(frames[f].parent, set()).add(f)
                f = frames[f].parent
        acc = [dict(v.d) for v in val]
        full: dict = {}                       # turn -> (lever of all parts below, weight)
        # a frame comes after its parent in frames.py's list: children first from the end
        for j in sorted(turns, reverse=True):
            terms = [[] for _ in range(3)]
            weight = []
            axial = []
            for i in own.get(j, ()):
                weight.append(parts[i][1])
                if parts[i][3]:
                    axial.append(As[i])
                else:
                    for r in range(3):
                        terms[r].append(As[i][r])
            for c in sorted(below.get(j, ())):
                lev, w = full[c]
                step = self._step(c)
                weight.append(w)
                for r in range(3):
                    terms[r] += [lev[r], dmul(g, w, into(Dual(step[r].v)))]
            w = dsum(g, weight)
            lever = [Dual(dsum(g, terms[r]).v if terms[r] else g.const(0.0))
                     for r in range(3)]
            whole = [dsum(g, [lever[r]] + [x[r] for x in axial]) for r in range(3)]
            full[j] = ([Dual(x.v) for x in whole], w)
            d_angle = self.turn_d.get(j)
            if not d_angle or all(g.is_const(x.v, 0.0) for x in lever):
                continue                      # a constant angle, or nothing that it moves
            _, A = self.frame_value(j)
            ax = frames[j].turn_axis
            z = [dsum(g, [dmul(g, Dual(g.const(ax[b])), into(Dual(A[3 * r + b].v)))
                          for b in range(3) if ax[b] != 0.0]) for r in range(3)]
            joint = self.names.node_ident(frames[j].name)
            for r in range(3):
                g.set_hint(lever[r].v, f"{name}_rel_{joint}_{AXES[r]}")
                g.set_hint(z[r].v, f"{joint}_turn_{AXES[r]}")
            turn = [dsub(g, dmul(g, z[1], lever[2]), dmul(g, z[2], lever[1])),
                    dsub(g, dmul(g, z[2], lever[0]), dmul(g, z[0], lever[2])),
                    dsub(g, dmul(g, z[0], lever[1]), dmul(g, z[1], lever[0]))]
            for key, coef in d_angle.items():
                for a in range(3):
                    term = dmul(g, into(Dual(coef)), turn[a]).v
                    acc[a][key] = g.add(acc[a][key], term) if key in acc[a] else term
        return [Dual(val[a].v, dict(sorted(acc[a].items()))) for a in range(3)]

    def _spin(self, g: Graph, val: list, d: list, into) -> list:
        """`val` with its derivatives by the pose's rotation, w_k x d, d = p - t (less the
        blend's constant and weights: FlatLowering.framed)."""
        _, spin, _ = self.pose()
        out = []
        for a in range(3):
            b, e = (a + 1) % 3, (a + 2) % 3
            acc = dict(val[a].d)
            for k, w in spin.items():
                x = dsub(g, dmul(g, into(Dual(w[b])), d[e]), dmul(g, into(Dual(w[e])), d[b]))
                assert k not in acc, "a frame of the pose carries a derivative by its rotation"
                acc[k] = x.v
            out.append(Dual(val[a].v, dict(sorted(acc.items()))))
        return out

    def spun(self, g: Graph, val: list, wsum: Dual, c: list, name: str, inv=None) -> list:
        """The node value `val` (in graph `g`; `inv` maps a flat Dual into it) with its
        derivatives by the pose's rotation, w_k x (p - wsum t - c), when the frames carry
        none (FlatLowering.pose) but a frame of the node is no chain of turns from it
        (FlatLowering.framed computes p - t from the chain otherwise). `name`: the
        node's C++ name, for p - t."""
        pose = self.pose()
        if pose is None:
            return val
        into = inv or (lambda d: d)
        t = pose[2]
        d = [dsub(g, Dual(val[a].v), dadd(g, dmul(g, wsum, into(Dual(t[a]))), c[a]))
             for a in range(3)]
        for a in range(3):
            g.set_hint(d[a].v, f"{name}_rel_{AXES[a]}")
        return self._spin(g, val, [Dual(x.v) for x in d], into)

    def frame_value(self, fid: int):
        """The origin (3 Duals) and axes (9 Duals, row-major: column j is axis j) of frame
        `fid` of frames.py, computed once in the flat graph from its parent's."""
        got = self.frame_memo.get(fid)
        if got is not None:
            return got
        f = self.frames.frames[fid]
        g = self.g
        zero, one = Dual(g.const(0.0)), Dual(g.const(1.0))
        if f.kind == "world":
            o = [zero] * 3
            A = [one if i % 4 == 0 else zero for i in range(9)]
        else:
            po, pA = self.frame_value(f.parent)
            if f.kind == "map":
                M = [self.scalar(s) for s in f.m]
                t = [self.scalar(s) for s in f.t]
                pose = self.pose()
                if pose is not None and pose[0] == fid:
                    # the pose: its rotation's derivatives come from the nodes' positions
                    M = [Dual(x.v, {k: v for k, v in x.d.items() if k not in pose[1]})
                         for x in M]
                o = [dsum(g, [dmul(g, M[3 * a + k], po[k]) for k in range(3)] + [t[a]])
                     for a in range(3)]
                A = [dsum(g, [dmul(g, M[3 * i + k], pA[3 * k + j]) for k in range(3)])
                     for i in range(3) for j in range(3)]
            else:   # a turn about a constant local axis, through a local centre
                name = self.names.node_ident(f.name)
                angle = self.seeded(f.angle, name + "_angle")
                if self.joints():
                    # the nodes take the angle's derivatives from their positions
                    self.turn_d[fid] = dict(angle.d)
                    angle = Dual(angle.v)
                R = rotation_const_axis(g, f.turn_axis, dual_op(g, "cos", [angle]),
                                        dual_op(g, "sin", [angle]))
                o = affine_point(g, po, pA, [Dual(g.const(x)) for x in f.center])
                if f.basis != IDENTITY:      # A B, so that the turn is about e_turn_axis
                    B = [Dual(g.const(x)) for x in f.basis]
                    pA = [dsum(g, [dmul(g, pA[3 * i + m], B[3 * m + j]) for m in range(3)])
                          for i in range(3) for j in range(3)]
                A = [dsum(g, [dmul(g, pA[3 * i + m], R[3 * m + j]) for m in range(3)])
                     for i in range(3) for j in range(3)]
            name = self.names.node_ident(f.name)
            _hint_node(g, o, name + "_o", self.param_names)
            for j in range(3):
                _hint_node(g, [A[3 * a + j] for a in range(3)], f"{name}_axis{AXES[j]}",
                           self.param_names)
        self.frame_memo[fid] = (o, A)
        return o, A

    def seeded(self, sid: int, name: str) -> Dual:
        """The Dual of scalar `sid` as a seed (see the module docstring), or its plain Dual
        when it depends on fewer than two parameters (no work to save)."""
        val = self.scalar(sid)
        if not self.seeds or len(val.d) < 2:
            return val
        key = self.seed_of.get(sid)
        if key is None:
            key = self.seed_of[sid] = len(self.param_names)
            self.seed_expansion[key] = dict(val.d)
            self.param_names.append(name)
        return Dual(val.v, {key: self.g.const(1.0)})

    def structural(self, val: list, nodes) -> list:
        """An output node's value with only the derivatives its IR can have (per
        coordinate, those of the parameters some node of `nodes`, the members of one loop
        or one node, reads: structure.param_sets); the others are 0 for every value."""
        if self.param_sets is None:
            self.param_sets = param_sets(self.model)
        allowed = [frozenset().union(*(self.param_sets[n][a] for n in nodes))
                   for a in range(3)]
        if all(p in allowed[a] for a in range(3) for p in val[a].d):
            return val
        return [Dual(d.v, {p: x for p, x in d.d.items() if p in allowed[a]})
                for a, d in enumerate(val)]

    def expand(self, g: Graph, val: list, outer=None) -> list:
        """The node value `val` with its seed derivatives turned into parameter ones.
        `outer` maps a flat value into `g` (a loop body's invariants)."""
        P = self.model.num_params
        if all(p < P for d in val for p in d.d):
            return val
        out = []
        for d in val:
            acc = {p: x for p, x in d.d.items() if p < P}
            for key, x in d.d.items():
                if key >= P:
                    part = {p: outer(e) if outer else e
                            for p, e in self.seed_expansion[key].items()}
                    acc = _combine(g, acc, None, part, x)
            out.append(Dual(d.v, acc))
        return out

    def scalar(self, sid: int) -> Dual:
        memo = self.scalar_memo
        if sid in memo:
            return memo[sid]
        scalars = self.model.scalars
        stack = [sid]
        g = self.g
        while stack:
            s = stack[-1]
            if s in memo:
                stack.pop()
                continue
            sc = scalars[s]
            if sc.op == "const":
                memo[s] = Dual(g.const(sc.args[0]))
            elif sc.op == "param":
                memo[s] = dparam(g, sc.args[0])
            elif sc.op == "comp":
                memo[s] = self.node(sc.args[0])[sc.args[1]]
            else:
                missing = [a for a in sc.args if a not in memo]
                if missing:
                    stack.extend(missing)
                    continue
                memo[s] = dual_op(g, sc.op, [memo[a] for a in sc.args])
            stack.pop()
        return memo[sid]

    def node(self, n: int) -> list:
        """The value of a node that is already computed: lowered here, or a loop's root
        loaded from scratch storage."""
        val = self.node_memo.get(n)
        if val is not None:
            return val
        if n in self.loop_roots:
            lay = self.layouts[n]
            g = self.g
            known = self.known(n)
            loads = []
            for k, st in enumerate(lay.stages):
                if known[k] is not None:
                    loads.append(g.const(known[k]))
                else:
                    loads.append(g.load(("scratch", n, k), st))
                    self.loaded.add(n)
            val = [Dual(loads[a]) for a in range(3)]
            for k, (a, p) in enumerate(lay.entries[3:], start=3):
                if not g.is_const(loads[k], 0.0):
                    val[a].d[p] = loads[k]
            self.node_memo[n] = val
            return val
        raise KeyError(f"node {n} used before it is computed")  # pragma: no cover

    def known(self, r: int) -> list:
        """The entries of root `r` (layout order) that are numbers, None for the others."""
        if r in self.loop_of:
            body, m = self.loop_of[r]
            bg = body.g
            out = []
            for v in node_values(body.result):
                op = bg.ops[v]
                out.append(bg.args[v][0] if op == "const" else
                           float(bg.columns[bg.args[v][0]][m]) if op == "tab" else None)
            return out
        g = self.g
        return [g.args[v][0] if g.ops[v] == "const" else None
                for v in node_values(self.node_memo[r])]

    def lower_cluster(self, root: int) -> list:
        g = self.g
        nodes = self.model.nodes
        for n in self.plan.clusters[root].tree:
            dep = nodes[n].dep
            g.current_origin = n
            blend = self.frames.blend_of(n)
            placed = self.frames.of(n) if blend is None else None
            if placed is not None and placed[0] != 0:
                k = lambda x: Dual(g.const(x))
                zero, one = k(0.0), k(1.0)
                fid, c = placed
                val = self.framed(g, [(fid, one, [k(x) for x in c], self.on_axis(fid, [c]))],
                                  [zero] * 3, one, self.names.node_ident(nodes[n].name),
                                  single=True)
            elif blend is not None:
                k = lambda x: Dual(g.const(x))
                parts = [(fid, k(w), [k(x) for x in sv], self.on_axis(fid, [sv]))
                         for fid, w, sv in blend[0]]
                val = self.framed(g, parts, [k(x) for x in blend[1]],
                                  k(sum(w for _, w, _ in blend[0])),
                                  self.names.node_ident(nodes[n].name))
            else:
                node_ops, scalar_ops, numbers = dep.operands()
                ins = [self.node(m) for m in node_ops]
                sc = [self.scalar(s) for s in scalar_ops]
                if dep.kind == "rotate":
                    sc[ANGLE] = self.seeded(dep.angle,
                                            self.names.node_ident(nodes[n].name) + "_angle")
                k = [Dual(g.const(x)) for x in numbers]
                _hint_dep(g, dep.kind, sc, self.param_names)
                val = lower_dep(g, dep.kind, ins, sc, k)
            if n == root and nodes[n].normal:
                val = self.structural(self.expand(g, val), (n,))
            _hint_node(g, val, self.names.node_ident(nodes[n].name), self.param_names)
            self.node_memo[n] = val
        val = self.node_memo[root]
        self.layouts[root] = node_layout(g, val)
        return val


class Split(Exception):
    """Members of a loop read roots with different layouts at one slot."""

    def __init__(self, keys):
        super().__init__("layout split")
        self.keys = keys


@dataclass
class Body:
    """One lowered loop: members, their tables, and the body graph."""
    members: list                  # roots, in iteration order
    g: Graph
    result: list                   # value of the root (3 Duals in the body graph)
    layout: Layout
    ext: list = field(default_factory=list)         # slot -> [root per member]
    rep_tree: list = field(default_factory=list)    # the first member's tree


class BodyLowering:
    """Lowers a group of clusters with equal signatures into one loop body."""

    def __init__(self, flat: FlatLowering, members: list):
        self.flat = flat
        self.plan = flat.plan
        self.model = flat.model
        self.members = members
        fg = flat.g
        self.g = Graph(fg.param_stage, fold=fg.fold, cse=fg.cse, rows=len(members))
        self.g.outer = fg
        self.scalar_memo: dict = {}
        self.node_memo: dict = {}
        self.inv_memo: dict = {}
        self.ext_memo: dict = {}
        self.body = Body(members, self.g, [], None)

    # -- operands ---------------------------------------------------------------
    def _inv(self, d: Dual) -> Dual:
        fg = self.flat.g
        def one(v):
            w = self.inv_memo.get(v)
            if w is None:
                if fg.ops[v] == "const":
                    w = self.g.const(fg.args[v][0])
                else:
                    w = self.g.inv(v, fg.stage[v])
                self.inv_memo[v] = w
            return w
        return Dual(one(d.v), {p: one(x) for p, x in d.d.items()})

    def _node(self, vec: tuple, treepos: dict, vals: list) -> list:
        first = vec[0]
        if vec.count(first) == len(vec):
            return [self._inv(d) for d in self.flat.node(first)]
        pos = treepos.get(first)
        if pos is not None:
            return vals[pos]
        val = self.ext_memo.get(vec)
        if val is not None:
            return val
        lays = self.flat.layouts
        lay = lays[first]
        if any(lays[r] != lay for r in vec):
            raise Split([lays[r] for r in vec])
        # Entries every member knows as a number (a fixed point, a coordinate a rotation
        # leaves alone) are table columns; only the others are loaded from scratch.
        known = [self.flat.known(r) for r in vec]
        g = self.g
        entries = []
        slot = None
        for k, st in enumerate(lay.stages):
            col = [kn[k] for kn in known]
            if all(x is not None for x in col):
                entries.append(g.table(col))
            else:
                if slot is None:
                    slot = len(self.body.ext)
                    self.body.ext.append(list(vec))
                entries.append(g.load(("ext", slot, k), st))
        val = [Dual(entries[a]) for a in range(3)]
        for k, (a, p) in enumerate(lay.entries[3:], start=3):
            if not g.is_const(entries[k], 0.0):
                val[a].d[p] = entries[k]
        self.ext_memo[vec] = val
        return val

    def _scalar(self, vec: tuple, treepos: dict, vals: list) -> Dual:
        memo = self.scalar_memo
        r = memo.get(vec)
        if r is not None:
            return r
        first = vec[0]
        if vec.count(first) == len(vec):
            r = self._inv(self.flat.scalar(first)) if self._flat_ok(first) else None
        if r is None:
            scalars = self.model.scalars
            sc = scalars[first]
            g = self.g
            if sc.op == "const":
                r = Dual(g.table([scalars[s].args[0] for s in vec]))
            elif sc.op == "param":
                r = self._inv(self.flat.scalar(first))
            elif sc.op == "comp":
                nodes = tuple(scalars[s].args[0] for s in vec)
                r = self._node(nodes, treepos, vals)[sc.args[1]]
            else:
                args = [self._scalar(tuple(scalars[s].args[k] for s in vec), treepos, vals)
                        for k in range(len(sc.args))]
                r = dual_op(g, sc.op, args)
        memo[vec] = r
        return r

    def _flat_ok(self, sid: int) -> bool:
        """A scalar shared by every member can be computed before the loop unless it
        reads a node of this loop's own trees (then it is not shared)."""
        owner = self.plan.owner
        mine = set(self.members)
        return all(owner[n] not in mine for n in self.plan.scalar_refs[sid])

    # -- the body ---------------------------------------------------------------
    def lower(self) -> Body:
        plan, model, g = self.plan, self.model, self.g
        trees = [plan.clusters[r].tree for r in self.members]
        rep = trees[0]
        treepos = {n: i for i, n in enumerate(rep)}
        names = self.flat.names
        vals: list = []
        frames = self.flat.frames
        for pos in range(len(rep)):
            # Every member's operands in operand order (equal signatures: equal counts).
            members = [model.nodes[t[pos]].dep.args for t in trees]
            dep0 = model.nodes[rep[pos]].dep
            spec = dep0.spec
            g.current_origin = rep[pos]
            places = [frames.of(t[pos]) if frames.blend_of(t[pos]) is None else None
                      for t in trees]
            fid = places[0][0] if places[0] is not None else 0
            if fid != 0 and all(pl is not None and pl[0] == fid for pl in places):
                # in one moving frame: o + A c, the local coordinates from the tables
                rows = [pl[1] for pl in places]
                c = [Dual(g.table([r[j] for r in rows])) for j in range(3)]
                zero, one = Dual(g.const(0.0)), Dual(g.const(1.0))
                val = self.flat.framed(g, [(fid, one, c, self.flat.on_axis(fid, rows))],
                                       [zero] * 3, one,
                                       names.loop_ident(model.nodes[rep[pos]].name),
                                       self._inv, single=True)
                if pos == len(rep) - 1 and model.nodes[rep[pos]].normal:
                    val = self.flat.structural(
                        self.flat.expand(g, val, lambda v: self._inv(Dual(v)).v),
                        [t[pos] for t in trees])
                _hint_node(g, val, names.loop_ident(model.nodes[rep[pos]].name),
                           self.flat.param_names)
                vals.append(val)
                continue
            blends = [frames.blend_of(t[pos]) for t in trees]
            key = tuple(f for f, _, _ in blends[0][0]) if blends[0] is not None else None
            if key is not None and all(b is not None and tuple(f for f, _, _ in b[0]) == key
                                       for b in blends):
                # a combination of points of several frames: the weights and local
                # coordinates from the tables
                parts = []
                for i, fid in enumerate(key):
                    w = Dual(g.table([b[0][i][1] for b in blends]))
                    rows = [b[0][i][2] for b in blends]
                    sv = [Dual(g.table([r[j] for r in rows])) for j in range(3)]
                    parts.append((fid, w, sv, self.flat.on_axis(fid, rows)))
                c = [Dual(g.table([b[1][j] for b in blends])) for j in range(3)]
                wsum = Dual(g.table([sum(w for _, w, _ in b[0]) for b in blends]))
                val = self.flat.framed(g, parts, c, wsum,
                                       names.loop_ident(model.nodes[rep[pos]].name), self._inv)
                if pos == len(rep) - 1 and model.nodes[rep[pos]].normal:
                    val = self.flat.structural(
                        self.flat.expand(g, val, lambda v: self._inv(Dual(v)).v),
                        [t[pos] for t in trees])
                _hint_node(g, val, names.loop_ident(model.nodes[rep[pos]].name),
                           self.flat.param_names)
                vals.append(val)
                continue
            ins = [self._node(vec, treepos, vals)
                   for vec in zip(*map(spec.node_inputs, members))] \
                if spec.node_inputs(members[0]) else []
            sc = [self._scalar(vec, treepos, vals)
                  for vec in zip(*map(spec.scalar_inputs, members))] \
                if spec.scalar_inputs(members[0]) else []
            if dep0.kind == "rotate" and \
                    all(model.nodes[t[pos]].dep.angle == dep0.angle for t in trees) and \
                    self._flat_ok(dep0.angle):
                # one angle for every member: a seed of the flat code
                sc[ANGLE] = self._inv(self.flat.seeded(
                    dep0.angle, names.loop_ident(model.nodes[rep[pos]].name) + "_angle"))
            if spec.numbers(members[0]):
                table = np.array(list(map(spec.numbers, members)), dtype=np.float64)
                k = [Dual(g.table(table[:, j])) for j in range(table.shape[1])]
            else:
                k = []
            _hint_dep(g, dep0.kind, sc, self.flat.param_names, self.flat.g)
            val = lower_dep(g, dep0.kind, ins, sc, k)
            if pos == len(rep) - 1 and model.nodes[rep[pos]].normal:
                val = self.flat.structural(
                    self.flat.expand(g, val, lambda v: self._inv(Dual(v)).v),
                    [t[pos] for t in trees])
            _hint_node(g, val, names.loop_ident(model.nodes[rep[pos]].name),
                       self.flat.param_names)
            vals.append(val)
        self.body.result = vals[-1]
        self.body.layout = node_layout(g, vals[-1])
        self.body.rep_tree = rep
        return self.body


def lower_loop(flat: FlatLowering, members: list, loop_min: int) -> list:
    """Lowers a loop group; returns one Body per part (a group splits where members read
    roots of different layouts). Parts shorter than `loop_min` come back as roots to
    emit straight-line: the result is a list of Body or int."""
    try:
        body = BodyLowering(flat, members).lower()
    except Split as s:
        parts: dict = {}
        for r, key in zip(members, s.keys):
            parts.setdefault(key, []).append(r)
        out = []
        for part in parts.values():
            if len(part) >= loop_min:
                out.extend(lower_loop(flat, part, loop_min))
            else:
                out.extend(part)
        return out
    for m, r in enumerate(members):
        flat.layouts[r] = body.layout
        flat.loop_roots.add(r)
        flat.loop_of[r] = (body, m)
    return [body]
