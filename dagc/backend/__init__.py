"""The dagc back end: a geometric IR model to C++ computing positions and Jacobians.

Pipeline (one module per stage, each taking and returning plain data):

    plan.py     IR level: roots, clusters, loop groups, unit order
    lower.py    IR -> scalar SSA with forward-mode derivatives (ssa.py: folding,
                simplification, hash-consing CSE), straight-line or loop bodies
    program.py  the lowered model: units, scratch storage, Jacobian pattern
    kernels.py  per output set and mode: culling, staging, scheduling; each kernel
                built as the typed kernel IR of kir.py (definitions, stores, loops)
    printer.py  the kernel IR as C++: the one place the kernels become text
    emit.py     tables and printed kernels -> jinja templates (dagc/templates)

`compile_model` writes `<model>.h` and `<model>.cc`; `optimisation_stats` gives the
figures of `dagc stats`.
"""

from __future__ import annotations

import os

from .. import ir
from .emit import EmitError, Generated, generate
from .program import Options

__all__ = ["compile_model", "optimisation_stats", "generate", "EmitError", "Options"]


def compile_model(model: ir.Model, out_dir: str, namespace: str = "dag_models",
                  verbose: bool = False, log=print, options: Options = Options()) -> list:
    """Writes the generated C++ of `model` into `out_dir`; returns the paths written.
    Files whose content is unchanged are not rewritten (so builds stay incremental)."""
    gen = generate(model, namespace, options)
    if verbose:
        for name, summary in gen.reports:
            log(f"dagc: {name}: {summary}")
    os.makedirs(out_dir, exist_ok=True)
    paths = []
    for fname, text in gen.files.items():
        path = os.path.join(out_dir, fname)
        old = None
        if os.path.exists(path):
            with open(path, encoding="utf-8") as f:
                old = f.read()
        if old != text:
            with open(path, "w", encoding="utf-8", newline="\n") as f:
                f.write(text)
        paths.append(path)
    return paths


def optimisation_stats(model: ir.Model) -> dict:
    """Scalar operations before and after optimisation, Jacobian non-zeros, and more."""
    from .stats import stats
    return stats(model)
