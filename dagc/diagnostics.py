"""Source locations and the one error type of dagc.

Every problem dagc finds in its input is a Diagnostic: file, line, column, message, and
optional notes (other places: the first definition, the import chain). They render as

    model.dag:5:1: error: 'a' is already defined
    a = a + s * (1, 0, 0);
    ^
    model.dag:4:1: note: first defined here
"""

from __future__ import annotations

import os
from dataclasses import dataclass, field
from typing import Optional


@dataclass(frozen=True)
class Location:
    file: str
    line: int
    col: int
    end_line: int = 0
    end_col: int = 0
    # The chain of imports that brought `file` in: ((importing file, line, col), ...),
    # innermost first.
    chain: tuple = ()

    def __str__(self) -> str:
        # A whole file (one that cannot be read) has no line: `model.dag: error: ...`.
        if self.line <= 0:
            return self.file
        return f"{self.file}:{self.line}:{self.col}"


NOWHERE = Location("<unknown>", 0, 0)


@dataclass
class Note:
    loc: Location
    message: str


@dataclass
class Diagnostic:
    loc: Location
    message: str
    notes: list[Note] = field(default_factory=list)
    severity: str = "error"         # or "warning": reported, never failing the command

    def render(self, sources: "SourceCache") -> str:
        out = []
        for imp in reversed(self.loc.chain):
            f, l, c = imp
            out.append(f"{f}:{l}:{c}: note: in the file imported from here")
        out.append(f"{self.loc}: {self.severity}: {self.message}")
        out.extend(sources.excerpt(self.loc))
        for n in self.notes:
            out.append(f"{n.loc}: note: {n.message}")
            out.extend(sources.excerpt(n.loc))
        return "\n".join(out)


class DagError(Exception):
    """One or more diagnostics; raised by the front end, caught by the CLI."""

    def __init__(self, diagnostics):
        if isinstance(diagnostics, Diagnostic):
            diagnostics = [diagnostics]
        self.diagnostics: list[Diagnostic] = list(diagnostics)
        super().__init__("\n".join(f"{d.loc}: error: {d.message}" for d in self.diagnostics))

    def render(self, sources: Optional["SourceCache"] = None) -> str:
        sources = sources or SOURCES
        return "\n".join(d.render(sources) for d in self.diagnostics)


def read_text(path: str, at: Location) -> str:
    """The text of a file dagc reads (a .dag, a mesh, a table); DagError at `at` (where the
    file is named, or the file itself) when it cannot be read, saying why in words."""
    try:
        with open(path, encoding="utf-8") as f:
            return f.read()
    except FileNotFoundError:
        reason = "no such file"
    except IsADirectoryError:
        reason = "it is a directory"
    except UnicodeDecodeError:
        reason = "it is not UTF-8 text"
    except OSError as exc:
        reason = exc.strerror or str(exc)
    raise DagError(Diagnostic(at, f"cannot read '{path}': {reason}"))


def error(loc: Location, message: str, *notes: Note) -> DagError:
    return DagError(Diagnostic(loc, message, list(notes)))


# Warnings found so far: the front end adds them (warn), the CLI prints and clears them
# (take_warnings). A warning never stops the compile.
WARNINGS: list[Diagnostic] = []


def warn(loc: Location, message: str) -> None:
    d = Diagnostic(loc, message, severity="warning")
    if not any(w.loc == loc and w.message == message for w in WARNINGS):
        WARNINGS.append(d)


def take_warnings() -> list[Diagnostic]:
    out = list(WARNINGS)
    WARNINGS.clear()
    return out


class SourceCache:
    """Text of every file read, to quote source lines under diagnostics."""

    def __init__(self):
        self.texts: dict[str, str] = {}

    def add(self, path: str, text: str) -> None:
        self.texts[path] = text

    def line(self, path: str, line: int) -> Optional[str]:
        text = self.texts.get(path)
        if text is None:
            try:
                with open(path, encoding="utf-8", errors="replace") as f:
                    text = f.read()
            except OSError:
                return None
            self.texts[path] = text
        lines = text.splitlines()
        if 1 <= line <= len(lines):
            return lines[line - 1]
        return None

    def excerpt(self, loc: Location) -> list[str]:
        if loc.line <= 0:
            return []
        src = self.line(loc.file, loc.line)
        if src is None:
            return []
        src = src.replace("\t", " ")
        col = max(1, loc.col)
        width = 1
        if loc.end_line == loc.line and loc.end_col > loc.col:
            width = loc.end_col - loc.col
        width = max(1, min(width, len(src) - col + 1))
        return [src, " " * (col - 1) + "^" + "~" * (width - 1)]


SOURCES = SourceCache()


def display_path(path: str) -> str:
    """A path as users wrote it: relative to the working directory when below it."""
    try:
        rel = os.path.relpath(path)
    except ValueError:
        return path
    return path if rel.startswith("..") and os.path.isabs(path) else rel
