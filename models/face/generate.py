#!/usr/bin/env python3
"""Deterministic generator of the face mask of models/face/face.dag.

    python3 models/face/generate.py [--out DIR] [--resolution fine|coarse]

writes, into DIR (default: the directory of this script):

    face.obj            the mask: `v x y z` lines, then `f a b c` lines (1-based,
                        counter-clockwise seen from +z, so normals face the viewer)
    face_regions.csv    index,<weight map>,...   one row per vertex (0-based)
    face_landmarks.csv  name,index               named vertices
    face_lod.csv        index,coarse             1 for the nodes of the coarse level of detail

Frame and units: right-handed, x towards the SUBJECT'S LEFT, y up, z out of the face
(towards the viewer); millimetres; y = 0 is the eye line, x = 0 the midline.

How the mask is built (the paper's mask had 1101 nodes and 2000 faces; "fine" is
close to that, "coarse" has a few hundred nodes):

1. The face is a height field z = height(|x|, y): a curved base (an egg-shaped head
   section, flatter across the forehead, narrower at the jaw) plus smooth bumps and
   grooves (brow ridges, eye sockets with the eyeballs under the lids, nose with
   dorsum, tip, alae and nostrils, cheekbones, philtrum, lips, chin, ...). Because z is
   a function of (x, y), a triangulation of the (x, y) plane whose triangles are all
   counter-clockwise is a consistently oriented manifold whose normals face +z.
2. Boundary rings are laid out explicitly: the face outline, the two eye openings
   (almond shaped, between the upper and the lower lid) and the mouth opening (a thin
   lens between the lips, whose two corners are the mouth corners), with two more rings
   around it that shape the lips (where they are fullest, and the vermilion border).
3. A square lattice, split into triangles as a "4-8" mesh with a column on the midline
   and warped to be denser over the eyes, nose and mouth, fills the inside, keeping a
   margin away from the rings; each gap between a ring and the lattice is closed by
   stitching the two loops (greedy shortest diagonal, counter-clockwise only).
4. Everything is mirror-symmetric across x = 0: the lattice is symmetric, the
   height field is a function of |x|, the rings are built on one side and mirrored,
   and the stitching is done on one side and mirrored. Every vertex with x != 0 has an
   exact mirror partner and the triangles are mirror images too.
5. Vertex coordinates are rounded to 6 decimals before anything else is computed from
   them, and all output uses fixed formats, so the files are byte-identical on every
   machine (only the Python standard library is used).

The weight maps are smooth functions of the rounded vertex positions; see
`weight_maps` and the comments of face.dag for what each one drives.
"""

import argparse
import math
import os
import sys

# Per resolution: lattice spacing (mm) and how much denser the lattice is at the centre
# of the face than on average (1 = uniform).
RESOLUTIONS = {"fine": (4.65, 0.75), "coarse": (8.0, 1.0)}

# ---------------------------------------------------------------------------------
# Anatomical layout (mm). y = 0: eye line; x = 0: midline; x > 0: subject's left.
# ---------------------------------------------------------------------------------
Y_TOP = 76.0            # forehead edge of the mask (near the hairline)
Y_BOTTOM = -114.0       # menton: lowest point of the chin
Y_WIDEST = -12.0        # level of the cheekbones, where the mask is widest
HALF_WIDTH = 70.0       # half the face width at the cheekbones (face 140 mm wide)
P_UPPER = 2.6           # superellipse exponents of the outline (forehead / jaw)
P_LOWER = 2.3

EYE_INNER = (15.5, -0.4)   # left eye (x > 0); the right eye is its mirror image
EYE_OUTER = (45.0, 1.6)    # outer corners 90 mm apart
EYE_UPPER = 5.6            # upper lid height above the corner chord
EYE_LOWER = 3.9            # lower lid depth below it

Y_NASION = 9.0
Y_NOSE_TIP = -33.0
Y_SUBNASALE = -46.0
Y_MOUTH = -64.0            # mouth line (stomion)
MOUTH_HALF = 25.0          # mouth corners at x = +-25
MOUTH_GAP = 1.0            # half the opening between the lips at the midline


def smoothstep(e0, e1, v):
    """0 below e0, 1 above e1, C1-smooth in between (e0 > e1 reverses it)."""
    t = (v - e0) / (e1 - e0)
    if t <= 0.0:
        return 0.0
    if t >= 1.0:
        return 1.0
    return t * t * (3.0 - 2.0 * t)


def bump(x, y, cx, cy, sx, sy):
    return math.exp(-((x - cx) / sx) ** 2 - ((y - cy) / sy) ** 2)


def interp(points, v):
    """Catmull-Rom interpolation through (key, value) points sorted by key."""
    if v <= points[0][0]:
        return points[0][1]
    if v >= points[-1][0]:
        return points[-1][1]
    for k in range(len(points) - 1):
        if points[k][0] <= v <= points[k + 1][0]:
            break
    x0, y0 = points[max(k - 1, 0)]
    x1, y1 = points[k]
    x2, y2 = points[k + 1]
    x3, y3 = points[min(k + 2, len(points) - 1)]
    t = (v - x1) / (x2 - x1)
    m1 = (y2 - y0) / (x2 - x0) * (x2 - x1)
    m2 = (y3 - y1) / (x3 - x1) * (x2 - x1)
    t2, t3 = t * t, t * t * t
    return ((2 * t3 - 3 * t2 + 1) * y1 + (t3 - 2 * t2 + t) * m1
            + (-2 * t3 + 3 * t2) * y2 + (t3 - t2) * m2)


def outline_half_width(y):
    """Half width of the face outline at height y (0 at the top and at the chin)."""
    if y >= Y_WIDEST:
        u = min((y - Y_WIDEST) / (Y_TOP - Y_WIDEST), 1.0)
        return HALF_WIDTH * max(1.0 - u ** P_UPPER, 0.0) ** (1.0 / P_UPPER)
    u = min((Y_WIDEST - y) / (Y_WIDEST - Y_BOTTOM), 1.0)
    return HALF_WIDTH * max(1.0 - u ** P_LOWER, 0.0) ** (1.0 / P_LOWER)


# Midline profile of the base surface (without nose, lips and chin bumps): (y, z).
PROFILE = [(-130, -40.0), (-114, -19.0), (-104, -9.0), (-90, -6.0), (-76, -3.5),
           (-62, -1.0), (-48, -1.5), (-30, -4.0), (-12, -6.0), (0, -6.0),
           (10, -3.0), (22, -1.0), (36, -2.0), (52, -7.0), (66, -14.0),
           (80, -23.0), (95, -34.0)]
# How far behind the midline the base surface is at the outline, per height: (y, depth).
EDGE_DEPTH = [(-130, 40.0), (-110, 42.0), (-85, 52.0), (-50, 46.0), (-12, 40.0),
              (20, 36.0), (50, 32.0), (80, 28.0), (95, 26.0)]

# Nose: (y, height above the base, half-width scale) along the dorsum.
NOSE = [(16, 0.0, 5.0), (9, 4.0, 5.5), (0, 7.5, 5.8), (-10, 12.0, 6.2),
        (-20, 17.0, 6.8), (-28, 21.5, 7.8), (-33, 23.5, 8.6), (-37, 20.0, 9.5),
        (-41, 12.0, 10.5), (-44, 5.0, 10.5), (-47, 1.0, 10.0), (-52, 0.0, 10.0)]


def brow_line_y(ax):
    """Height of the brow ridge and the eyebrow on it: an arch peaking above the eye."""
    return 18.0 + 5.0 * math.exp(-((ax - 32.0) / 15.0) ** 2)


def height(ax, y):
    """z of the mask at (x, y), a function of ax = |x| (exact mirror symmetry)."""
    # Base: an egg-shaped section across x, deeper towards the outline.
    w = max(outline_half_width(y), 30.0)
    a = 1.3 * w
    edge = 1.0 - math.sqrt(1.0 - (w / a) ** 2)
    r = min(ax / a, 0.999)
    z = interp(PROFILE, y) - interp(EDGE_DEPTH, y) * (1.0 - math.sqrt(1.0 - r * r)) / edge

    # Forehead: slight frontal bosses, temples hollow.
    z += 2.0 * bump(ax, y, 28.0, 52.0, 18.0, 16.0)
    z -= 4.0 * bump(ax, y, 62.0, 26.0, 9.0, 16.0)

    # Brow ridges (supraorbital arch), joined over the glabella.
    brow_y = brow_line_y(ax)
    z += 5.0 * math.exp(-((y - brow_y) / 6.5) ** 2) * smoothstep(62.0, 44.0, ax) \
        * (0.55 + 0.45 * smoothstep(4.0, 18.0, ax))
    # Nasion: the bridge of the nose sits in a saddle between the eyes.
    z -= 2.0 * bump(ax, y, 0.0, Y_NASION, 8.0, 5.0)

    # Eye sockets: a hollow under the brow, with the eyeball bulging under the lids.
    ex = 0.5 * (EYE_INNER[0] + EYE_OUTER[0])
    ey = 0.5 * (EYE_INNER[1] + EYE_OUTER[1])
    z -= 12.0 * bump(ax, y, ex, ey + 1.0, 17.0, 11.0)
    z += 7.0 * bump(ax, y, ex, ey, 11.0, 7.5)
    # Upper lid crease and the lower lid / tear trough.
    z -= 1.5 * bump(ax, y, ex, ey + 8.0, 12.0, 2.0)
    z -= 1.2 * bump(ax, y, ex - 2.0, ey - 8.0, 11.0, 2.5)

    # Cheekbones and cheeks.
    z += 7.0 * bump(ax, y, 46.0, -18.0, 16.0, 13.0)
    z += 3.0 * bump(ax, y, 35.0, -45.0, 14.0, 16.0)

    # Nose: dorsum ridge growing from the nasion to the tip, then the underside.
    if NOSE[-1][0] <= y <= NOSE[0][0]:
        hn = interp([(p[0], p[1]) for p in reversed(NOSE)], y)
        sn = interp([(p[0], p[2]) for p in reversed(NOSE)], y)
        z += hn * math.exp(-(ax / sn) ** 2.4)
    # Tip lobule, alae (nose wings) with their crease, nostrils under the tip.
    z += 3.0 * bump(ax, y, 0.0, Y_NOSE_TIP - 1.0, 6.0, 5.0)
    z += 8.5 * bump(ax, y, 15.5, -39.5, 5.5, 5.0)
    z -= 2.5 * bump(ax, y, 21.5, -39.0, 2.5, 6.0)
    z -= 7.0 * bump(ax, y, 7.0, -42.0, 3.6, 2.6)

    # Upper lip: philtrum groove, the vermilion with its cupid's bow.
    z -= 1.2 * bump(ax, y, 0.0, -53.0, 3.0, 5.0)
    z += 1.0 * bump(ax, y, 5.0, -53.0, 2.5, 5.0)
    z += 5.0 * bump(ax, y, 0.0, -60.0, 16.0, 4.0)
    # Lower lip, fuller.
    z += 5.5 * bump(ax, y, 0.0, -69.0, 14.0, 4.5)
    # The lips roll into the mouth line; the corners sit in a small hollow.
    z -= 3.0 * math.exp(-((y - Y_MOUTH) / 2.5) ** 2) * smoothstep(MOUTH_HALF + 4.0,
                                                                   MOUTH_HALF - 6.0, ax)
    z -= 2.0 * bump(ax, y, MOUTH_HALF + 2.0, Y_MOUTH, 4.0, 4.0)
    # Nasolabial fold: a shallow groove from the ala towards the mouth corner.
    t = min(max((y + 42.0) / -24.0, 0.0), 1.0)
    fold_x = 22.0 + 12.0 * t
    z -= 1.5 * math.exp(-((ax - fold_x) / 3.0) ** 2) * smoothstep(-38.0, -44.0, y) \
        * smoothstep(-72.0, -62.0, y)

    # Mentolabial sulcus and the chin.
    z -= 3.5 * bump(ax, y, 0.0, -80.0, 16.0, 3.5)
    z += 7.0 * bump(ax, y, 0.0, -98.0, 15.0, 9.0)
    return z


# ---------------------------------------------------------------------------------
# 2-D geometry helpers
# ---------------------------------------------------------------------------------
def signed_area(poly):
    s = 0.0
    for k in range(len(poly)):
        x0, y0 = poly[k]
        x1, y1 = poly[(k + 1) % len(poly)]
        s += x0 * y1 - x1 * y0
    return 0.5 * s


def inside(poly, px, py):
    c = False
    n = len(poly)
    for k in range(n):
        x0, y0 = poly[k]
        x1, y1 = poly[(k + 1) % n]
        if (y0 > py) != (y1 > py):
            xc = x0 + (py - y0) * (x1 - x0) / (y1 - y0)
            if px < xc:
                c = not c
    return c


def distance(poly, px, py):
    best = float("inf")
    n = len(poly)
    for k in range(n):
        x0, y0 = poly[k]
        x1, y1 = poly[(k + 1) % n]
        dx, dy = x1 - x0, y1 - y0
        ll = dx * dx + dy * dy
        t = 0.0 if ll == 0.0 else max(0.0, min(1.0, ((px - x0) * dx + (py - y0) * dy) / ll))
        qx, qy = x0 + t * dx - px, y0 + t * dy - py
        best = min(best, qx * qx + qy * qy)
    return math.sqrt(best)


def orient(a, b, c):
    return (b[0] - a[0]) * (c[1] - a[1]) - (b[1] - a[1]) * (c[0] - a[0])


def resample(curve, n):
    """n+1 points at equal arc length along a polyline (both ends included)."""
    acc = [0.0]
    for k in range(1, len(curve)):
        acc.append(acc[-1] + math.dist(curve[k - 1], curve[k]))
    out = []
    j = 0
    for i in range(n + 1):
        s = acc[-1] * i / n
        while j < len(curve) - 2 and acc[j + 1] < s:
            j += 1
        seg = acc[j + 1] - acc[j]
        t = 0.0 if seg == 0.0 else (s - acc[j]) / seg
        out.append((curve[j][0] + t * (curve[j + 1][0] - curve[j][0]),
                    curve[j][1] + t * (curve[j + 1][1] - curve[j][1])))
    out[0], out[-1] = curve[0], curve[-1]
    return out


def warp_x(u, c):
    """Lattice warp across: spacing c at the midline, 3 - 2c at |x| = 70 mm (odd)."""
    return u * (c + (1.0 - c) * (u / HALF_WIDTH) ** 2)


WARP_Y_CENTRE = -44.0      # densest rows between the nose tip and the mouth


def _warp_y(u, c):
    return WARP_Y_CENTRE + u * (c + (1.0 - c) * (u / 90.0) ** 2)


def warp_y(v, c):
    """Lattice warp along y (monotone), densest at WARP_Y_CENTRE, with row v = 0 on the
    nose tip."""
    lo, hi = 0.0, 2.0 * (Y_NOSE_TIP - WARP_Y_CENTRE)    # _warp_y(lo) < tip <= _warp_y(hi)
    for _ in range(200):
        mid = 0.5 * (lo + hi)
        if _warp_y(mid, c) < Y_NOSE_TIP:
            lo = mid
        else:
            hi = mid
    return _warp_y(v + hi, c)


def r6(v):
    """Round to the output precision (and never write -0.000000)."""
    v = float("%.6f" % v)
    return 0.0 if v == 0.0 else v


# ---------------------------------------------------------------------------------
# Rings: outline, eyes, mouth (x >= 0 halves, mirrored later)
# ---------------------------------------------------------------------------------
def outline_half_curve(h):
    """Outline from the top midline point down the subject's left side to the chin."""
    dense = []
    m = 2000
    for k in range(m + 1):
        th = math.pi * k / m
        s, c = math.sin(th), math.cos(th)
        if th <= math.pi / 2:
            x = HALF_WIDTH * s ** (2.0 / P_UPPER)
            y = Y_WIDEST + (Y_TOP - Y_WIDEST) * abs(c) ** (2.0 / P_UPPER)
        else:
            x = HALF_WIDTH * s ** (2.0 / P_LOWER)
            y = Y_WIDEST - (Y_WIDEST - Y_BOTTOM) * abs(c) ** (2.0 / P_LOWER)
        dense.append((x, y))
    dense[0] = (0.0, Y_TOP)
    dense[-1] = (0.0, Y_BOTTOM)
    length = sum(math.dist(dense[k - 1], dense[k]) for k in range(1, len(dense)))
    return resample(dense, max(4, round(length / (1.3 * h))))


def eye_ring(h):
    """Left eye opening, counter-clockwise from the outer corner; returns points and
    the indices of the outer and inner corners in it."""
    (x0, y0), (x1, y1) = EYE_INNER, EYE_OUTER
    length = math.hypot(x1 - x0, y1 - y0)
    nx, ny = -(y1 - y0) / length, (x1 - x0) / length     # chord normal, upwards
    n = max(3, round(1.15 * length / (0.8 * h)))

    def lid(s, up):
        if up:
            off = EYE_UPPER * math.sin(math.pi * s ** 0.8)
        else:
            off = -EYE_LOWER * math.sin(math.pi * s ** 1.15)
        return (x0 + s * (x1 - x0) + off * nx, y0 + s * (y1 - y0) + off * ny)

    pts = [EYE_OUTER]
    pts += [lid(1.0 - k / n, True) for k in range(1, n)]     # upper lid, outer -> inner
    pts.append(EYE_INNER)
    pts += [lid(k / n, False) for k in range(1, n)]          # lower lid, inner -> outer
    return pts, 0, n


def mouth_gap(ax):
    u = min(ax / MOUTH_HALF, 1.0)
    return MOUTH_GAP * math.sqrt(max(1.0 - u * u, 0.0)) * (1.0 - 0.3 * u * u)


def mouth_line_y(ax):
    return Y_MOUTH + 0.8 * (ax / MOUTH_HALF) ** 2


# The lips as three nested rings around the mouth opening: the lips' inner edges (the
# opening, whose corners are the mouth corners), the line where the lips are fullest,
# and the vermilion border. Per ring: the x of its lateral end, the upper and the lower
# height above / below the mouth line at the midline.
LIP_RINGS = [(MOUTH_HALF, None, None), (MOUTH_HALF + 1.5, 3.8, 4.5),
             (MOUTH_HALF + 3.0, 7.5, 9.0)]


def lip_ring_half(h, r):
    """Ring r of LIP_RINGS for x >= 0: (upper, lower) edges from the midline to the
    lateral end, which both share."""
    x_end, up, down = LIP_RINGS[r]
    n = max(2, round(MOUTH_HALF / (0.75 * h)))
    upper, lower = [], []
    for k in range(n + 1):
        # Denser towards the corner, where the lips are thin.
        x = x_end * math.sin(0.5 * math.pi * k / n)
        if up is None:
            gu = gl = mouth_gap(x)
        else:
            f = max(1.0 - (x / x_end) ** 2, 0.0) ** 0.6
            gu = up * f
            gl = down * f
            if r == len(LIP_RINGS) - 1:
                gu -= 1.0 * math.exp(-(x / 3.5) ** 2)        # cupid's bow
        upper.append((x, mouth_line_y(x) + gu))
        lower.append((x, mouth_line_y(x) - gl))
    return upper, lower


# ---------------------------------------------------------------------------------
# The mesh
# ---------------------------------------------------------------------------------
class Mesh:
    def __init__(self):
        self.xy = []          # (x, y) of each vertex
        self.key = {}         # (x, y) -> index

    def add(self, x, y):
        x, y = r6(x), r6(y)
        k = (x, y)
        if k not in self.key:
            self.key[k] = len(self.xy)
            self.xy.append(k)
        return self.key[k]

    def mirror(self, i):
        x, y = self.xy[i]
        return self.key[(r6(-x), y)]


def symmetric_ring(mesh, half_top_to_bottom):
    """Closed counter-clockwise ring from a curve on x >= 0 running from a midline point
    at the top to a midline point at the bottom; returns vertex indices starting at the
    top, going down the x < 0 side first."""
    left = [mesh.add(x, y) for (x, y) in half_top_to_bottom]
    right = [mesh.add(-x, y) for (x, y) in half_top_to_bottom]
    return right[:-1] + list(reversed(left))[:-1]


def stitch(mesh, outer, inner, tris):
    """Triangulate the band between two counter-clockwise chains that start and end
    opposite each other (outer[0]~inner[0], outer[-1]~inner[-1]): greedy shortest
    diagonal, only counter-clockwise triangles."""
    P = mesh.xy
    k = j = 0
    while k < len(outer) - 1 or j < len(inner) - 1:
        can_o = k < len(outer) - 1 and orient(P[outer[k]], P[outer[k + 1]], P[inner[j]]) > 1e-6
        can_i = j < len(inner) - 1 and orient(P[inner[j + 1]], P[inner[j]], P[outer[k]]) > 1e-6
        if can_o and can_i:
            do = math.dist(P[outer[k + 1]], P[inner[j]])
            di = math.dist(P[inner[j + 1]], P[outer[k]])
            can_o = do <= di
        if can_o:
            tris.append((outer[k], outer[k + 1], inner[j]))
            k += 1
        elif can_i:
            tris.append((inner[j + 1], inner[j], outer[k]))
            j += 1
        else:
            raise RuntimeError("stitching failed near %s / %s" % (P[outer[k]], P[inner[j]]))


def split_at_midline(mesh, loop):
    """For a counter-clockwise loop around x = 0, the chain on the x <= 0 side from the
    top midline crossing to the bottom one, as (chain, top_edge, bottom_edge); an edge
    is given when the loop crosses x = 0 between two vertices instead of at one."""
    P = mesh.xy
    n = len(loop)
    tops, bots = [], []
    for k in range(n):
        a, b = loop[k], loop[(k + 1) % n]
        xa, xb = P[a][0], P[b][0]
        if xa == 0.0:
            (tops if xb < 0.0 else bots).append((k, None))
        elif xa > 0.0 > xb:
            tops.append((k + 1, (a, b)))
        elif xa < 0.0 < xb:
            bots.append((k, (a, b)))
    if len(tops) != 1 or len(bots) != 1:
        raise RuntimeError("loop crosses the midline %d/%d times" % (len(tops), len(bots)))
    (start, et), (end, eb) = tops[0], bots[0]
    chain = []
    k = start
    while True:
        chain.append(loop[k % n])
        if k % n == end % n:
            break
        k += 1
    return chain, et, eb


def stitch_symmetric(mesh, outer_loop, inner_loop, tris):
    """Stitch two counter-clockwise loops around the midline on the x <= 0 side and
    mirror the triangles to the x >= 0 side."""
    o_chain, o_top, o_bot = split_at_midline(mesh, outer_loop)
    i_chain, i_top, i_bot = split_at_midline(mesh, inner_loop)
    if (o_top and i_top) or (o_bot and i_bot):
        raise RuntimeError("both loops cross the midline between vertices")
    half = []
    stitch(mesh, o_chain, i_chain, half)
    self_sym = []
    if o_top:
        self_sym.append((o_top[0], o_top[1], i_chain[0]))
    if i_top:
        self_sym.append((i_top[1], i_top[0], o_chain[0]))
    if o_bot:
        self_sym.append((o_bot[0], o_bot[1], i_chain[-1]))
    if i_bot:
        self_sym.append((i_bot[1], i_bot[0], o_chain[-1]))
    for (a, b, c) in half:
        tris.append((a, b, c))
        m = (mesh.mirror(a), mesh.mirror(c), mesh.mirror(b))
        if sorted(m) != sorted((a, b, c)):
            tris.append(m)
    tris.extend(self_sym)


def boundary_loops(tris):
    nxt = {}
    edges = {}
    for (a, b, c) in tris:
        for (u, v) in ((a, b), (b, c), (c, a)):
            edges[(u, v)] = edges.get((u, v), 0) + 1
    for (u, v) in edges:
        if (v, u) not in edges:
            if u in nxt:
                raise RuntimeError("non-manifold lattice boundary at vertex %d" % u)
            nxt[u] = v
    loops, seen = [], set()
    for s in sorted(nxt):
        if s in seen:
            continue
        loop, u = [], s
        while u not in seen:
            seen.add(u)
            loop.append(u)
            u = nxt[u]
        loops.append(loop)
    return loops


def build(h, c):
    """The mask for lattice spacing h and warp c (see RESOLUTIONS)."""
    mesh = Mesh()

    # Rings.
    outline = symmetric_ring(mesh, outline_half_curve(h))
    chin = outline[len(outline) // 2]
    assert mesh.xy[chin] == (0.0, r6(Y_BOTTOM))

    eye_pts, outer_k, inner_k = eye_ring(h)
    left_eye = [mesh.add(x, y) for (x, y) in eye_pts]
    right_eye = [mesh.add(-x, y) for (x, y) in reversed(eye_pts)]   # ccw again

    lips = []
    for r in range(len(LIP_RINGS)):
        upper, lower = lip_ring_half(h, r)
        # ccw from the top midline: upper edge towards -x, lower edge to +x, back up.
        lips.append([mesh.add(-x, y) for (x, y) in upper] +
                    [mesh.add(-x, y) for (x, y) in reversed(lower[1:-1])] +
                    [mesh.add(x, y) for (x, y) in lower] +
                    [mesh.add(x, y) for (x, y) in reversed(upper[1:-1])])
    mouth = lips[0]

    out_poly = [mesh.xy[i] for i in outline]
    eye_poly = [mesh.xy[i] for i in left_eye]
    mouth_poly = [mesh.xy[i] for i in lips[-1]]

    # Square lattice split into triangles as a "4-8" mesh (diagonals alternating from
    # cell to cell, mirrored across the midline), rows through the nose tip, a column on
    # the midline (so the nose ridge, philtrum and chin are crisp). The lattice is warped
    # (odd in x, monotone) so it is denser over the eyes, nose and mouth than outside.
    kmin = math.floor(-90.0 / h) - 1
    kmax = math.ceil(110.0 / h) + 1
    jmax = math.ceil(HALF_WIDTH / h) + 2
    margin = 0.55 * h
    lattice = {}
    for k in range(kmin, kmax + 1):
        y = warp_y(k * h, c)
        for j in range(-jmax, jmax + 1):
            x = warp_x(j * h, c)
            ax = abs(x)
            if not inside(out_poly, ax, y) or \
                    distance(out_poly, ax, y) < 0.87 * (3.0 - 2.0 * c) * margin:
                continue
            if inside(eye_poly, ax, y) or distance(eye_poly, ax, y) < margin:
                continue
            if inside(mouth_poly, ax, y) or distance(mouth_poly, ax, y) < 0.8 * margin:
                continue
            lattice[(k, j)] = (x, y)

    def lattice_tris(keep):
        out = []
        cells = sorted({(k - dk, j - dj) for (k, j) in keep for dk in (0, 1) for dj in (0, 1)})
        for (k, j) in cells:
            p0, p1, p2, p3 = (k, j), (k, j + 1), (k + 1, j + 1), (k + 1, j)   # ccw
            # "/" diagonal p0-p2 when k + j is even on the x >= 0 side; mirrored for x < 0.
            slash = (k + j) % 2 == 0 if j >= 0 else (k - j - 1) % 2 != 0
            cand = [(p0, p1, p2), (p0, p2, p3)] if slash else [(p0, p1, p3), (p1, p2, p3)]
            for t in cand:
                if all(p in keep for p in t):
                    out.append(t)
        return out

    # Drop lattice points that would make the lattice boundary pinched or spiky: fewer
    # than two triangles, or triangles that do not form a single fan.
    keep = set(lattice)
    while True:
        tris = lattice_tris(keep)
        fans = {}
        for t in tris:
            for a in range(3):
                fans.setdefault(t[a], []).append((t[(a + 1) % 3], t[(a + 2) % 3]))
        bad = set()
        for p in keep:
            f = fans.get(p, [])
            if len(f) < 2:
                bad.add(p)
                continue
            starts = {u for (u, v) in f}
            ends = {v for (u, v) in f}
            if len(starts - ends) > 1:
                bad.add(p)
        if not bad:
            break
        keep -= bad

    index = {p: mesh.add(*lattice[p]) for p in sorted(keep, key=lambda p: (p[0], p[1]))}
    tris = [(index[a], index[b], index[c]) for (a, b, c) in lattice_tris(keep)]

    # Stitch the rings to the lattice.
    loops = boundary_loops(tris)
    P = mesh.xy

    def loop_area(loop):
        return signed_area([P[i] for i in loop])

    def center_x(loop):
        return sum(P[i][0] for i in loop) / len(loop)

    loops.sort(key=loop_area)
    outer_lat = loops[-1]
    assert loop_area(outer_lat) > 0
    holes = [list(reversed(lp)) for lp in loops[:-1]]        # now counter-clockwise
    if len(holes) != 3:
        raise RuntimeError("expected three holes in the lattice (eyes, mouth), got %d: "
                           "the margins are too wide for this resolution" % len(holes))

    holes.sort(key=center_x)
    right_hole, mouth_hole, left_hole = holes
    new = []
    stitch_symmetric(mesh, outline, outer_lat, new)
    stitch_symmetric(mesh, mouth_hole, lips[-1], new)
    for r in range(len(lips) - 1, 0, -1):
        stitch_symmetric(mesh, lips[r], lips[r - 1], new)
    # Left eye: stitch the whole loop, starting at the points nearest the outer corner.
    eye_new = []
    o = left_hole
    start = min(range(len(o)), key=lambda k: (math.dist(P[o[k]], P[left_eye[0]]), k))
    o = o[start:] + o[:start] + [o[start]]
    stitch(mesh, o, left_eye + [left_eye[0]], eye_new)
    for (a, b, c) in eye_new:
        new.append((a, b, c))
        new.append((mesh.mirror(a), mesh.mirror(c), mesh.mirror(b)))
    tris += new

    named = {
        "chin": chin,
        "left_eye_outer": left_eye[outer_k],
        "left_eye_inner": left_eye[inner_k],
        "mouth_left": mesh.key[(r6(MOUTH_HALF), r6(mouth_line_y(MOUTH_HALF)))],
        "upper_lip": mouth[0],
        "lower_lip": mesh.key[(0.0, r6(mouth_line_y(0.0) - mouth_gap(0.0)))],
    }
    return mesh, tris, named, index, (outline, left_eye, right_eye, mouth)


# ---------------------------------------------------------------------------------
# Weight maps
# ---------------------------------------------------------------------------------
def jaw_line_y(ax):
    """Border between the jaw region and the fixed upper face: the mouth line between
    the corners, then rising across the cheek towards the jaw joint."""
    if ax <= MOUTH_HALF:
        return mouth_line_y(ax)
    return mouth_line_y(MOUTH_HALF) + 0.010 * (ax - MOUTH_HALF) ** 2


def weight_maps(x, y, z, d_out):
    """Weights of one vertex; d_out is its distance to the face outline. Every map is a
    function of |x| except mouth_left/right, which are mirror images of each other."""
    ax = abs(x)
    rim = smoothstep(0.0, 12.0, d_out)       # 0 on the outline

    # brow: the eyebrows (weight 1) and the forehead above, fading out towards the
    # hairline, the temples and the upper eyelids.
    brow_y = brow_line_y(ax)
    below = smoothstep(brow_y - 16.0, brow_y - 1.0, y)
    above = 1.0 - smoothstep(brow_y + 6.0, Y_TOP - 2.0, y)
    side = smoothstep(68.0, 44.0, ax)
    brow = below * above * side * rim

    # mouth corners: both lips, the corner and the cheek next to it.
    def corner(sx):
        dx = sx - MOUTH_HALF
        rx = 22.0 if dx > 0 else 18.0
        dy = y - mouth_line_y(MOUTH_HALF)
        ry = 16.0 if dy > 0 else 14.0
        d = math.sqrt((dx / rx) ** 2 + (dy / ry) ** 2)
        return smoothstep(1.0, 0.15, d) * smoothstep(2.0, 10.0, sx) * rim

    mouth_left = corner(x)
    mouth_right = corner(-x)

    # jaw: everything below the jaw line (chin, lower lip, lower cheeks and the jaw's
    # lower border), 0 on the upper lip; the transition is sharp at the lips (which the
    # mouth opening separates) and widens across the cheek.
    band = 0.6 + 0.3 * max(0.0, ax - MOUTH_HALF)
    jaw = smoothstep(0.0, 1.0, 0.5 + (jaw_line_y(ax) - y) / band)

    # Static shape maps.
    face_width = smoothstep(38.0, 62.0, ax)                    # sides of the face
    face_height = smoothstep(8.0, 45.0, abs(y))                 # away from the eye line
    ex = 0.5 * (EYE_INNER[0] + EYE_OUTER[0])
    ey = 0.5 * (EYE_INNER[1] + EYE_OUTER[1])
    de = math.sqrt(((ax - ex) / 26.0) ** 2 + ((y - ey) / 16.0) ** 2)
    eyes = smoothstep(1.0, 0.62, de) * rim
    # nose: 1 on the tip, alae, columella; fading up the dorsum to the nasion, sideways
    # into the cheeks and down into the upper lip.
    half = 8.0 + 10.0 * smoothstep(Y_NOSE_TIP + 13.0, Y_NOSE_TIP - 5.0, y)   # dorsum -> alae
    nose = smoothstep(Y_NASION + 4.0, Y_NOSE_TIP + 6.0, y) \
        * smoothstep(Y_SUBNASALE - 10.0, Y_SUBNASALE, y) * smoothstep(half + 8.0, half, ax)
    jaw_width = smoothstep(-40.0, -80.0, y) * smoothstep(15.0, 45.0, ax)
    return {
        "brow": brow, "mouth_left": mouth_left, "mouth_right": mouth_right, "jaw": jaw,
        "face_width": face_width, "face_height": face_height, "nose": nose,
        "eyes": eyes, "jaw_width": jaw_width,
    }


COLUMNS = ["brow", "mouth_left", "mouth_right", "jaw",
           "face_width", "face_height", "nose", "eyes", "jaw_width"]


def fmt_w(w):
    s = "%.6f" % w
    return "0" if float(s) == 0.0 else s


def generate(resolution):
    mesh, tris, named, lattice_index, rings = build(*RESOLUTIONS[resolution])
    outline = rings[0]

    # Positions (rounded, so everything below sees what the files say).
    xyz = [(x, y, r6(height(abs(x), y))) for (x, y) in mesh.xy]

    # Output order: top to bottom, then x.
    order = sorted(range(len(xyz)), key=lambda i: (-xyz[i][1], xyz[i][0]))
    new_index = {old: new for new, old in enumerate(order)}
    verts = [xyz[i] for i in order]
    faces = [tuple(new_index[v] for v in t) for t in tris]
    # Deterministic triangle order: by their first vertex, rotated to start at the
    # smallest index (orientation kept).
    faces = [min((t, t[1:] + t[:1], t[2:] + t[:2])) for t in faces]
    faces.sort()

    # Landmarks: the named ring vertices, the nose tip, the brows; right = mirror.
    mirror = {}
    key = {(v[0], v[1]): i for i, v in enumerate(verts)}
    for i, v in enumerate(verts):
        mirror[i] = key[(r6(-v[0]), v[1])]
    lm = {name: new_index[i] for name, i in named.items()}
    lm["nose_tip"] = max((i for i, v in enumerate(verts) if v[0] == 0.0),
                         key=lambda i: (verts[i][2], i))
    brow_target = (30.0, brow_line_y(30.0))
    lm["left_brow"] = min(range(len(verts)),
                          key=lambda i: (math.dist(verts[i][:2], brow_target), i))
    for name in ("eye_outer", "eye_inner", "brow"):
        lm["right_" + name] = mirror[lm["left_" + name]]
    lm["mouth_right"] = mirror[lm["mouth_left"]]
    lm_order = ["nose_tip", "right_eye_outer", "left_eye_outer", "mouth_right",
                "mouth_left", "chin", "right_eye_inner", "left_eye_inner",
                "right_brow", "left_brow", "upper_lip", "lower_lip"]

    # Weight maps.
    out_poly = [mesh.xy[i] for i in outline]
    on_outline = {new_index[i] for i in outline}
    rows = []
    for i, (x, y, z) in enumerate(verts):
        d = 0.0 if i in on_outline else distance(out_poly, abs(x), y)
        w = weight_maps(x, y, z, d)
        rows.append([w[c] for c in COLUMNS])

    # Coarse level of detail: every other lattice row and column, and the landmarks.
    lod = set(lm.values())
    for (k, j), old in lattice_index.items():
        if k % 2 == 0 and j % 2 == 0:
            lod.add(new_index[old])

    files = {}
    lines = ["# Face mask generated by models/face/generate.py --resolution %s" % resolution,
             "# x: subject's left, y: up, z: towards the viewer; millimetres",
             "# %d vertices, %d triangles" % (len(verts), len(faces))]
    lines += ["v %.6f %.6f %.6f" % v for v in verts]
    lines += ["f %d %d %d" % (a + 1, b + 1, c + 1) for (a, b, c) in faces]
    files["face.obj"] = "\n".join(lines) + "\n"
    lines = ["index," + ",".join(COLUMNS)]
    lines += ["%d,%s" % (i, ",".join(fmt_w(w) for w in r)) for i, r in enumerate(rows)]
    files["face_regions.csv"] = "\n".join(lines) + "\n"
    lines = ["name,index"] + ["%s,%d" % (n, lm[n]) for n in lm_order]
    files["face_landmarks.csv"] = "\n".join(lines) + "\n"
    lines = ["index,coarse"] + ["%d,%s" % (i, "1" if i in lod else "") for i in range(len(verts))]
    files["face_lod.csv"] = "\n".join(lines) + "\n"
    return files


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--out", default=os.path.dirname(os.path.abspath(__file__)),
                    help="output directory (default: next to this script)")
    ap.add_argument("--resolution", choices=sorted(RESOLUTIONS), default="fine")
    args = ap.parse_args(argv)
    files = generate(args.resolution)
    os.makedirs(args.out, exist_ok=True)
    for name, text in files.items():
        with open(os.path.join(args.out, name), "w", encoding="ascii", newline="\n") as f:
            f.write(text)
    return 0


if __name__ == "__main__":
    sys.exit(main())
