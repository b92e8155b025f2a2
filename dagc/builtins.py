"""The built-in functions and the frame's methods: one registry, by name.

Each entry binds its own arguments (most by a signature: names, types, defaults, by
position or by name) and computes its value through the expression algebra. A call
`f(...)` that no block scope binds looks its name up here before the model's own `fn`
functions (whose names cannot be those of built-ins). The implementations take the
expression evaluator `ev` (dagc/expressions.py): `ev.eval` for arguments, `ev.alg` for
the algebra.
"""

from __future__ import annotations

import difflib
import math
from dataclasses import dataclass
from typing import Callable

from . import ast
from .algebra import ZERO3, vconst
from .diagnostics import error
from .values import (Affine, FrameV, Mat, Pending, Quat, Sc, is_scalar, is_vec, a_type,
                     type_name)

BUILTIN_SIGNATURES = {
    # name: ((arg, type, default), ...); type "vec", "scalar", "mat", "quat", "pt" (vec or frame)
    "fixed": (("x", "const", None), ("y", "const", None), ("z", "const", None)),
    "rotate": (("p", "pt", None), ("axis", "vec", None), ("angle", "scalar", None),
               ("center", "vec", "origin")),
    "transform": (("p", "pt", None), ("rotation", "mat", None), ("translation", "vec", "zero")),
    "affine": (("p", "pt", None), ("M", "mat", None), ("t", "vec", "zero")),
    "scale": (("p", "pt", None), ("s", "scalar", None), ("center", "vec", "origin")),
    "translate": (("f", "pt", None), ("v", "vec", None)),
    "lerp": (("a", "vec", None), ("b", "vec", None), ("t", "scalar", None)),
    "cross": (("v", "vec", None), ("w", "vec", None)),
    "dot": (("v", "vec", None), ("w", "vec", None)),
    "normalize": (("v", "vec", None),),
    "norm": (("v", "vec", None),),
    "mat3": (("r0", "vec", None), ("r1", "vec", None), ("r2", "vec", None)),
    "transpose": (("M", "mat", None),),
    "quat": (("w", "scalar", None), ("x", "scalar", None), ("y", "scalar", None),
             ("z", "scalar", None)),
    "frame": (("origin", "vec", "zero"), ("x", "vec", None), ("y", "vec", None),
              ("z", "vec", None)),
    "atan2": (("y", "scalar", None), ("x", "scalar", None)),
    "clamp": (("x", "scalar", None), ("lo", "scalar", None), ("hi", "scalar", None)),
}
UNARY_FUNCS = ("sin", "cos", "tan", "asin", "acos", "atan", "exp", "log", "sqrt", "abs")
CONST_FUNCS = ("floor", "ceil", "round")
LOADERS = ("obj", "csv")
# Angle units: a multiplication by a constant factor.
UNIT_FUNCS = {"radians": math.pi / 180.0, "degrees": 180.0 / math.pi}


@dataclass(frozen=True)
class Builtin:
    name: str
    call: Callable          # call(ev, e: ast.Call, ctx) -> value; binds its own arguments


REGISTRY: dict[str, Builtin] = {}


def _register(name: str, call: Callable) -> None:
    assert name not in REGISTRY, name
    REGISTRY[name] = Builtin(name, call)


# Argument binding -------------------------------------------------------------------------

def bind(ev, e: ast.Call, ctx, sig) -> dict:
    """The arguments of a call by a signature ((name, type, default), ...), checked."""
    names = [s[0] for s in sig]
    if len(e.args) > len(sig):
        raise error(e.args[len(sig)].loc, f"{e.func}() takes at most {len(sig)} "
                                          f"arguments ({', '.join(names)})")
    got: dict = {}
    for (name, _, _), a in zip(sig, e.args):
        got[name] = a
    for kw in e.kwargs:
        if kw.name not in names:
            close = difflib.get_close_matches(kw.name, names, n=1)
            hint = f"; did you mean '{close[0]}'?" if close else \
                f" (its arguments: {', '.join(names)})"
            raise error(kw.loc, f"{e.func}() has no argument '{kw.name}'{hint}")
        if kw.name in got:
            raise error(kw.loc, f"{e.func}() got the argument '{kw.name}' twice")
        got[kw.name] = kw.value
    out = {}
    for name, ty, default in sig:
        if name not in got:
            if default is None and not (e.func == "frame" and name in "xyz"):
                raise error(e.loc, f"{e.func}() is missing the argument '{name}'")
            out[name] = None if default is None else vconst(ZERO3)
            continue
        arg = got[name]
        out[name] = check_type(ev, ev.eval(arg, ctx), ty, e.func, name, arg.loc)
    return out


def check_type(ev, v, ty, func, name, loc):
    if ty == "vec" or ty == "pt":
        ok = is_vec(v) or (ty == "pt" and isinstance(v, FrameV))
    elif ty == "scalar" or ty == "const":
        ok = is_scalar(v)
    else:
        ok = isinstance(v, Mat if ty == "mat" else Quat)
    if not ok:
        want = {"vec": "vec3", "scalar": "scalar", "mat": "mat3", "quat": "quat",
                "pt": "vec3 or frame", "const": "compile-time number"}[ty]
        raise error(loc, f"{func}(): '{name}' must be a {want}, but this is "
                         f"{a_type(v)}")
    if ty == "const" and isinstance(v, Sc):
        raise error(loc, f"{func}(): '{name}' must be a compile-time number, but it "
                         f"depends on {ev.alg.describe_dependence(v)}")
    return v


# Scalar functions -------------------------------------------------------------------------

def _one_scalar(ev, e, ctx):
    f = e.func
    if e.kwargs or len(e.args) != 1:
        raise error(e.loc, f"{f}() takes one argument")
    v = ev.eval(e.args[0], ctx)
    if not is_scalar(v):
        raise error(e.args[0].loc, f"{f}() needs a scalar, not {a_type(v)}")
    return v


def _unit(ev, e, ctx):
    v = _one_scalar(ev, e, ctx)
    return ev.alg.sop("mul", v, UNIT_FUNCS[e.func], e.loc)


def _unary(ev, e, ctx):
    v = _one_scalar(ev, e, ctx)
    return ev.alg.sfunc(e.func, v, e.loc)


def _compile_time(ev, e, ctx):
    v = _one_scalar(ev, e, ctx)
    if isinstance(v, Sc):
        raise error(e.args[0].loc, f"{e.func}() works on compile-time values, but this "
                                   f"depends on {ev.alg.describe_dependence(v)}")
    return ev.alg.sfunc(e.func, v, e.loc)


def _variadic(ev, e, ctx):
    f = e.func
    alg = ev.alg
    if e.kwargs or not e.args:
        raise error(e.loc, f"{f}() takes one or more positional arguments")
    vals = [ev.eval(a, ctx) for a in e.args]
    if f == "mean":
        for a, v in zip(e.args, vals):
            if not is_vec(v):
                raise error(a.loc, f"mean() averages vec3s, not {a_type(v)}")
        acc = vals[0]
        for v in vals[1:]:
            acc = alg.vadd(acc, v, ctx, e.loc)
        return alg.vscale(1.0 / len(vals), acc, ctx, e.loc)
    for a, v in zip(e.args, vals):
        if not is_scalar(v):
            raise error(a.loc, f"{f}() takes scalars, not {a_type(v)}")
    acc = vals[0]
    for v in vals[1:]:
        acc = alg.sop(f, acc, v, e.loc)
    return acc


def _loader(ev, e, ctx):
    f = e.func
    raise error(e.loc, f"{f}() loads data: it can only stand in a "
                       f"{'mesh' if f == 'obj' else 'weights'} statement")


# Functions with a signature ---------------------------------------------------------------

def _point_map(ev, p, kind, fields, loc, rigid=False):
    """The mapping of a point, or of each point of a frame (which stays rigid when it was
    and the mapping is `rigid`)."""
    if isinstance(p, FrameV):
        return FrameV(*(ev.alg.point_map(kind, q, fields, loc) for q in p.parts()),
                      rigid=rigid and p.rigid)
    return ev.alg.point_map(kind, p, fields, loc)


def rotate_frame(ev, f: FrameV, axis, angle, center, ctx, loc):
    """A rotated frame. The points on the axis (the centre, and the centre plus the axis
    vector, when they are written in these terms) do not move: they stay the nodes they
    are, with no rotation computed."""
    alg = ev.alg
    fields = {"axis": alg.components(axis, ctx, loc), "angle": angle,
              "center": alg.components(center, ctx, loc)}
    if f.rigid and not isinstance(angle, Sc):
        own = alg.own_axis(f, fields["axis"], fields["center"], ctx, loc)
        if own is not None:
            return alg.turn(f, own, float(angle), ctx, loc)
    parts = []
    for q in f.parts():
        d = alg.components(alg.vadd(q, center, ctx, loc, -1.0), ctx, loc)
        if d == ZERO3 or d == fields["axis"]:
            parts.append(q)
        else:
            parts.append(alg.point_map("rotate", q, fields, loc))
    return FrameV(*parts, rigid=f.rigid)


def _fixed(ev, a, e, ctx):
    return vconst((a["x"], a["y"], a["z"]))


def _rotate(ev, a, e, ctx):
    alg = ev.alg
    if isinstance(a["p"], FrameV):
        return rotate_frame(ev, a["p"], a["axis"], a["angle"], a["center"], ctx, e.loc)
    fields = {"axis": alg.components(a["axis"], ctx, e.loc), "angle": a["angle"],
              "center": alg.components(a["center"], ctx, e.loc)}
    return _point_map(ev, a["p"], "rotate", fields, e.loc)


def _transform(ev, a, e, ctx):
    alg = ev.alg
    fields = {"R": a["rotation"].items, "t": alg.components(a["translation"], ctx, e.loc)}
    return _point_map(ev, a["p"], "transform", fields, e.loc, rigid=a["rotation"].rotation)


def _affine(ev, a, e, ctx):
    alg = ev.alg
    fields = {"M": a["M"].items, "t": alg.components(a["t"], ctx, e.loc)}
    return _point_map(ev, a["p"], "affine", fields, e.loc)


def _scale(ev, a, e, ctx):
    alg = ev.alg
    fields = {"s": a["s"], "center": alg.components(a["center"], ctx, e.loc)}
    return _point_map(ev, a["p"], "scale", fields, e.loc)


def _translate(ev, a, e, ctx):
    alg = ev.alg
    f = a["f"]
    if isinstance(f, FrameV):
        return FrameV(*(alg.vadd(q, a["v"], ctx, e.loc) for q in f.parts()), rigid=f.rigid)
    return alg.vadd(f, a["v"], ctx, e.loc)


def _lerp(ev, a, e, ctx):
    alg = ev.alg
    t = a["t"]
    return alg.vadd(a["a"], alg.vscale(t, alg.vadd(a["b"], a["a"], ctx, e.loc, -1.0),
                                         ctx, e.loc), ctx, e.loc)


def _cross(ev, a, e, ctx):
    alg = ev.alg
    u = alg.components(a["v"], ctx, e.loc)
    w = alg.components(a["w"], ctx, e.loc)
    L = e.loc
    m = lambda x, y: alg.sop("mul", x, y, L)
    items = (alg.sop("sub", m(u[1], w[2]), m(u[2], w[1]), L),
             alg.sop("sub", m(u[2], w[0]), m(u[0], w[2]), L),
             alg.sop("sub", m(u[0], w[1]), m(u[1], w[0]), L))
    return alg.vec_or_general(items)


def _dot(ev, a, e, ctx):
    alg = ev.alg
    return alg.dot_items(alg.components(a["v"], ctx, e.loc),
                          alg.components(a["w"], ctx, e.loc), e.loc)


def _norm(ev, a, e, ctx):
    alg = ev.alg
    u = alg.components(a["v"], ctx, e.loc)
    return alg.sfunc("sqrt", alg.dot_items(u, u, e.loc), e.loc)


def _normalize(ev, a, e, ctx):
    alg = ev.alg
    u = alg.components(a["v"], ctx, e.loc)
    n = alg.sfunc("sqrt", alg.dot_items(u, u, e.loc), e.loc)
    if not isinstance(n, Sc) and n == 0.0:
        raise error(e.loc, "normalize() of a zero vector")
    return alg.vec_or_general(tuple(alg.sop("div", x, n, e.loc) for x in u))


def _mat3(ev, a, e, ctx):
    alg = ev.alg
    rows = [alg.components(a[r], ctx, e.loc) for r in ("r0", "r1", "r2")]
    return Mat(tuple(x for r in rows for x in r))


def _transpose(ev, a, e, ctx):
    m = a["M"].items
    return Mat(tuple(m[3 * j + i] for i in range(3) for j in range(3)),
               rotation=a["M"].rotation)


def _quat(ev, a, e, ctx):
    return Quat((a["w"], a["x"], a["y"], a["z"]))


def _atan2(ev, a, e, ctx):
    alg = ev.alg
    return alg.sop("atan2", a["y"], a["x"], e.loc)


def _clamp(ev, a, e, ctx):
    alg = ev.alg
    return alg.sop("max", alg.sop("min", a["x"], a["hi"], e.loc), a["lo"], e.loc)


def _frame(ev, a, e, ctx):
    alg = ev.alg
    o = a["origin"]
    axes = []
    for name, unit in (("x", (1.0, 0, 0)), ("y", (0, 1.0, 0)), ("z", (0, 0, 1.0))):
        axes.append(a[name] if a[name] is not None else alg.vadd(o, vconst(unit),
                                                                  ctx, e.loc))
    return FrameV(o, *axes, rigid=_orthonormal(alg, o, axes, ctx, e.loc))


def _orthonormal(alg, o, points, ctx, loc) -> bool:
    """Whether the axes (points - o) are known at compile time to be orthonormal and
    right-handed: the default axes, or axis vectors that are such constants."""
    axes = []
    for p in points:
        d = alg.vadd(p, o, ctx, loc, -1.0)
        if not (isinstance(d, Affine) and d.is_const()):
            return False
        axes.append(d.c)
    dot = lambda u, w: sum(x * y for x, y in zip(u, w))
    u, v, w = axes
    uxv = (u[1] * v[2] - u[2] * v[1], u[2] * v[0] - u[0] * v[2], u[0] * v[1] - u[1] * v[0])
    tol = 1e-12
    return (all(abs(dot(a, b) - (1.0 if a is b else 0.0)) <= tol
                for a in axes for b in axes)
            and all(abs(x - y) <= tol for x, y in zip(uxv, w)))


def _rotation(ev, e, ctx):
    alg = ev.alg
    L = e.loc
    m = lambda x, y: alg.sop("mul", x, y, L)
    if len(e.args) == 1 and not e.kwargs:
        q = ev.eval(e.args[0], ctx)
        if not isinstance(q, Quat):
            raise error(e.args[0].loc, f"rotation() takes quat(w, x, y, z) or axis: and "
                                          f"angle:, not {a_type(q)}")
        w, x, y, z = q.items
        n2 = alg.dot_items(q.items, q.items, L)
        if not isinstance(n2, Sc) and n2 == 0.0:
            raise error(e.args[0].loc, "rotation() of a zero quaternion")
        s = alg.sop("div", 2.0, n2, L)
        sub = lambda p, q_: alg.sop("sub", p, q_, L)
        add = lambda p, q_: alg.sop("add", p, q_, L)
        R = (sub(1.0, m(s, add(m(y, y), m(z, z)))), m(s, sub(m(x, y), m(w, z))),
             m(s, add(m(x, z), m(w, y))),
             m(s, add(m(x, y), m(w, z))), sub(1.0, m(s, add(m(x, x), m(z, z)))),
             m(s, sub(m(y, z), m(w, x))),
             m(s, sub(m(x, z), m(w, y))), m(s, add(m(y, z), m(w, x))),
             sub(1.0, m(s, add(m(x, x), m(y, y)))))
        return Mat(R, rotation=True)
    sig = (("axis", "vec", None), ("angle", "scalar", None))
    fake = ast.Call(e.loc, "rotation", e.func_loc, e.args, e.kwargs)
    a = bind(ev, fake, ctx, sig)
    k = alg.components(a["axis"], ctx, L)
    n = alg.sfunc("sqrt", alg.dot_items(k, k, L), L)
    if not isinstance(n, Sc) and n == 0.0:
        raise error(L, "rotation() about a zero axis")
    kx, ky, kz = (alg.sop("div", c, n, L) for c in k)
    c = alg.sfunc("cos", a["angle"], L)
    s = alg.sfunc("sin", a["angle"], L)
    C = alg.sop("sub", 1.0, c, L)
    add = lambda p, q_: alg.sop("add", p, q_, L)
    sub = lambda p, q_: alg.sop("sub", p, q_, L)
    R = (add(c, m(m(kx, kx), C)), sub(m(m(kx, ky), C), m(kz, s)), add(m(m(kx, kz), C), m(ky, s)),
         add(m(m(ky, kx), C), m(kz, s)), add(c, m(m(ky, ky), C)), sub(m(m(ky, kz), C), m(kx, s)),
         sub(m(m(kz, kx), C), m(ky, s)), add(m(m(kz, ky), C), m(kx, s)), add(c, m(m(kz, kz), C)))
    return Mat(R, rotation=True)


# The frame's methods ----------------------------------------------------------------------

def _weights(ev, v, e, ctx):
    if e.kwargs or len(e.args) != 3:
        raise error(e.loc, f"{e.name}() takes three weights u, v, w")
    w = [ev.eval(a, ctx) for a in e.args]
    for a, x in zip(e.args, w):
        if not is_scalar(x):
            raise error(a.loc, f"{e.name}() takes scalar weights, not {a_type(x)}")
    return w


def frame_at(ev, f: FrameV, w, ctx, loc):
    """f.at(u, v, w) = (1 - u - v - w) f.o + u f.x + v f.y + w f.z."""
    alg = ev.alg
    u, vv, ww = w
    w0 = alg.sop("sub", alg.sop("sub", alg.sop("sub", 1.0, u, loc), vv, loc), ww, loc)
    acc = alg.vscale(w0, f.o, ctx, loc)
    for k, p in zip((u, vv, ww), (f.x, f.y, f.z)):
        acc = alg.vadd(acc, alg.vscale(k, p, ctx, loc), ctx, loc)
    return acc


def _at(ev, v, e, ctx):
    return frame_at(ev, v, _weights(ev, v, e, ctx), ctx, e.loc)


def _child(ev, v, e, ctx):
    alg = ev.alg
    point = frame_at(ev, v, _weights(ev, v, e, ctx), ctx, e.loc)
    axes = [alg.vadd(p, v.o, ctx, e.loc, -1.0) for p in (v.x, v.y, v.z)]
    return FrameV(point, *(alg.vadd(point, a, ctx, e.loc) for a in axes), rigid=v.rigid)


def _rotate_own(ev, f: FrameV, e, ctx):
    """f.rotate_x(angle): f turned about its own x axis through its own origin."""
    sig = (("angle", "scalar", None),)
    fake = ast.Call(e.loc, e.name, e.loc, e.args, e.kwargs)
    a = bind(ev, fake, ctx, sig)
    axis = ev.alg.vadd(getattr(f, e.name[-1]), f.o, ctx, e.loc, -1.0)
    return rotate_frame(ev, f, axis, a["angle"], f.o, ctx, e.loc)


def _turn_own(ev, f: FrameV, i: int, angle, ctx, loc):
    axis = ev.alg.vadd((f.x, f.y, f.z)[i], f.o, ctx, loc, -1.0)
    return rotate_frame(ev, f, axis, angle, f.o, ctx, loc)


def _origin(ev, f: FrameV, e, ctx):
    """f.origin(xyz, rpy): a URDF joint's <origin xyz rpy>, the child frame at xyz
    turned by yaw about its z, pitch about the new y and roll about the newest x (URDF's
    fixed-axis roll, pitch, yaw: R = Rz(yaw) Ry(pitch) Rx(roll))."""
    alg = ev.alg
    sig = (("xyz", "vec", None), ("rpy", "vec", None))
    a = bind(ev, ast.Call(e.loc, e.name, e.loc, e.args, e.kwargs), ctx, sig)
    xyz = alg.components(a["xyz"], ctx, e.loc)
    roll, pitch, yaw = alg.components(a["rpy"], ctx, e.loc)
    point = frame_at(ev, f, xyz, ctx, e.loc)
    axes = [alg.vadd(p, f.o, ctx, e.loc, -1.0) for p in (f.x, f.y, f.z)]
    g = FrameV(point, *(alg.vadd(point, d, ctx, e.loc) for d in axes), rigid=f.rigid)
    for i, angle in ((2, yaw), (1, pitch), (0, roll)):
        if isinstance(angle, Sc) or angle != 0.0:
            g = _turn_own(ev, g, i, angle, ctx, e.loc)
    return g


def _revolute(ev, f: FrameV, e, ctx):
    """f.revolute(axis, angle): f turned about the axis through its origin whose
    direction is `axis` in f's own coordinates (a URDF <axis xyz>), by `angle`."""
    alg = ev.alg
    sig = (("axis", "vec", None), ("angle", "scalar", None))
    a = bind(ev, ast.Call(e.loc, e.name, e.loc, e.args, e.kwargs), ctx, sig)
    k = alg.components(a["axis"], ctx, e.loc)
    angle = a["angle"]
    if all(not isinstance(x, Sc) for x in k):
        n = math.sqrt(sum(float(x) * float(x) for x in k))
        if n == 0.0:
            raise error(e.args[0].loc if e.args else e.loc, "revolute() about a zero axis")
        unit = tuple(float(x) / n for x in k)
        for i in range(3):
            if unit[i] == 1.0:
                return _turn_own(ev, f, i, angle, ctx, e.loc)
        if f.rigid and not isinstance(angle, Sc):
            return alg.turn_local(f, unit, float(angle), ctx, e.loc)
    axis = vconst(ZERO3)
    for x, q in zip(k, (f.x, f.y, f.z)):
        axis = alg.vadd(axis, alg.vscale(x, alg.vadd(q, f.o, ctx, e.loc, -1.0), ctx, e.loc),
                        ctx, e.loc)
    return rotate_frame(ev, f, axis, angle, f.o, ctx, e.loc)


# name -> method(ev, frame, e: ast.Method, ctx)
FRAME_METHODS = {"at": _at, "child": _child, "rotate_x": _rotate_own,
                 "rotate_y": _rotate_own, "rotate_z": _rotate_own, "origin": _origin,
                 "revolute": _revolute}


# The registry -----------------------------------------------------------------------------

def _by_signature(impl, sig):
    return lambda ev, e, ctx: impl(ev, bind(ev, e, ctx, sig), e, ctx)


for _name in UNARY_FUNCS:
    _register(_name, _unary)
for _name in CONST_FUNCS:
    _register(_name, _compile_time)
for _name in UNIT_FUNCS:
    _register(_name, _unit)
for _name in ("mean", "min", "max"):
    _register(_name, _variadic)
_register("rotation", _rotation)
_WITH_SIGNATURE = {"fixed": _fixed, "rotate": _rotate, "transform": _transform,
                   "affine": _affine, "scale": _scale, "translate": _translate,
                   "lerp": _lerp, "cross": _cross, "dot": _dot, "normalize": _normalize,
                   "norm": _norm, "mat3": _mat3, "transpose": _transpose, "quat": _quat,
                   "frame": _frame, "atan2": _atan2, "clamp": _clamp}
assert set(_WITH_SIGNATURE) == set(BUILTIN_SIGNATURES)
for _name, _sig in BUILTIN_SIGNATURES.items():
    _register(_name, _by_signature(_WITH_SIGNATURE[_name], _sig))
for _name in LOADERS:
    _register(_name, _loader)

# The functions a misspelt name may be close to (the loaders only stand in their
# statements).
ALL_FUNCS = frozenset(REGISTRY) - frozenset(LOADERS)
