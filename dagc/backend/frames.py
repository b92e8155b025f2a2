"""Frames: which nodes are fixed points of a moving affine frame (IR level).

An articulated model (a hand, the paper's second application) is a chain of frames: each
joint's frame is its parent's child turned about one of its own axes, and every node of a
segment is `frame.at(u, v, w)`. In the IR that is four nodes per frame (origin and axis
points) rotated one by one about an axis that is the difference of two of them, with
the axis normalised at every node. This analysis finds the structure again:

- a *frame* is an origin `o` and three axis vectors (the columns of `A`); the world frame
  is `o = 0, A = I`;
- a node *in* frame F at local coordinates `c` is the point `o + A c`, with `c` constant;
- a `fixed` node is in the world frame; a `linear` node whose terms are all in one frame,
  with weights summing to 1 (an affine combination), is in that frame (a term in a frame
  that a turn came from counts when the turn leaves it where it is: the front end does
  not rotate a frame's points on the axis); a `transform` or
  `affine` of a node in F is in the frame `(M o + t, M A)`; a `rotate` of a node in F,
  about an axis and through a centre that are themselves constant in F's coordinates, is
  in the frame `(o + A c_centre, A Rot(c_axis, angle))` when F is orthonormal, and its
  local coordinates become `c - c_centre`.

A turn about an axis that is no coordinate axis of its frame (a finger whose rest axes
are its own) changes basis once, so that its axis is a coordinate axis in the turned
frame (`Frame.basis`). A node on the axis of exactly one turn of its frame (a joint's
origin and axis point, which the front end leaves where they are) is placed in that
turn. A `linear` node of nodes of several frames (skin over a joint: the mean of its two
segments' points) is a *blend*, `sum_F (w o_F + A_F s_F)`, lowered from the frames too,
and a ring of such nodes is one loop; a point of the ring that lies on the joint's axis,
and so in one frame, joins it as a blend with weight 0 in the other (`_join_rings`).

Orthonormal (A a rotation): the world frame; a rotated orthonormal frame; a `transform`
of one by a matrix that is a rotation for every parameter value, which `is_rotation`
proves by expanding R^T R = I and det R = 1 as polynomials (the rotation of a quaternion,
normalised, is one). Only then is a turn about the frame's own axis `A Rot_local`,
whatever the angle, and cheap: the lowering (lower.py) computes each frame once, with its
derivatives, and every node in it as `o + A c`.

The analysis only reads the IR; nodes it cannot place (after a scale, an expression, a
rotation about an axis that is not the frame's) are lowered as before.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Optional

from .. import ir

# Local coordinates within this of an integer are that integer (a child frame's axis
# point at d + e_x, less its origin d, is e_x up to rounding).
SNAP = 1e-12
IDENTITY = (1.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 1.0)


@dataclass(frozen=True)
class Frame:
    """kind "world"; "map" (parent, R/M scalars `m`, t scalars); "turn" (parent,
    constant unit axis and centre in the parent's coordinates, angle scalar).

    A turn's axes are `A B Rot(turn_axis, angle)` with a constant orthonormal `basis` B
    (row-major) whose column `turn_axis` is the axis, so that in the turned frame the
    axis is a coordinate axis: its points keep their coordinates (the origin and axis
    point of a joint), and a frame built at rest with axes of its own (a finger's
    direction) costs the basis change once, its joints after it turn about e_x."""
    kind: str
    parent: int = -1
    m: tuple = ()
    t: tuple = ()
    axis: tuple = ()
    center: tuple = ()
    angle: int = -1
    name: str = "world"      # after the first node placed in it (for the C++ names)
    basis: tuple = IDENTITY
    turn_axis: tuple = ()


@dataclass
class Frames:
    frames: list = field(default_factory=list)     # frame id -> Frame
    placed: dict = field(default_factory=dict)     # node id -> (frame id, c)
    turned: set = field(default_factory=set)       # frames that are turns or in one
    # node id -> (((frame id, w, s), ...), c): sum of w o + A s over frames, plus c, for
    # an affine combination of nodes of several frames (skin that bends over a joint as
    # the mean of its two segments' points)
    blended: dict = field(default_factory=dict)
    orthonormal: set = field(default_factory=set)  # frames proven orthonormal

    def of(self, n: int):
        """Where node `n` is lowered as `o + A c`: (frame id, c) for the nodes of frames
        that turn (a frame that is only mapped, like every node of a posed mesh, is
        nothing the dependency does not compute as cheaply), else None."""
        got = self.placed.get(n)
        return got if got is not None and got[0] in self.turned else None

    def blend_of(self, n: int):
        """Where node `n` is lowered as a sum over frames of `w o + A s` (plus a constant):
        a combination of nodes of several frames, one of which turns; else None. It comes
        before `of`: a ring point that also lies in one frame stays with its ring."""
        got = self.blended.get(n)
        if got is None or not any(fid in self.turned for fid, _, _ in got[0]):
            return None
        return got


def _base(name: str) -> str:
    """A frame's name from a node's: `index_pip.x` -> `index_pip`."""
    return name.rsplit(".", 1)[0] if "." in name else name


def _reads_nodes(model: ir.Model) -> list:
    """Per scalar: whether it reads a node coordinate (directly or through operands)."""
    out = [False] * len(model.scalars)
    for sid, sc in enumerate(model.scalars):     # operands come first
        if sc.op == "comp":
            out[sid] = True
        elif sc.op not in ("const", "param"):
            out[sid] = any(out[a] for a in sc.args)
    return out


def _basis(k) -> tuple:
    """(B, turn axis): B orthonormal with det 1 (row-major) and B turn_axis = k. A
    coordinate axis (or its opposite) needs none."""
    for a in range(3):
        if abs(abs(k[a]) - 1.0) <= SNAP:
            return IDENTITY, tuple(k)
    a = max(range(3), key=lambda i: abs(k[i]))
    b, c = (a + 1) % 3, (a + 2) % 3
    e = [0.0, 0.0, 0.0]
    e[b] = 1.0
    d = sum(k[i] * e[i] for i in range(3))
    u = [e[i] - d * k[i] for i in range(3)]
    n = math.sqrt(sum(x * x for x in u))
    u = [x / n for x in u]
    w = [k[1] * u[2] - k[2] * u[1], k[2] * u[0] - k[0] * u[2], k[0] * u[1] - k[1] * u[0]]
    B = [0.0] * 9
    for i in range(3):
        B[3 * i + a], B[3 * i + b], B[3 * i + c] = k[i], u[i], w[i]
    axis = [0.0, 0.0, 0.0]
    axis[a] = 1.0
    return tuple(B), tuple(axis)


def _bt(B, v) -> list:
    """B^T v."""
    return [sum(B[3 * i + j] * v[i] for i in range(3)) for j in range(3)]


def _snap(c) -> tuple:
    out = []
    for x in c:
        r = round(x)
        out.append(float(r) if abs(x - r) <= SNAP else float(x))
    return tuple(out)


class _Linear:
    """Scalars as linear forms over node coordinates: {(node, axis): coef}, const."""

    def __init__(self, model: ir.Model):
        self.model = model
        self.memo: dict = {}

    def form(self, sid: int):
        if sid in self.memo:
            return self.memo[sid]
        sc = self.model.scalars[sid]
        op, a = sc.op, sc.args
        r = None
        if op == "const":
            r = ({}, float(a[0]))
        elif op == "comp":
            r = ({(a[0], a[1]): 1.0}, 0.0)
        elif op in ("add", "sub"):
            x, y = self.form(a[0]), self.form(a[1])
            if x is not None and y is not None:
                k = 1.0 if op == "add" else -1.0
                d = dict(x[0])
                for key, v in y[0].items():
                    d[key] = d.get(key, 0.0) + k * v
                r = ({key: v for key, v in d.items() if v != 0.0}, x[1] + k * y[1])
        elif op == "neg":
            x = self.form(a[0])
            if x is not None:
                r = ({key: -v for key, v in x[0].items()}, -x[1])
        elif op in ("mul", "div"):
            x, y = self.form(a[0]), self.form(a[1])
            if x is not None and y is not None:
                if op == "mul" and not x[0]:
                    x, y = y, x
                if not y[0] and (op == "mul" or y[1] != 0.0):
                    f = y[1] if op == "mul" else 1.0 / y[1]
                    r = ({key: v * f for key, v in x[0].items() if v * f != 0.0}, x[1] * f)
        self.memo[sid] = r
        return r

    def vector(self, sids) -> Optional[tuple]:
        """Three scalars as sum_n coef_n * node_n + const (the same coefficients for each
        coordinate): ({node: coef}, (c0, c1, c2)), or None."""
        forms = [self.form(s) for s in sids]
        if any(f is None for f in forms):
            return None
        coef: dict = {}
        for a, (d, _) in enumerate(forms):
            for (n, axis), v in d.items():
                if axis != a:
                    return None
                coef.setdefault(n, [0.0, 0.0, 0.0])[a] = v
        out = {}
        for n, vs in coef.items():
            if vs[0] != vs[1] or vs[1] != vs[2]:
                return None
            out[n] = vs[0]
        return out, tuple(f[1] for f in forms)


def analyse(model: ir.Model) -> Frames:
    out = Frames()
    out.frames.append(Frame("world"))
    memo: dict = {}
    lin = _Linear(model)
    rot = _Rotations(model)
    reads = _reads_nodes(model)
    orthonormal: dict = {0: True}

    def is_orthonormal(fid: int) -> bool:
        """Proven only when a turn needs it (a posed mesh has a frame per node)."""
        if fid not in orthonormal:
            f = out.frames[fid]
            orthonormal[fid] = f.kind == "turn" or (
                is_orthonormal(f.parent) and rot.is_rotation(f.m))
        return orthonormal[fid]

    def frame(key, make):
        fid = memo.get(key)
        if fid is None:
            fid = memo[key] = len(out.frames)
            out.frames.append(make())
        return fid

    def moved(c, src: int, dst: int, point: bool = True):
        """The local coordinates in frame `dst` of the point (or vector) at `c` in frame
        `src`, when `dst` comes from `src` by turns that all leave it where it is (it lies
        on their axes: a frame turned about its own x axis keeps its origin and x point);
        None otherwise."""
        path = []
        f = dst
        while f != src:
            if f <= 0 or out.frames[f].kind != "turn":
                return None
            path.append(f)
            f = out.frames[f].parent
        for fid in reversed(path):
            fr = out.frames[fid]
            d = [c[a] - fr.center[a] for a in range(3)] if point else list(c)
            k = fr.axis
            cross = (d[1] * k[2] - d[2] * k[1], d[2] * k[0] - d[0] * k[2],
                     d[0] * k[1] - d[1] * k[0])
            if max(abs(x) for x in cross) > SNAP * max(1.0, max(abs(x) for x in d)):
                return None
            c = _snap(_bt(fr.basis, d))
        return c

    def local(coef: dict, const: tuple, point: bool, target=None):
        """The local coordinates of sum coef_n node_n + const, all nodes in one frame (or
        their combinations, frame by frame, fixed by the turns from theirs to it): (frame,
        c), None otherwise. A point's weights sum to 1, a vector's to 0; outside the world
        frame a constant part has no local meaning."""
        if any(n not in out.placed for n in coef):
            return None
        groups: dict = {}        # source frame -> (weight, weighted sum of coordinates)
        for n, w in coef.items():
            src, cn = out.placed[n]
            gw, gs = groups.get(src, (0.0, (0.0, 0.0, 0.0)))
            groups[src] = (gw + w, tuple(gs[a] + w * cn[a] for a in range(3)))
        candidates = [target] if target is not None else sorted(groups or {0: 0},
                                                                reverse=True)
        for fid in candidates:
            c = [0.0, 0.0, 0.0]
            for src, (gw, gs) in groups.items():
                if src == fid:
                    part = gs
                elif abs(gw) > SNAP:        # gw times a point
                    m = moved([x / gw for x in gs], src, fid)
                    part = None if m is None else [gw * x for x in m]
                else:                       # a vector
                    part = moved(gs, src, fid, point=False)
                if part is None:
                    break
                for a in range(3):
                    c[a] += part[a]
            else:
                break
        else:
            return None
        if fid != 0:
            if any(x != 0.0 for x in const) or \
                    abs(sum(coef.values()) - (1.0 if point else 0.0)) > SNAP:
                return None
        else:
            c = [c[a] + const[a] for a in range(3)]
        return fid, _snap(c)

    pending = []            # combinations of several frames' nodes, for after the loop
    for n, node in enumerate(model.nodes):
        dep = node.dep
        k = dep.kind
        got = None
        if k == "fixed":
            got = (0, tuple(float(x) for x in dep.c))
        elif k == "linear":
            coef: dict = {}
            for w, m in dep.terms:
                coef[m] = coef.get(m, 0.0) + w
            got = local(coef, tuple(dep.c), True)
            if all(m in out.placed for m in coef):
                pending.append((n, coef, tuple(float(x) for x in dep.c)))
        elif k in ("transform", "affine") and dep.p in out.placed and \
                not any(reads[s] for s in dep.scalar_inputs()):
            fp, c = out.placed[dep.p]
            m = dep.R if k == "transform" else dep.M
            fid = frame(("map", fp, tuple(m), tuple(dep.t)),
                        lambda: Frame("map", fp, tuple(m), tuple(dep.t), name=_base(node.name)))
            got = (fid, c)
        elif k == "rotate" and dep.p in out.placed and not reads[dep.angle]:
            ax, cen = lin.vector(dep.axis), lin.vector(dep.center)
            if ax is not None and cen is not None:
                # the frame of the turn: the deepest one of the point, the axis and the
                # centre that all three are constant in
                fids = {out.placed[m][0] for m in [dep.p, *ax[0], *cen[0]]
                        if m in out.placed}
                for fp in sorted(fids, reverse=True):
                    c = local({dep.p: 1.0}, (0.0, 0.0, 0.0), True, fp)
                    la, lc = local(*ax, False, fp), local(*cen, True, fp)
                    if c is None or la is None or lc is None or not any(la[1]) or \
                            not is_orthonormal(fp):
                        continue
                    norm = math.sqrt(sum(x * x for x in la[1]))
                    axis = _snap(tuple(x / norm for x in la[1]))
                    center = lc[1]
                    B, turn_axis = _basis(axis)
                    fid = frame(("turn", fp, axis, dep.angle, center),
                                lambda: Frame("turn", fp, axis=axis, center=center,
                                              angle=dep.angle, name=_base(node.name),
                                              basis=B, turn_axis=turn_axis))
                    got = (fid, _snap(_bt(B, [c[1][a] - center[a] for a in range(3)])))
                    break
        if got is not None:
            out.placed[n] = got

    # A point on the axis of exactly one turn of its frame (a joint's origin and axis
    # point, which the front end does not rotate) is that turn's too: placed there, the
    # nodes of one turned frame are one frame's, and a skin point that reads them is in
    # the same frames as its ring's other points.
    turns: dict = {}
    for fid, f in enumerate(out.frames):
        if f.kind == "turn":
            turns.setdefault(f.parent, []).append(fid)
    for n in sorted(out.placed):
        fid, c = out.placed[n]
        while True:
            fixing = [(t, m) for t in turns.get(fid, ()) if (m := moved(c, fid, t)) is not None]
            if len(fixing) != 1:
                break
            fid, c = fixing[0]
        out.placed[n] = (fid, tuple(c))
    for n, coef, const in pending:
        groups: dict = {}
        for m, w in coef.items():
            src, cm = out.placed[m]
            gw, gs = groups.get(src, (0.0, (0.0, 0.0, 0.0)))
            groups[src] = (gw + w, tuple(gs[a] + w * cm[a] for a in range(3)))
        if len(groups) >= 2:    # also when one frame could hold it: a ring is one loop
            out.blended[n] = (tuple((fid, gw, _snap(gs)) for fid, (gw, gs)
                                    in sorted(groups.items())), const)
    for fid, f in enumerate(out.frames):        # parents come first
        if f.kind == "turn" or (f.parent >= 0 and f.parent in out.turned):
            out.turned.add(fid)
    out.orthonormal = {fid for fid, ok in orthonormal.items() if ok}
    _join_rings(model, out)
    return out


def _join_rings(model: ir.Model, out: Frames) -> None:
    """A surface node of one frame among the blends of its `for` loop joins them: the
    ring point of a finger's base joint that lies on the joint's axis is in both frames
    that meet there, so the analysis finds it in the turned one alone, and it would be
    the one node of its ring computed apart from the loop. As a blend over the ring's
    frames, with weight 0 and local coordinates 0 in the frames it is not in, it is the
    same point with the same derivatives (its frame's chain is the ring's: the other
    frames are its ancestors), and a row of the ring's tables.

    Only output nodes join, only blends of the same source line, and only when every
    frame of the blend is the node's frame or one of its ancestors."""
    frames = out.frames
    rings: dict = {}            # (file, line, frames) -> blends of output nodes
    for n, (parts, _) in out.blended.items():
        node = model.nodes[n]
        if node.normal and out.blend_of(n) is not None:
            rings.setdefault((node.file, node.line, tuple(f for f, _, _ in parts)),
                             []).append(n)

    def chain(fid: int) -> set:
        got = set()
        while fid >= 0:
            got.add(fid)
            fid = frames[fid].parent
        return got

    for n in sorted(out.placed):
        node = model.nodes[n]
        if n in out.blended or not node.normal or out.of(n) is None:
            continue
        fid, c = out.placed[n]
        above = chain(fid)
        fits = [(len(members), key) for key, members in rings.items()
                if key[:2] == (node.file, node.line) and fid in key[2] and
                all(f in above for f in key[2])]
        if not fits:
            continue
        _, key = max(fits, key=lambda x: (x[0], [-f for f in x[1][2]]))
        zero = (0.0, 0.0, 0.0)
        out.blended[n] = (tuple((f, 1.0, tuple(c)) if f == fid else (f, 0.0, zero)
                                for f in key[2]), zero)


# ---------------------------------------------------------------------------------
# Proving that nine scalars are a rotation for every parameter value
# ---------------------------------------------------------------------------------

def _pmul(a: dict, b: dict) -> dict:
    out: dict = {}
    for ma, ca in a.items():
        for mb, cb in b.items():
            m = tuple(sorted(ma + mb))
            out[m] = out.get(m, 0.0) + ca * cb
    return {m: c for m, c in out.items() if c != 0.0}


def _padd(a: dict, b: dict, k: float = 1.0) -> dict:
    out = dict(a)
    for m, c in b.items():
        out[m] = out.get(m, 0.0) + k * c
    return {m: c for m, c in out.items() if c != 0.0}


def _pzero(a: dict, scale: float) -> bool:
    return all(abs(c) <= 1e-12 * max(scale, 1.0) for c in a.values())


class _Rotations:
    """Scalars as rational functions (numerator, denominator polynomials over the
    scalars that are not arithmetic: parameters, node coordinates, functions)."""

    MAX_TERMS = 4000

    def __init__(self, model: ir.Model):
        self.model = model
        self.memo: dict = {}
        self.proven: dict = {}

    def rational(self, sid: int):
        if sid in self.memo:
            return self.memo[sid]
        sc = self.model.scalars[sid]
        op, a = sc.op, sc.args
        one = {(): 1.0}
        r = None
        if op == "const":
            r = ({(): float(a[0])} if a[0] != 0.0 else {}, one)
        elif op in ("add", "sub", "mul", "div", "neg"):
            xs = [self.rational(x) for x in a]
            if all(x is not None for x in xs):
                if op == "neg":
                    r = ({m: -c for m, c in xs[0][0].items()}, xs[0][1])
                elif op in ("add", "sub"):
                    (na, da), (nb, db) = xs
                    k = 1.0 if op == "add" else -1.0
                    if da == db:
                        r = (_padd(na, nb, k), da)
                    else:
                        r = (_padd(_pmul(na, db), _pmul(nb, da), k), _pmul(da, db))
                elif op == "mul":
                    (na, da), (nb, db) = xs
                    r = (_pmul(na, nb), _pmul(da, db))
                else:
                    (na, da), (nb, db) = xs
                    if nb:
                        r = (_pmul(na, db), _pmul(da, nb))
                if r is not None and (len(r[0]) > self.MAX_TERMS or
                                      len(r[1]) > self.MAX_TERMS):
                    r = None
        else:
            r = ({(sid,): 1.0}, one)      # an atom
        self.memo[sid] = r
        return r

    def is_rotation(self, m) -> bool:
        """Whether the row-major 3x3 matrix of scalars `m` is orthonormal with
        determinant 1 as an identity in its atoms (where its denominators are not 0)."""
        m = tuple(m)
        if m in self.proven:
            return self.proven[m]
        ok = self._prove(m)
        self.proven[m] = ok
        return ok

    def _prove(self, m) -> bool:
        if tuple(m) == IDENTITY:
            return True
        rs = [self.rational(s) for s in m]
        if any(r is None for r in rs):
            return False

        def prod(items):
            num, den = {(): 1.0}, {(): 1.0}
            for n, d in items:
                num, den = _pmul(num, n), _pmul(den, d)
            return num, den

        def equals(terms, value: float) -> bool:
            """sum of (sign, (num, den)) == value, as polynomials."""
            acc_n, acc_d = {}, {(): 1.0}
            for k, (n, d) in terms:
                if d == acc_d:
                    acc_n = _padd(acc_n, n, k)
                else:
                    acc_n = _padd(_pmul(acc_n, d), _pmul(n, acc_d), k)
                    acc_d = _pmul(acc_d, d)
                if len(acc_n) > self.MAX_TERMS:
                    return False
            diff = _padd(acc_n, acc_d, -value)
            scale = max([abs(c) for c in acc_n.values()] + [abs(c) for c in acc_d.values()]
                        + [1.0])
            return _pzero(diff, scale)

        for i in range(3):
            for j in range(i, 3):
                terms = [(1.0, prod([rs[3 * k + i], rs[3 * k + j]])) for k in range(3)]
                if not equals(terms, 1.0 if i == j else 0.0):
                    return False
        det = []
        for (a, b, c), sign in (((0, 4, 8), 1.0), ((1, 5, 6), 1.0), ((2, 3, 7), 1.0),
                                ((2, 4, 6), -1.0), ((0, 5, 7), -1.0), ((1, 3, 8), -1.0)):
            det.append((sign, prod([rs[a], rs[b], rs[c]])))
        return equals(det, 1.0)
