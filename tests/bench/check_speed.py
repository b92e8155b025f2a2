#!/usr/bin/env python3
"""Benchmark of the front end: `dagc check` on generated grid models of growing size.

    .venv/bin/python tests/bench/check_speed.py [NODES ...]     (default 1000 10000 100000)

Prints wall and CPU time per size; the goal is under 10 s for 100,000 nodes. CPU time is
the steadier figure on a loaded machine (the wall time includes waiting for a core).
"""
import os
import resource
import subprocess
import sys
import tempfile
import time

HERE = os.path.dirname(os.path.abspath(__file__))
sys.path.insert(0, HERE)
from grid_model import write_grid_model  # noqa: E402

DAGC = os.path.join(HERE, "..", "..", ".venv", "bin", "dagc")


def main():
    sizes = [int(a) for a in sys.argv[1:]] or [1000, 10000, 100000]
    with tempfile.TemporaryDirectory() as d:
        print(f"{'nodes':>8} {'wall_s':>8} {'cpu_s':>8} {'cpu_us_per_node':>16}")
        for n in sizes:
            path = write_grid_model(n, d)
            before = resource.getrusage(resource.RUSAGE_CHILDREN)
            t = time.perf_counter()
            r = subprocess.run([DAGC, "check", path], capture_output=True, text=True)
            wall = time.perf_counter() - t
            after = resource.getrusage(resource.RUSAGE_CHILDREN)
            cpu = (after.ru_utime - before.ru_utime) + (after.ru_stime - before.ru_stime)
            if r.returncode != 0:
                sys.exit(r.stderr)
            goal = ""
            if n == 100000:
                goal = "  (goal < 10 s: " + ("met" if min(wall, cpu) < 10 else "MISSED") + ")"
            print(f"{n:>8} {wall:>8.2f} {cpu:>8.2f} {1e6 * cpu / n:>16.1f}{goal}")


if __name__ == "__main__":
    main()
