"""Builds generated C++ with a small driver and compares it with the reference evaluator."""

from __future__ import annotations

import os
import subprocess

import numpy as np

from dagc import ir
from dagc.backend import compile_model
from dagc.backend.names import camel_case

HERE = os.path.dirname(os.path.abspath(__file__))
CXX = os.environ.get("CXX", "g++")


def build(model: ir.Model, work: str, opt: str = "-O1", extra=(), options=None) -> str:
    """Generates and compiles `model` with driver.cc; returns the executable."""
    from dagc.backend import Options
    paths = compile_model(model, work, options=options or Options())
    cc = [p for p in paths if p.endswith(".cc")][0]
    exe = os.path.join(work, model.name + "_driver")
    cmd = [CXX, "-std=c++17", opt, "-Wall", "-Wextra", "-Werror", "-I", work,
           f'-DMODEL_HEADER="{model.name}.h"', f"-DMODEL_TYPE=dag_models::{camel_case(model.name)}",
           os.path.join(HERE, "driver.cc"), cc, "-o", exe, *extra]
    r = subprocess.run(cmd, capture_output=True, text=True)
    if r.returncode != 0:
        raise AssertionError(f"C++ compile failed: {' '.join(cmd)}\n{r.stderr[:4000]}")
    return exe


def run(exe: str, qs: list) -> list:
    """Every entry point's results for each parameter vector: a dict per vector with
    lists of arrays under P0 P J SP0 SP S RP0 RP RJ (and LP0 LP LJ per lod)."""
    text = f"{len(qs)}\n" + "\n".join(" ".join(repr(float(x)) for x in q) for q in qs) + "\n"
    out = subprocess.run([exe], input=text, capture_output=True, text=True, check=True).stdout
    results = []
    cur = None
    meta = {}
    for line in out.splitlines():
        label, *vals = line.split(" ")
        arr = np.array([float(v) for v in vals])
        if label in ("RS", "JC"):
            meta[label] = arr.astype(int)
            continue
        if label == "P0":
            cur = {}
            results.append(cur)
        cur.setdefault(label, []).append(arr)
    for r in results:
        r["pattern"] = (meta["RS"], meta["JC"])
    return results


def dense_from_sparse(model_rows: int, params: int, row_start, cols, values) -> np.ndarray:
    J = np.zeros((model_rows, params))
    for r in range(model_rows):
        for k in range(row_start[r], row_start[r + 1]):
            J[r, cols[k]] = values[k]
    return J


def close(a, b, tol: float) -> bool:
    a = np.asarray(a, dtype=float)
    b = np.asarray(b, dtype=float)
    return bool(np.all(np.abs(a - b) <= tol * np.maximum(1.0, np.abs(b))))
