#!/usr/bin/env python3
"""The articulated models of tests/bench/articulated/: what writing a model the natural
way costs against writing it by hand for speed (issue 25).

For each model: scalar operations (`dagc stats`, after optimisation), generated lines,
g++'s compile time and peak memory for the generated code (the flags of
tests/bench/run: -O2 -march=native), and for each natural/hand-tuned pair the ratios.

    .venv/bin/python tests/bench/articulated.py            # every model, a table
    .venv/bin/python tests/bench/articulated.py --json FILE
"""

from __future__ import annotations

import argparse
import json
import os
import re
import resource
import subprocess
import sys
import tempfile
import time

HERE = os.path.dirname(os.path.abspath(__file__))
ROOT = os.path.dirname(os.path.dirname(HERE))
MODELS = os.path.join(HERE, "articulated")
DAGC = os.path.join(ROOT, ".venv", "bin", "dagc")
CXX = os.environ.get("CXX", "g++")

# (natural model, the same model written by hand for speed or None)
PAIRS = [("arm_urdf", "arm_tuned"), ("arm_std", "arm_tuned"), ("leg_urdf", None)]


def scalar_ops(dag: str) -> tuple[int, int]:
    out = subprocess.run([DAGC, "stats", dag], check=True, capture_output=True,
                         text=True).stdout
    m = re.search(r"scalar ops\s+(\d+) before optimisation, (\d+) after", out)
    return int(m.group(1)), int(m.group(2))


def compile_cpp(src: str, include: str, opt: list[str]) -> tuple[float, float]:
    """Wall seconds and g++'s peak resident MB of compiling one source file."""
    before = resource.getrusage(resource.RUSAGE_CHILDREN).ru_maxrss
    t0 = time.perf_counter()
    subprocess.run([CXX, "-std=c++17", *opt, f"-I{include}", "-c", src, "-o", os.devnull],
                   check=True)
    wall = time.perf_counter() - t0
    peak = resource.getrusage(resource.RUSAGE_CHILDREN).ru_maxrss
    # ru_maxrss of the children is the largest so far: exact for the first compile and
    # for every compile larger than the ones before it; run each model in its own process
    # (--model) when smaller ones follow larger ones.
    return wall, max(peak, before) / 1024.0


def measure(name: str, opt: list[str]) -> dict:
    dag = os.path.join(MODELS, name + ".dag")
    before, after = scalar_ops(dag)
    with tempfile.TemporaryDirectory() as gen:
        subprocess.run([DAGC, "compile", dag, "-o", gen], check=True)
        files = sorted(os.path.join(gen, f) for f in os.listdir(gen)
                       if f.endswith((".h", ".cc")))
        lines = 0
        for f in files:
            with open(f) as fh:
                lines += sum(1 for _ in fh)
        compile_s, mb = 0.0, 0.0
        for src in (f for f in files if f.endswith(".cc")):
            s, m = compile_cpp(src, gen, opt)
            compile_s += s
            mb = max(mb, m)
    return {"model": name, "ops_before": before, "ops_after": after, "lines": lines,
            "compile_s": round(compile_s, 2), "compile_mb": round(mb, 1)}


def main(argv=None) -> int:
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("--model", action="append", help="only this model (repeatable)")
    p.add_argument("--opt", default="-O2 -march=native")
    p.add_argument("--json", help="also write the figures here")
    a = p.parse_args(argv)
    names = a.model or list(dict.fromkeys(m for pair in PAIRS for m in pair if m))
    if a.model is None:
        # one process per model, so that each compile's peak memory is its own
        rows = []
        for n in names:
            out = subprocess.run([sys.executable, __file__, "--model", n, "--opt", a.opt,
                                  "--json", "-"], check=True, capture_output=True, text=True)
            rows.extend(json.loads(out.stdout))
    else:
        rows = [measure(n, a.opt.split()) for n in names]
    if a.json == "-":
        print(json.dumps(rows))
        return 0
    by = {r["model"]: r for r in rows}
    print(f"{'model':<12} {'ops before':>10} {'ops after':>10} {'lines':>7} "
          f"{'g++ s':>6} {'g++ MB':>7}")
    for r in rows:
        print(f"{r['model']:<12} {r['ops_before']:>10} {r['ops_after']:>10} {r['lines']:>7} "
              f"{r['compile_s']:>6.2f} {r['compile_mb']:>7.0f}")
    for nat, tuned in PAIRS:
        if nat in by and tuned and tuned in by:
            n, t = by[nat], by[tuned]
            print(f"{nat} / {tuned}: scalar ops {n['ops_after'] / t['ops_after']:.2f}x, "
                  f"lines {n['lines'] / t['lines']:.2f}x, "
                  f"compile time {n['compile_s'] / t['compile_s']:.2f}x")
    if a.json:
        with open(a.json, "w") as f:
            json.dump(rows, f, indent=1)
    return 0


if __name__ == "__main__":
    sys.exit(main())
