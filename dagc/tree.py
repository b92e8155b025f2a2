"""The checked-in generated code: `generated/` mirrors `models/` (a driver of the front
and the back end, as the command line is).

Every model file under models/ (a .dag with a `model` line; imported parts have none)
has its generated code in generated/<same directory>/<model>.h and .cc, default
namespace. `tools/update-generated` rewrites the tree; the freshness test
(tests/backend/test_generated_fresh.py) regenerates it in memory and fails with the diff.
"""

from __future__ import annotations

import difflib
import re
import os

from . import deps
from .backend import generate
from .frontend import load_model, model_name
from .outputs import write_output

# Files in generated/ that are not generated code.
KEEP = {"README.md", ".gitattributes"}


def model_files(models_dir: str) -> list:
    """Every main model file under `models_dir` (one with a `model` line, as dagc parses
    it), sorted."""
    out = []
    for dirpath, dirnames, filenames in os.walk(models_dir):
        dirnames.sort()
        for f in sorted(filenames):
            if f.endswith(".dag"):
                path = os.path.join(dirpath, f)
                if model_name(path) is not None:
                    out.append(path)
    return out


def expected_tree(models_dir: str) -> dict:
    """{path relative to generated/: text} for every model."""
    out = {}
    for path in model_files(models_dir):
        rel = os.path.relpath(os.path.dirname(path), models_dir)
        gen = generate(load_model(path))
        for name, text in gen.files.items():
            out[os.path.normpath(os.path.join(rel, name))] = text
    return out


def actual_tree(generated_dir: str) -> dict:
    out = {}
    if not os.path.isdir(generated_dir):
        return out
    for dirpath, dirnames, filenames in os.walk(generated_dir):
        for f in filenames:
            rel = os.path.relpath(os.path.join(dirpath, f), generated_dir)
            if rel in KEEP:
                continue
            with open(os.path.join(dirpath, f), encoding="utf-8", errors="replace") as fh:
                out[os.path.normpath(rel)] = fh.read()
    return out


def diff(expected: dict, actual: dict) -> str:
    """A unified diff from what generated/ holds to what it should hold ('' if fresh)."""
    chunks = []
    for rel in sorted(set(expected) | set(actual)):
        a = actual.get(rel)
        e = expected.get(rel)
        if a == e:
            continue
        chunks.extend(difflib.unified_diff(
            (a or "").splitlines(keepends=True), (e or "").splitlines(keepends=True),
            fromfile=f"generated/{rel}" if a is not None else "/dev/null",
            tofile=f"generated/{rel} (regenerated)" if e is not None else "/dev/null"))
    return "".join(chunks)


def update(models_dir: str, generated_dir: str) -> list:
    """Rewrites generated/ (stale files removed); returns the paths that changed."""
    expected = expected_tree(models_dir)
    actual = actual_tree(generated_dir)
    changed = []
    for rel, text in expected.items():
        if actual.get(rel) != text:
            path = os.path.join(generated_dir, rel)
            os.makedirs(os.path.dirname(path), exist_ok=True)
            write_output(path, text)  # whole or not at all, as every output
            changed.append(path)
    for rel in actual:
        if rel not in expected:
            path = os.path.join(generated_dir, rel)
            os.remove(path)
            changed.append(path)
    return changed


# Files elsewhere in the checkout written from dagc/deps.py: the C++ interpreter's view
# of the dependency kinds, and the table of kinds in spec/ir.md (between its markers).
KINDS_HEADER = os.path.join("runtime", "src", "dep_kinds.h")
IR_SPEC = os.path.join("spec", "ir.md")
_TABLE = re.compile(r"(<!-- dependency kinds:[^\n]*-->\n)(.*?)(<!-- end of dependency kinds -->)",
                    re.S)


def expected_derived(root: str) -> dict:
    """{path relative to the checkout: text} of the files written from dagc/deps.py."""
    with open(os.path.join(root, IR_SPEC), encoding="utf-8") as f:
        spec = f.read()
    if not _TABLE.search(spec):
        raise ValueError(f"{IR_SPEC}: the dependency kinds' markers are missing")
    spec = _TABLE.sub(lambda m: m.group(1) + deps.spec_table() + m.group(3), spec)
    return {KINDS_HEADER: deps.cpp_header(), IR_SPEC: spec}


def actual_derived(root: str) -> dict:
    out = {}
    for rel in (KINDS_HEADER, IR_SPEC):
        path = os.path.join(root, rel)
        if os.path.exists(path):
            with open(path, encoding="utf-8") as f:
                out[rel] = f.read()
    return out


def update_derived(root: str) -> list:
    """Rewrites the files written from dagc/deps.py; returns the paths that changed."""
    changed = []
    actual = actual_derived(root)
    for rel, text in expected_derived(root).items():
        if actual.get(rel) != text:
            path = os.path.join(root, rel)
            write_output(path, text)
            changed.append(path)
    return changed
