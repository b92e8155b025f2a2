"""Readers of the data files a model loads: OBJ meshes and CSV weight/landmark tables.

Problems are reported as diagnostics located in the data file itself (path, line, what is
wrong), with a note pointing at the .dag statement that loaded it.
"""

from __future__ import annotations

import csv
import difflib
import io
import math
from dataclasses import dataclass

from .diagnostics import DagError, Diagnostic, Location, Note, read_text


@dataclass
class Mesh:
    path: str
    vertices: list[tuple[float, float, float]]
    polygons: list[tuple[int, ...]]       # 0-based vertex indices
    polygon_lines: list[int]


def _bad(path: str, line: int, message: str, at: Location) -> DagError:
    return DagError(Diagnostic(Location(path, line, 1), message, [Note(at, "loaded here")]))


def _number(text: str, path: str, line: int, what: str, at: Location) -> float:
    try:
        v = float(text)
    except ValueError:
        raise _bad(path, line, f"{what} '{text}' is not a number", at) from None
    if not math.isfinite(v):
        raise _bad(path, line, f"{what} '{text}' is not finite", at)
    return v


def read_obj(path: str, at: Location) -> Mesh:
    text = read_text(path, at)
    vertices: list[tuple[float, float, float]] = []
    polygons: list[tuple[int, ...]] = []
    lines: list[int] = []
    pending: list[tuple[int, list[str]]] = []
    for lineno, raw in enumerate(text.splitlines(), 1):
        line = raw.split("#", 1)[0].strip()
        if not line:
            continue
        parts = line.split()
        if parts[0] == "v":
            if len(parts) < 4:
                raise _bad(path, lineno, "a vertex needs three coordinates ('v x y z')", at)
            try:
                x, y, z = float(parts[1]), float(parts[2]), float(parts[3])
                ok = math.isfinite(x) and math.isfinite(y) and math.isfinite(z)
            except ValueError:
                ok = False
            if not ok:       # the slow path finds the culprit for the message
                for p in parts[1:4]:
                    _number(p, path, lineno, "coordinate", at)
            vertices.append((x, y, z))
        elif parts[0] == "f":
            pending.append((lineno, parts[1:]))
    if not vertices:
        raise DagError(Diagnostic(at, f"the mesh '{path}' is empty: it has no 'v' lines"))
    n = len(vertices)
    for lineno, refs in pending:
        if len(refs) < 3:
            raise _bad(path, lineno, "a face needs at least three vertices", at)
        poly = []
        for r in refs:
            head = r.split("/", 1)[0]
            try:
                k = int(head)
            except ValueError:
                raise _bad(path, lineno, f"face vertex '{r}' is not an index", at) from None
            if k == 0 or k > n or k < -n:
                raise _bad(path, lineno, f"face vertex {k} is out of range (the mesh has {n} "
                                         "vertices, numbered from 1)", at)
            poly.append(k - 1 if k > 0 else n + k)
        if len(set(poly)) != len(poly):
            raise _bad(path, lineno, "a face uses the same vertex twice", at)
        polygons.append(tuple(poly))
        lines.append(lineno)
    return Mesh(path, vertices, polygons, lines)


@dataclass
class Table:
    path: str
    header: list[str]
    rows: list[tuple[int, list[str]]]      # (line, cells)


def read_csv(path: str, at: Location) -> Table:
    text = read_text(path, at)
    reader = csv.reader(io.StringIO(text))
    rows = []
    header = None
    try:
        for cells in reader:
            lineno = reader.line_num
            if not cells or all(not c.strip() for c in cells):
                continue
            cells = [c.strip() for c in cells]
            if header is None:
                header = cells
                continue
            rows.append((lineno, cells))
    except csv.Error as exc:
        raise _bad(path, reader.line_num, f"malformed CSV: {exc}", at) from None
    if header is None:
        raise DagError(Diagnostic(at, f"the table '{path}' is empty: it has no header row"))
    return Table(path, header, rows)


def _column(table: Table, name: str, at: Location, col_loc: Location) -> int:
    if name not in table.header:
        close = difflib.get_close_matches(name, table.header, n=1)
        if close:
            hint = f"; did you mean '{close[0]}'?"
        elif len(table.header) <= 12:
            hint = f" (its columns: {', '.join(repr(h) for h in table.header)})"
        else:
            hint = f" (it has {len(table.header)} columns: {table.header[0]!r} ... " \
                   f"{table.header[-1]!r})"
        raise DagError(Diagnostic(col_loc, f"'{table.path}' has no column '{name}'{hint}"))
    return table.header.index(name)


def _row_index(table: Table, cells: list[str], ii: int, lineno: int, at: Location) -> int:
    """The node index of one row, after checking the row has the header's width."""
    if len(cells) != len(table.header):
        raise _bad(table.path, lineno, f"this row has {len(cells)} cells, the header "
                                       f"{len(table.header)}", at)
    idx = _number(cells[ii], table.path, lineno, "index", at)
    if idx != int(idx) or idx < 0:
        raise _bad(table.path, lineno, f"index '{cells[ii]}' is not a whole number >= 0", at)
    return int(idx)


def read_weights(path: str, column: str, at: Location, col_loc: Location) -> dict[int, float]:
    """index -> weight for the non-zero cells of one column."""
    table = read_csv(path, at)
    ii = _column(table, "index", at, at)
    ci = _column(table, column, at, col_loc)
    out: dict[int, float] = {}
    first_line: dict[int, int] = {}
    for lineno, cells in table.rows:
        idx = _row_index(table, cells, ii, lineno, at)
        if idx in first_line:
            raise _bad(path, lineno, f"index {idx} appears twice (first on line "
                                     f"{first_line[idx]})", at)
        first_line[idx] = lineno
        cell = cells[ci]
        if cell == "":
            continue
        w = _number(cell, path, lineno, "weight", at)
        if w != 0.0:
            out[idx] = w
    if not table.rows:
        raise DagError(Diagnostic(at, f"the table '{path}' is empty: it has no rows"))
    return dict(sorted(out.items()))


def read_landmarks(path: str, at: Location) -> list[tuple[str, int, int]]:
    """(name, index, line) rows of a `name,index` table."""
    table = read_csv(path, at)
    ni = _column(table, "name", at, at)
    ii = _column(table, "index", at, at)
    out = []
    for lineno, cells in table.rows:
        out.append((cells[ni], _row_index(table, cells, ii, lineno, at), lineno))
    if not out:
        raise DagError(Diagnostic(at, f"the table '{path}' is empty: it has no rows"))
    return out
