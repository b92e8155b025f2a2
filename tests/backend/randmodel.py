"""Random IR models for the back end's property tests (built directly as ir.Model).

Each model has a regular part — a small "mesh" of fixed nodes, layers of deformation over
random regions (add_vector with per-node weights, rotate about a pivot, scale) and a pose
(transform with a quaternion rotation matrix) — which the back end turns into loops, and
an irregular part: random dependencies of every kind (from their descriptors,
dagc/deps.py) on earlier nodes, scalars of random operations on parameters and node
coordinates (kept inside their domains), normal nodes reading other normal nodes, shared
ghosts, lods and landmarks.
"""

from __future__ import annotations

import random

from dagc import deps, ir


class Builder:
    """A small helper to write IR by hand: hash-consed scalars, nodes, outputs."""

    def __init__(self, name: str):
        self.m = ir.Model(name=name, source=name + ".dag")
        self.index: dict = {}

    def param(self, name: str, kind: str, default: float = 0.0, lo=None, hi=None) -> int:
        self.m.params.append(ir.Param(name, kind, default, lo, hi, ""))
        return self.s("param", len(self.m.params) - 1)

    def s(self, op: str, *args) -> int:
        key = (op, *args)
        if key not in self.index:
            self.m.scalars.append(ir.Scalar(op, tuple(args)))
            self.index[key] = len(self.m.scalars) - 1
        return self.index[key]

    def c(self, v: float) -> int:
        return self.s("const", float(v))

    def node(self, name: str, dep: ir.Dep, normal: bool = False, line: int = 0) -> int:
        self.m.nodes.append(ir.Node(name, normal, dep, line))
        return len(self.m.nodes) - 1

    def comp(self, n: int, a: int) -> int:
        return self.s("comp", n, a)

    def finish(self) -> ir.Model:
        self.m.outputs = [i for i, n in enumerate(self.m.nodes) if n.normal]
        return self.m


def quat_matrix(b: Builder, q: list) -> list:
    """Row-major rotation matrix of a (normalised) quaternion, as IR scalars."""
    w, x, y, z = q
    mul = lambda a, c: b.s("mul", a, c)
    add = lambda a, c: b.s("add", a, c)
    sub = lambda a, c: b.s("sub", a, c)
    n2 = add(add(mul(w, w), mul(x, x)), add(mul(y, y), mul(z, z)))
    s = b.s("div", b.c(2.0), n2)
    one = b.c(1.0)
    return [
        sub(one, mul(s, add(mul(y, y), mul(z, z)))), mul(s, sub(mul(x, y), mul(w, z))),
        mul(s, add(mul(x, z), mul(w, y))),
        mul(s, add(mul(x, y), mul(w, z))), sub(one, mul(s, add(mul(x, x), mul(z, z)))),
        mul(s, sub(mul(y, z), mul(w, x))),
        mul(s, sub(mul(x, z), mul(w, y))), mul(s, add(mul(y, z), mul(w, x))),
        sub(one, mul(s, add(mul(x, x), mul(y, y)))),
    ]


def random_scalar(b: Builder, rng: random.Random, leaves: list, depth: int = 3) -> int:
    """A random expression over `leaves`, every operation inside its domain."""
    if depth == 0 or rng.random() < 0.25:
        return rng.choice(leaves) if rng.random() < 0.8 else b.c(round(rng.uniform(-2, 2), 3))
    a = random_scalar(b, rng, leaves, depth - 1)
    c = random_scalar(b, rng, leaves, depth - 1)
    pos = lambda x: b.s("add", b.s("mul", x, x), b.c(1.0))          # x^2 + 1 > 0
    op = rng.choice(["add", "sub", "mul", "div", "neg", "sin", "cos", "exp", "sqrt", "log",
                     "atan", "atan2", "pow", "min", "max", "abs", "tan", "asin", "mod"])
    if op in ("add", "sub", "mul"):
        return b.s(op, a, c)
    if op == "div":
        return b.s("div", a, pos(c))
    if op in ("neg", "sin", "cos", "atan", "abs"):
        return b.s(op, a)
    if op == "exp":
        return b.s("exp", b.s("sin", a))
    if op in ("sqrt", "log"):
        return b.s(op, pos(a))
    if op == "tan":
        return b.s("tan", b.s("mul", b.c(0.5), b.s("sin", a)))
    if op == "asin":
        return b.s("asin", b.s("mul", b.c(0.5), b.s("cos", a)))
    if op == "atan2":
        return b.s("atan2", a, pos(c))
    if op == "pow":
        return b.s("pow", pos(a), b.c(rng.choice([2.0, 1.5, -0.5, 3.0])))
    if op == "mod":
        return b.s("mod", a, b.c(0.7))
    return b.s(op, a, c)


def random_dep(b: Builder, rng: random.Random, kind: str, pick, sc) -> ir.Dep:
    """A dependency of `kind` with random operands, from its descriptor (dagc/deps.py):
    `pick()` gives a node, `sc()` a scalar. Fields that must be a rotation are one (of a
    quaternion), vectors that must not be zero are not (singular inputs are tested
    apart)."""
    fields = {}
    for f in deps.kind(kind).fields:
        if f.form == deps.NODE:
            v = pick()
        elif f.form == deps.SCALAR:
            v = sc()
        elif f.form == deps.SCALARS and f.rotation:
            v = tuple(quat_matrix(b, [sc(), sc(), b.s("add", b.c(3.0), b.s("cos", sc())),
                                      sc()]))
        elif f.form == deps.SCALARS and f.nonzero:
            v = (sc(), b.s("add", b.c(2.0), b.s("sin", sc())), sc())[:f.size]
        elif f.form == deps.SCALARS:
            v = tuple(sc() if rng.random() < 0.8 else b.c(float(rng.randint(0, 1)))
                      for _ in range(f.size))
        elif f.form == deps.NUMBERS:
            v = tuple(round(rng.uniform(-1, 1), 3) if rng.random() < 0.7 else 0.0
                      for _ in range(f.size))
        elif f.form == deps.TERMS:
            v = tuple((round(rng.uniform(-1, 1), 3), pick()) for _ in range(rng.randint(1, 3)))
        else:
            v = tuple((sc(), (rng.uniform(-1, 1), 0.0, rng.uniform(-1, 1)))
                      for _ in range(rng.randint(1, 2)))
        fields[f.name] = v
    return ir.Dep(kind, **fields)


def random_model(seed: int, mesh: int = 12) -> ir.Model:
    rng = random.Random(seed)
    b = Builder(f"rand{seed}")
    kinds = ["static", "global", "local"]
    params = []
    for i in range(rng.randint(2, 5)):
        params.append(b.param(f"p[{i}]", rng.choice(kinds), round(rng.uniform(-1, 1), 2)))
    quat = [b.param(f"rot[{i}]", "global", d) for i, d in enumerate((1.0, 0.0, 0.0, 0.0))]
    trans = [b.param(f"t[{i}]", "global", 0.0) for i in range(3)]
    P = params + quat + trans
    line = 1

    # Regular part: a mesh, layers over random regions, a pose.
    pivot = b.node("pivot", ir.Dep("fixed", c=(0.1, -0.2, 0.3)), line=line)
    cur = []
    for i in range(mesh):
        cur.append(b.node(f"m[{i}]@base", ir.Dep(
            "fixed", c=tuple(round(rng.uniform(-1, 1), 4) for _ in range(3))), line=2))
    line = 3
    for layer in range(rng.randint(1, 3)):
        s = rng.choice(params)
        kind = rng.choice(["add_vector", "rotate", "scale"])
        region = [i for i in range(mesh) if rng.random() < 0.6]
        for i in region:
            w = b.c(round(rng.uniform(0.1, 1.0), 3))
            if kind == "add_vector":
                dep = ir.Dep("add_vector", terms=((1.0, cur[i]),), c=(0.0, 0.0, 0.0),
                             vectors=((b.s("mul", s, w), (0.0, 0.5, 0.1)),))
            elif kind == "rotate":
                dep = ir.Dep("rotate", p=cur[i], axis=(b.c(1.0), b.c(0.0), b.c(0.0)),
                             angle=b.s("mul", s, w),
                             center=tuple(b.comp(pivot, a) for a in range(3)))
            else:
                dep = ir.Dep("scale", p=cur[i], s=b.s("add", b.c(1.0), b.s("mul", s, w)),
                             center=(b.c(0.0), b.c(0.0), b.c(0.0)))
            cur[i] = b.node(f"m[{i}]@layer{layer}", dep, line=line)
        line += 1
    R = quat_matrix(b, quat)
    for i in range(mesh):
        cur[i] = b.node(f"m[{i}]", ir.Dep("transform", p=cur[i], R=tuple(R), t=tuple(trans)),
                        normal=True, line=line)

    # Irregular part: random dependencies on earlier nodes.
    line += 1
    nodes = list(range(len(b.m.nodes)))
    for j in range(rng.randint(4, 10)):
        leaves = P + [b.comp(rng.choice(nodes), rng.randrange(3)) for _ in range(2)]
        kind = rng.choice(deps.KIND_NAMES)
        dep = random_dep(b, rng, kind, lambda: rng.choice(nodes),
                         lambda: random_scalar(b, rng, leaves))
        n = b.node(f"x{j}", dep, normal=rng.random() < 0.6, line=line + j)
        nodes.append(n)
    m = b.finish()
    n_out = len(m.outputs)
    m.landmarks = [ir.Landmark("first", 0), ir.Landmark("last", n_out - 1)]
    for k in range(rng.randint(0, 2)):
        m.lods.append(ir.Lod(f"lod{k}", sorted(rng.sample(range(n_out), max(1, n_out // 3)))))
    m.triangles = [(0, 1, 2)] if n_out >= 3 else []
    return m
