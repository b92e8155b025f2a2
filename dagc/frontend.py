"""The front end as one call: a .dag file (and its imports and data) -> ir.Model."""

from __future__ import annotations

import gc
import os
import re

from . import ast, ir
from .diagnostics import DagError, Diagnostic, Location, Note
from .backend.names import CPP_KEYWORDS
from .parser import parse_file
from .sema import Elaborator


def _flatten(path: str, chain: tuple, seen: set, active: list, out: list, errors: list,
             at: Location = None, is_main: bool = False):
    """Statements of `path` with its imports spliced in where they stand."""
    f = parse_file(path, chain, at)
    if not is_main and f.model is not None:
        errors.append(Diagnostic(f.model.loc, "an imported file has no 'model' line (it joins "
                                              "the model that imports it)"))
    for st in f.body:
        if isinstance(st, ast.Import):
            target = os.path.normpath(os.path.join(os.path.dirname(path), st.path))
            if target in active:
                loop = " -> ".join(os.path.basename(p) for p in active[active.index(target):])
                errors.append(Diagnostic(st.path_loc, f"import cycle: {loop} -> "
                                                      f"{os.path.basename(target)}"))
                continue
            if target in seen:
                continue      # each file is imported once
            seen.add(target)
            active.append(target)
            try:
                _flatten(target, ((st.loc.file, st.loc.line, st.loc.col),) + chain, seen, active,
                         out, errors, st.path_loc)
            except DagError as e:
                errors.extend(e.diagnostics)
            active.pop()
        else:
            out.append(st)
    return f


def _model_name_errors(model: ast.ModelDecl) -> list:
    name = model.name
    if not re.fullmatch(r"[a-z][a-z0-9]*(_[a-z0-9]+)*", name) or name in CPP_KEYWORDS:
        return [Diagnostic(model.name_loc, f"the model name '{name}' must be "
                           "snake_case (lower-case letters and digits in words joined "
                           "by single underscores, not a C++ keyword): it names the "
                           "generated files and the C++ class")]
    return []


def model_name(path: str) -> str | None:
    """The name on the file's `model` line, checked as `load_model` checks it, or None for
    a part (a file without one, which models import). Reads this file only: its imports,
    meshes and tables are not opened. Raises DagError when it does not parse or the name is
    not a valid model name."""
    f = parse_file(os.path.normpath(path))
    if f.model is None:
        return None
    errors = _model_name_errors(f.model)
    if errors:
        raise DagError(errors)
    return f.model.name


def load_model(path: str) -> ir.Model:
    """Parse, check and elaborate a model; raises DagError with every problem found."""
    # The elaborator allocates millions of small objects that live until the end: the
    # cyclic garbage collector would rescan them over and over for nothing.
    enabled = gc.isenabled()
    gc.disable()
    try:
        return _load_model(path)
    finally:
        if enabled:
            gc.enable()


def _load_model(path: str) -> ir.Model:
    path = os.path.normpath(path)
    stmts: list = []
    errors: list = []
    main = _flatten(path, (), {path}, [path], stmts, errors, is_main=True)
    if main.model is None:
        errors.insert(0, Diagnostic(Location(path, 1, 1), "a model file starts with "
                                                          "'model NAME;'"))
        raise DagError(errors)
    errors.extend(_model_name_errors(main.model))
    el = Elaborator(path)
    el.inputs.append(path)
    for st in stmts:
        if st.loc.file != path and st.loc.file not in el.inputs:
            el.inputs.append(st.loc.file)
    el.errors.extend(errors)
    el.run(stmts)
    return el.finish(main.model.name)
