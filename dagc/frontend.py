"""The front end as one call: a .dag file (and its imports and data) -> ir.Model."""

from __future__ import annotations

import os
import re

from . import ast, ir
from .diagnostics import DagError, Diagnostic, Location
from .parser import parse_file
from .sema import Elaborator

# The language's rule for model names; C++ makes its own names from them (the back end).
_MODEL_NAME = re.compile(r"[a-z][a-z0-9]*(_[a-z0-9]+)*")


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
    if not _MODEL_NAME.fullmatch(name):
        return [Diagnostic(model.name_loc, f"the model name '{name}' must be "
                           "snake_case (lower-case letters and digits in words joined "
                           "by single underscores): it names the generated files and, "
                           "in CamelCase, the C++ class")]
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
    path = os.path.normpath(path)
    stmts: list = []
    errors: list = []
    main = _flatten(path, (), {path}, [path], stmts, errors, is_main=True)
    if main.model is None:
        errors.insert(0, Diagnostic(Location(path, 1, 1), "a model file starts with "
                                                          "'model NAME;'"))
        raise DagError(errors)
    name = main.model.name
    errors.extend(_model_name_errors(main.model))
    inputs = [path]
    for st in stmts:
        if st.loc.file not in inputs:
            inputs.append(st.loc.file)
    el = Elaborator(path, inputs, errors)
    el.run(stmts)
    return el.finish(name)
