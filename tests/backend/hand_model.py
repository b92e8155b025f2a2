#!/usr/bin/env python3
"""Writes an articulated model for the back end's tests (tests/backend/test_frames.py):
a right hand for a 22-sensor CyberGlove, a chain of affine frames from a posed wrist,
with a surface of rigid rings on every segment.

    tests/backend/hand_model.py OUTDIR   -> OUTDIR/hand_bench.dag

The parameters are the glove's 22 raw sensor values, a calibration gain and offset per
sensor (each joint angle is `gain[k] * (raw[k] - offset[k])`) and the pose of the wrist
(`rot[4]`, `t[3]`): 73. Every joint frame is its parent frame's child, turned about one
of its own axes through its own origin; every surface node is `frame.at(u, v, w)` of
the frame of its segment (so it moves rigidly with it). The model is written one
statement per frame and per node, without loops; 21 or 22 nodes a segment (593 with
ghosts), enough for the joints' derivatives from the positions to save work, which the
test checks.

It was the benchmark's stand-in hand (`hand_bench`, hence the model's name) until
models/hand existed; the benchmark no longer runs it (tests/bench/README.md).

Deterministic: the same script always writes byte-identical files.
"""
import math
import os
import sys

NAME = "hand_bench"

# Sensor order of the 22-sensor CyberGlove (shared/design/cyberglove.md).
SENSORS = ["thumb_roll", "thumb_mcp", "thumb_ip", "thumb_index_abduction",
           "index_mcp", "index_pip", "index_dip",
           "middle_mcp", "middle_pip", "middle_dip", "middle_index_abduction",
           "ring_mcp", "ring_pip", "ring_dip", "ring_middle_abduction",
           "pinky_mcp", "pinky_pip", "pinky_dip", "pinky_ring_abduction",
           "palm_arch", "wrist_pitch", "wrist_yaw"]
S = {name: k for k, name in enumerate(SENSORS)}

# Coordinates (metres) of the wrist frame: y along the middle finger, z out of the back
# of the hand, x towards the little finger (a right hand seen from above, palm down).
# Frames: (name, parent, offset in the parent's axes, axis index, sense, sensor, constant
# angle). A frame with a sensor is `rotate(parent.child(offset), axis: sense *
# child.axis_<axis>, angle: gain[k] * (raw[k] - offset[k]))`; one with a constant angle
# turns by that angle; one with neither is the child frame itself. Flexion turns about
# -x (the finger curls towards the palm), abduction about z.
FRAMES = [
    ("wrist", None, None, None, 0, None, 0.0),
    ("wrist_yaw", "wrist", (0, 0, 0), 2, 1, "wrist_yaw", 0.0),
    ("wrist_pitch", "wrist_yaw", (0, 0, 0), 0, -1, "wrist_pitch", 0.0),
    ("arch", "wrist_pitch", (0.022, 0.035, 0), 1, 1, "palm_arch", 0.0),
    ("thumb_cmc", "wrist_pitch", (-0.025, 0.012, -0.012), 2, 1, None, 0.65),
    ("thumb_roll", "thumb_cmc", (0, 0, 0), 1, 1, "thumb_roll", 0.0),
    ("thumb_abduction", "thumb_roll", (0, 0, 0), 2, 1, "thumb_index_abduction", 0.0),
    ("thumb_mcp", "thumb_abduction", (0, 0.046, 0), 0, -1, "thumb_mcp", 0.0),
    ("thumb_ip", "thumb_mcp", (0, 0.032, 0), 0, -1, "thumb_ip", 0.0),
    ("index_abduction", "wrist_pitch", (-0.021, 0.088, 0), 2, 1, "middle_index_abduction", 0.0),
    ("index_mcp", "index_abduction", (0, 0, 0), 0, -1, "index_mcp", 0.0),
    ("index_pip", "index_mcp", (0, 0.044, 0), 0, -1, "index_pip", 0.0),
    ("index_dip", "index_pip", (0, 0.026, 0), 0, -1, "index_dip", 0.0),
    ("middle_mcp", "wrist_pitch", (0, 0.092, 0), 0, -1, "middle_mcp", 0.0),
    ("middle_pip", "middle_mcp", (0, 0.048, 0), 0, -1, "middle_pip", 0.0),
    ("middle_dip", "middle_pip", (0, 0.029, 0), 0, -1, "middle_dip", 0.0),
    ("ring_abduction", "arch", (-0.003, 0.052, 0), 2, -1, "ring_middle_abduction", 0.0),
    ("ring_mcp", "ring_abduction", (0, 0, 0), 0, -1, "ring_mcp", 0.0),
    ("ring_pip", "ring_mcp", (0, 0.045, 0), 0, -1, "ring_pip", 0.0),
    ("ring_dip", "ring_pip", (0, 0.027, 0), 0, -1, "ring_dip", 0.0),
    ("pinky_abduction", "arch", (0.016, 0.041, 0), 2, -1, "pinky_ring_abduction", 0.0),
    ("pinky_mcp", "pinky_abduction", (0, 0, 0), 0, -1, "pinky_mcp", 0.0),
    ("pinky_pip", "pinky_mcp", (0, 0.034, 0), 0, -1, "pinky_pip", 0.0),
    ("pinky_dip", "pinky_pip", (0, 0.021, 0), 0, -1, "pinky_dip", 0.0),
    ("pinky_tip", "pinky_dip", (0, 0.019, 0), None, 0, None, 0.0),
]

RING = 7           # points per ring of a phalanx
# Segments: (node array, frame, length along y, radius across x, radius across z,
# rings, tip node). A phalanx is a tube of rings along the frame's y axis.
PHALANGES = [
    ("thumb_meta", "thumb_abduction", 0.046, 0.012, 0.010, 3, False),
    ("thumb_prox", "thumb_mcp", 0.032, 0.011, 0.009, 3, False),
    ("thumb_dist", "thumb_ip", 0.026, 0.010, 0.008, 3, True),
    ("index_prox", "index_mcp", 0.044, 0.009, 0.008, 3, False),
    ("index_mid", "index_pip", 0.026, 0.008, 0.007, 3, False),
    ("index_dist", "index_dip", 0.021, 0.007, 0.006, 3, True),
    ("middle_prox", "middle_mcp", 0.048, 0.009, 0.008, 3, False),
    ("middle_mid", "middle_pip", 0.029, 0.008, 0.007, 3, False),
    ("middle_dist", "middle_dip", 0.023, 0.007, 0.006, 3, True),
    ("ring_prox", "ring_mcp", 0.045, 0.0085, 0.0075, 3, False),
    ("ring_mid", "ring_pip", 0.027, 0.0075, 0.0065, 3, False),
    ("ring_dist", "ring_dip", 0.022, 0.0065, 0.0055, 3, True),
    ("pinky_prox", "pinky_mcp", 0.034, 0.0075, 0.0065, 3, False),
    ("pinky_mid", "pinky_pip", 0.021, 0.0065, 0.0055, 3, False),
    ("pinky_dist", "pinky_tip", 0.018, 0.006, 0.005, 3, True),
]
PALM_RING, PALM_RINGS = 12, 7     # the palm: an elliptic tube from the wrist to the knuckles
FOREARM_RING, FOREARM_RINGS = 7, 3


def _r(x):
    """Coordinates printed with 6 decimals (micrometres): exact in both files."""
    v = round(x, 6)
    return 0.0 if v == 0 else v


def frame_table():
    """The frames with the world position of every origin in the rest pose (all angles,
    pose and constants zero except the constant turns, which the rest pose keeps)."""
    out = []
    index = {}
    for name, parent, off, axis, sense, sensor, const in FRAMES:
        index[name] = len(out)
        out.append({"name": name, "parent": -1 if parent is None else index[parent],
                    "offset": [0.0, 0.0, 0.0] if off is None else [float(x) for x in off],
                    "axis": -1 if axis is None else axis, "sense": sense,
                    "sensor": -1 if sensor is None else S[sensor], "angle": const})
    return out, index


def _rest_frames(frames):
    """Rest rotation (axes as columns) and origin of each frame, constant turns applied."""
    def rot(axis, a):
        c, s = math.cos(a), math.sin(a)
        if axis == 0:
            return [[1, 0, 0], [0, c, -s], [0, s, c]]
        if axis == 1:
            return [[c, 0, s], [0, 1, 0], [-s, 0, c]]
        return [[c, -s, 0], [s, c, 0], [0, 0, 1]]

    def mul(A, B):
        return [[sum(A[i][k] * B[k][j] for k in range(3)) for j in range(3)] for i in range(3)]

    Rs, os_ = [], []
    for f in frames:
        if f["parent"] < 0:
            R, o = [[1, 0, 0], [0, 1, 0], [0, 0, 1]], [0.0, 0.0, 0.0]
        else:
            Rp, op = Rs[f["parent"]], os_[f["parent"]]
            o = [op[i] + sum(Rp[i][k] * f["offset"][k] for k in range(3)) for i in range(3)]
            R = Rp
            if f["angle"]:
                R = mul(Rp, rot(f["axis"], f["sense"] * f["angle"]))
        Rs.append(R)
        os_.append(o)
    return Rs, os_


def surface(index):
    """Node arrays: [(array, frame index, [(u, v, w)...])] in output order, and the
    triangles as (array, k) triples."""
    arrays = []
    tris = []

    def tube(name, frame, length, rx, rz, rings, ring, tip, y0=0.0, back=None):
        pts = []
        for r in range(rings):
            y = y0 + length * (r + 0.5) / rings
            for k in range(ring):
                a = 2 * math.pi * k / ring
                pts.append((_r(rx * math.cos(a)), _r(y), _r(rz * math.sin(a))))
        for r in range(rings - 1):
            for k in range(ring):
                a, b = r * ring + k, r * ring + (k + 1) % ring
                tris.append(((name, a), (name, b), (name, b + ring)))
                tris.append(((name, a), (name, b + ring), (name, a + ring)))
        if tip:
            pts.append((0.0, _r(y0 + length), 0.0))
            last = (rings - 1) * ring
            for k in range(ring):
                tris.append(((name, last + k), (name, last + (k + 1) % ring),
                             (name, len(pts) - 1)))
        arrays.append((name, frame, pts))

    # Forearm stub on the posed wrist: two rings behind the wrist joint.
    tube("forearm", index["wrist"], 0.04, 0.03, 0.018, FOREARM_RINGS, FOREARM_RING, False,
         y0=-0.04)
    # Palm on the pitched wrist; the distal little-finger side moves with the arch.
    pts, arch_pts, own = [], [], []
    R, o = _rest_frames(frame_table()[0])
    ai = index["arch"]
    for r in range(PALM_RINGS):
        y = 0.085 * (r + 0.5) / PALM_RINGS
        for k in range(PALM_RING):
            a = 2 * math.pi * k / PALM_RING
            p = (0.043 * math.cos(a), y, 0.014 * math.sin(a))
            if p[0] > 0.012 and y > 0.03:
                # local coordinates in the arch frame (its rest axes are the wrist's)
                arch_pts.append(tuple(_r(p[i] - o[ai][i]) for i in range(3)))
                own.append(("palm_arch", len(arch_pts) - 1))
            else:
                pts.append(tuple(_r(x) for x in p))
                own.append(("palm", len(pts) - 1))
    arrays.append(("palm", index["wrist_pitch"], pts))
    arrays.append(("palm_arch", ai, arch_pts))
    for r in range(PALM_RINGS - 1):
        for k in range(PALM_RING):
            a, b = r * PALM_RING + k, r * PALM_RING + (k + 1) % PALM_RING
            c, d = a + PALM_RING, b + PALM_RING
            tris.append((own[a], own[b], own[d]))
            tris.append((own[a], own[d], own[c]))
    for name, frame, length, rx, rz, rings, tip in PHALANGES:
        tube(name, index[frame], length, rx, rz, rings, RING, tip)
    return arrays, tris


def write_hand_model(outdir: str) -> str:
    frames, index = frame_table()
    arrays, tris = surface(index)
    names = [f["name"] for f in frames]
    axes = ["axis_x", "axis_y", "axis_z"]
    L = [f"// A 22-sensor CyberGlove hand as a chain of {len(frames)} frames,",
         "// written by tests/backend/hand_model.py (do not edit).",
         f"model {NAME};", "",
         '// The glove\'s sensors (order of shared/design/cyberglove.md) and their linear',
         "// calibration: joint angle = gain * (raw - offset), radians.",
         'param raw[22]    : global = 128 in [1, 254] "glove sensor values";',
         'param gain[22]   : static = 0.0125 in [0.008, 0.016] "radians per count";',
         'param offset[22] : static = 40 in [20, 60] "counts at angle 0";',
         'param rot[4]     : global = (1, 0, 0, 0) "wrist pose quaternion w x y z";',
         'param t[3]       : global = 0 "wrist position, metres";', "",
         "frame wrist = transform(frame(origin: (0, 0, 0)),",
         "                        rotation: rotation(quat(rot[0], rot[1], rot[2], rot[3])),",
         "                        translation: (t[0], t[1], t[2]));"]
    for f in frames[1:]:
        p = names[f["parent"]]
        off = f["offset"]
        base = p if not any(off) else f"{p}.child({_r(off[0])}, {_r(off[1])}, {_r(off[2])})"
        if f["axis"] < 0:
            L.append(f"frame {f['name']} = {base};")
            continue
        if base != p:
            L.append(f"frame {f['name']}_base = {base};")
            base = f"{f['name']}_base"
        sign = "-" if f["sense"] < 0 else ""
        if f["sensor"] >= 0:
            k = f["sensor"]
            angle = f"gain[{k}] * (raw[{k}] - offset[{k}])"
            why = f"  // {SENSORS[k]}"
        else:
            angle, why = repr(f["angle"]), "  // a fixed turn"
        L.append(f"frame {f['name']} = rotate({base}, axis: {sign}{base}.{axes[f['axis']]}, "
                 f"angle: {angle}, center: {base}.o);{why}")
    L.append("")
    for name, fi, pts in arrays:
        L.append(f"node {name}[{len(pts)}];")
    for name, fi, pts in arrays:
        fr = names[fi]
        for k, (u, v, w) in enumerate(pts):
            L.append(f"{name}[{k}] = {fr}.at({u}, {v}, {w});")
    L.append("")
    for a, b, c in tris:
        L.append(f"triangle {a[0]}[{a[1]}], {b[0]}[{b[1]}], {c[0]}[{c[1]}];")
    L.append("")
    for name, fi, pts in arrays:
        if name.endswith("_dist"):
            L.append(f"landmark {name[:-5]}_tip = {name}[{len(pts) - 1}];")
    os.makedirs(outdir, exist_ok=True)
    path = os.path.join(outdir, NAME + ".dag")
    with open(path, "w") as f:
        f.write("\n".join(L) + "\n")
    return path


if __name__ == "__main__":
    if len(sys.argv) != 2:
        sys.exit(__doc__)
    print(write_hand_model(sys.argv[1]))
