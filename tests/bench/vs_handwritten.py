#!/usr/bin/env python3
"""The generated code against a hand-written evaluation of the same model.

    .venv/bin/python tests/bench/vs_handwritten.py [NODES ...]     (default 10000 100000)

Writes the grid model (tests/bench/grid_model.py), compiles it with dagc and g++ -O2
together with tests/bench/handwritten_grid.cc (positions and the Jacobian written by
hand, only the columns each node depends on), checks that both agree to 1e-9 and prints
the time of one Evaluate with the Jacobian of each.
"""

import os
import subprocess
import sys
import tempfile

HERE = os.path.dirname(os.path.abspath(__file__))
ROOT = os.path.normpath(os.path.join(HERE, "..", ".."))
sys.path.insert(0, HERE)
from grid_model import write_grid_model  # noqa: E402

DAGC = os.path.join(ROOT, ".venv", "bin", "dagc")
CXX = os.environ.get("CXX", "g++")


def main():
    sizes = [int(a) for a in sys.argv[1:]] or [10000, 100000]
    with tempfile.TemporaryDirectory() as d:
        for n in sizes:
            path = write_grid_model(n, d)
            name = os.path.basename(path)[:-4]
            out = os.path.join(d, name)
            subprocess.run([DAGC, "compile", path, "-o", out], check=True)
            exe = os.path.join(d, name + "_hw")
            struct = "".join(p[:1].upper() + p[1:] for p in name.split("_"))
            subprocess.run([CXX, "-std=c++17", "-O2", "-I", out,
                            f'-DGRID_HEADER="{name}.h"', f"-DGRID_TYPE=dag_models::{struct}",
                            os.path.join(HERE, "handwritten_grid.cc"),
                            os.path.join(out, name + ".cc"), "-o", exe], check=True)
            subprocess.run([exe, os.path.join(d, name + ".obj"),
                            os.path.join(d, name + "_regions.csv")], check=True)


if __name__ == "__main__":
    main()
