#!/usr/bin/env python3
"""Writes the benchmark family of models: a subdivided curved surface of N normal nodes
(a grid mesh in an OBJ file), region weights (CSV), a few local layers and a global pose.

    tests/bench/grid_model.py NODES OUTDIR      -> OUTDIR/grid_<NODES>.dag (+ .obj, .csv)

Deterministic: the same NODES always gives byte-identical files.
"""
import math
import os
import sys


def grid_shape(nodes: int) -> tuple[int, int]:
    cols = max(2, int(math.sqrt(nodes)))
    rows = max(2, nodes // cols)
    return rows, cols


def write_grid_model(nodes: int, outdir: str) -> str:
    rows, cols = grid_shape(nodes)
    n = rows * cols
    name = f"grid_{nodes}"
    os.makedirs(outdir, exist_ok=True)
    with open(os.path.join(outdir, name + ".obj"), "w") as f:
        f.write(f"# {rows} x {cols} curved grid, {n} vertices\n")
        for r in range(rows):
            for c in range(cols):
                x = -70.0 + 140.0 * c / (cols - 1)
                y = -90.0 + 180.0 * r / (rows - 1)
                z = 40.0 * math.cos(x / 90.0) * math.cos(y / 120.0)
                f.write(f"v {x:.6f} {y:.6f} {z:.6f}\n")
        for r in range(rows - 1):
            for c in range(cols - 1):
                a = r * cols + c + 1
                f.write(f"f {a} {a + 1} {a + cols + 1}\nf {a} {a + cols + 1} {a + cols}\n")
    with open(os.path.join(outdir, name + "_regions.csv"), "w") as f:
        f.write("index,brow,left,right,jaw\n")
        for r in range(rows):
            for c in range(cols):
                u, v = c / (cols - 1), r / (rows - 1)
                brow = max(0.0, 1.0 - abs(v - 0.75) / 0.1) * max(0.0, 1.0 - abs(u - 0.5) / 0.4)
                left = max(0.0, 1.0 - math.hypot(u - 0.65, v - 0.3) / 0.12)
                right = max(0.0, 1.0 - math.hypot(u - 0.35, v - 0.3) / 0.12)
                jaw = max(0.0, min(1.0, (0.3 - v) / 0.15))
                cells = ["%.4f" % w if w > 0 else "" for w in (brow, left, right, jaw)]
                f.write(f"{r * cols + c}," + ",".join(cells) + "\n")
    dag = f"""// Benchmark model: {rows} x {cols} grid, written by tests/bench/grid_model.py.
model {name};

mesh face = obj("{name}.obj");
weights brow_w  = csv("{name}_regions.csv", column: "brow");
weights left_w  = csv("{name}_regions.csv", column: "left");
weights right_w = csv("{name}_regions.csv", column: "right");
weights jaw_w   = csv("{name}_regions.csv", column: "jaw");

param width  : static = 1 in [0.5, 2] "surface width factor";
param brow   : local  = 0 in [-1, 1] "raise the upper band";
param left   : local  = 0 in [-1, 1] "pull the left patch";
param right  : local  = 0 in [-1, 1] "pull the right patch";
param jaw    : local  = 0 in [0, 1]  "open the lower band";
param rot[4] : global = (1, 0, 0, 0) "pose quaternion w x y z";
param t[3]   : global = 0            "pose translation";

ghost pivot = fixed(0, -20, -60);

layer shape {{
  for i in face {{
    face[i] = scale(face[i], width, center: (0, 0, 0));
  }}
}}
layer brow_raise {{
  for i, w in brow_w {{ face[i] = face[i] + (brow * w) * (0, 8, 1); }}
}}
layer smile {{
  for i, w in left_w {{ face[i] = face[i] + (left * w) * (6, 4, -2); }}
  for i, w in right_w {{ face[i] = face[i] + (right * w) * (-6, 4, -2); }}
}}
layer jaw_open {{
  for i, w in jaw_w {{
    face[i] = rotate(face[i], axis: (1, 0, 0), angle: 0.3 * jaw * w, center: pivot);
  }}
}}
layer pose {{
  for i in face {{
    face[i] = transform(face[i], rotation: rotation(quat(rot[0], rot[1], rot[2], rot[3])),
                        translation: (t[0], t[1], t[2]));
  }}
}}

lod coarse = [face[i] for i in 0..{n} if i % 16 == 0];
landmark centre = face[{(rows // 2) * cols + cols // 2}];
"""
    path = os.path.join(outdir, name + ".dag")
    with open(path, "w") as f:
        f.write(dag)
    return path


if __name__ == "__main__":
    if len(sys.argv) != 3:
        sys.exit(__doc__)
    print(write_grid_model(int(sys.argv[1]), sys.argv[2]))
