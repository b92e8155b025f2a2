#!/usr/bin/env python3
"""Reference results of one model for the googletest of its generated code.

Runs `dagc eval` for the model's acceptance cases (cases.json) and for seeded random
parameter vectors (within the bounds, around the defaults), with and without each lod,
and writes them as plain text that tests/generated/model_check.h reads:

    model <name> <params> <nodes>
    case <label>
    q <P values>
    pos <3N values>
    jac <3N*P values>
    lod <index> <size>
    pos ... / jac ...          (the lod's rows)
    end

Also writes a depfile (the model's inputs and dagc's sources), so the build refreshes
the reference exactly when something it depends on changes.

    make_reference.py --dagc DAGC --model M.dag --output OUT.ref [--depfile OUT.d]
                      [--cases cases.json] [--random N] [--seed S]
"""

from __future__ import annotations

import argparse
import json
import os
import random
import subprocess
import sys

HERE = os.path.dirname(os.path.abspath(__file__))
sys.path.insert(0, os.path.join(HERE, "..", ".."))

from dagc.cli import dagc_sources  # noqa: E402
from dagc.frontend import load_model  # noqa: E402


def random_q(model, rng: random.Random) -> list:
    """Around the defaults: half-way to each bound (or +-0.5 when unbounded)."""
    q = []
    for p in model.params:
        lo = p.default - 0.5 if p.lo is None else p.default + 0.5 * (p.lo - p.default)
        hi = p.default + 0.5 if p.hi is None else p.default + 0.5 * (p.hi - p.default)
        q.append(rng.uniform(lo, hi))
    return q


def dagc_eval(dagc: str, model_file: str, sets: list, lod=None) -> dict:
    cmd = [dagc, "eval", model_file]
    for s in sets:
        cmd += ["--set", s]
    if lod is not None:
        cmd += ["--lod", lod]
    out = subprocess.run(cmd, check=True, capture_output=True, text=True).stdout
    return json.loads(out)


def fmt(values) -> str:
    return " ".join(repr(float(v)) for v in values)


def main() -> int:
    ap = argparse.ArgumentParser()
    ap.add_argument("--dagc", required=True)
    ap.add_argument("--model", required=True)
    ap.add_argument("--output", required=True)
    ap.add_argument("--depfile")
    ap.add_argument("--cases")
    ap.add_argument("--random", type=int, default=4)
    ap.add_argument("--seed", type=int, default=1)
    args = ap.parse_args()

    model_file = os.path.abspath(args.model)
    model = load_model(model_file)
    runs = []     # (label, --set list)
    if args.cases and os.path.exists(args.cases):
        base = os.path.dirname(os.path.abspath(args.cases))
        with open(args.cases) as f:
            for i, case in enumerate(json.load(f)):
                path = os.path.abspath(os.path.join(base, case["model"]))
                if os.path.samefile(path, model_file):
                    label = os.path.basename(case["expected"]).replace(".json", "")
                    runs.append((label, case["set"]))
    rng = random.Random(args.seed)
    for i in range(args.random):
        q = random_q(model, rng)
        runs.append((f"random{i}", [f"{p.name}={v!r}" for p, v in zip(model.params, q)]))

    lines = [f"model {model.name} {model.num_params} {len(model.outputs)}"]
    for label, sets in runs:
        full = dagc_eval(args.dagc, model_file, sets)
        lines.append(f"case {label}")
        lines.append("q " + fmt(full["q"]))
        lines.append("pos " + fmt(v for p in full["positions"] for v in p))
        lines.append("jac " + fmt(v for row in full["jacobian"] for v in row))
        for li, lod in enumerate(model.lods):
            part = dagc_eval(args.dagc, model_file, sets, lod.name)
            lines.append(f"lod {li} {len(part['positions'])}")
            lines.append("pos " + fmt(v for p in part["positions"] for v in p))
            lines.append("jac " + fmt(v for row in part["jacobian"] for v in row))
        lines.append("end")
    tmp = args.output + ".tmp"
    with open(tmp, "w") as f:
        f.write("\n".join(lines) + "\n")
    os.replace(tmp, args.output)
    if args.depfile:
        deps = [os.path.abspath(p) for p in model.inputs] + dagc_sources()
        esc = lambda p: p.replace("\\", "\\\\").replace(" ", "\\ ").replace("$", "$$")
        with open(args.depfile, "w") as f:
            f.write(esc(os.path.abspath(args.output)) + ": \\\n  "
                    + " \\\n  ".join(esc(d) for d in deps) + "\n")
    return 0


if __name__ == "__main__":
    sys.exit(main())
