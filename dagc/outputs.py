"""Output files named on dagc's command line, written as every program of the project
writes them (spec/cli.md, "Output files"; the C++ programs' dag/output_file.h):

- `-` is standard output;
- a regular file, or a path that does not exist yet, is written under a temporary name
  beside it (`.NAME.partPID.N.EXT`) and renamed over it when whole, so a failed or
  interrupted run leaves the old file, or nothing, behind;
- anything else that exists (a character device such as /dev/null, a FIFO) is written in
  place: a rename would replace the node itself;
- a symlink is followed and its target written as above (the link stays);
- the path is checked before the work (`check`): a missing directory, a directory, or a
  place that may not be written is an OutputError at once.
"""

from __future__ import annotations

import contextlib
import itertools
import os
import stat
import sys

_serial = itertools.count()


class OutputError(Exception):
    """One line that names the output and what is wrong with it."""


def _cannot(path: str, e: OSError | str) -> OutputError:
    why = e if isinstance(e, str) else (e.strerror or str(e))
    return OutputError(f"cannot write {path}: {why}")


class Target:
    """Where `path` is written: `stdout`, `in_place` (the resolved path) or renamed over
    `target` from `temp`."""

    def __init__(self, path: str):
        self.path = path
        self.stdout = path == "-"
        self.in_place = False
        self.target = path
        self.temp = None
        self.mode = None
        if self.stdout:
            return
        if not path:
            raise OutputError("an output needs a file name")
        target = path
        for _ in range(40):
            try:
                st = os.lstat(target)
            except FileNotFoundError:
                break
            except OSError as e:
                raise _cannot(path, e) from None
            if stat.S_ISLNK(st.st_mode):
                link = os.readlink(target)
                target = link if os.path.isabs(link) else os.path.join(
                    os.path.dirname(target), link)
                continue
            if stat.S_ISDIR(st.st_mode):
                raise _cannot(path, "Is a directory")
            if not stat.S_ISREG(st.st_mode):
                if not os.access(target, os.W_OK):
                    raise _cannot(path, "Permission denied")
                self.in_place = True
                self.target = target
                return
            if not os.access(target, os.W_OK):
                raise _cannot(path, "Permission denied")
            self.mode = stat.S_IMODE(st.st_mode)
            break
        else:
            raise _cannot(path, "Too many levels of symbolic links")
        self.target = target
        d = os.path.dirname(target) or "."
        if not os.path.isdir(d):
            raise OutputError(f"cannot write {path}: no directory {d}")
        if not os.access(d, os.W_OK | os.X_OK):
            raise OutputError(f"cannot write {path}: the directory {d} may not be written")
        name = os.path.basename(target)
        ext = os.path.splitext(name)[1]
        self.temp = os.path.join(d, f".{name}.part{os.getpid()}.{next(_serial)}{ext}")


def check(path: str | None) -> Target | None:
    """The output `path` resolved and checked (None for None); raises OutputError."""
    return None if path is None else Target(path)


@contextlib.contextmanager
def output_path(path: str | Target):
    """A path for a program that writes the file by name (Graphviz): the temporary or, in
    place, the target; committed when the block ends without an exception."""
    t = path if isinstance(path, Target) else Target(path)
    if t.stdout:
        raise OutputError("this output cannot go to standard output")
    if t.in_place:
        yield t.target
        return
    try:
        yield t.temp
        if t.mode is not None:
            os.chmod(t.temp, t.mode)
        os.replace(t.temp, t.target)
    except OSError as e:
        raise _cannot(t.path, e) from None
    finally:
        with contextlib.suppress(FileNotFoundError):
            os.remove(t.temp)


@contextlib.contextmanager
def output_file(path: str | Target, binary: bool = False):
    """A file object for `path`, committed when the block ends without an exception."""
    t = path if isinstance(path, Target) else Target(path)
    if t.stdout:
        f = sys.stdout.buffer if binary else sys.stdout
        yield f
        f.flush()
        return
    kw = {} if binary else {"encoding": "utf-8", "newline": "\n"}
    mode = "wb" if binary else "w"
    if t.in_place:
        try:
            f = open(t.target, mode, **kw)
        except OSError as e:
            raise _cannot(t.path, e) from None
        try:
            with f:
                yield f
        except OSError as e:
            raise _cannot(t.path, e) from None
        return
    try:
        with output_path(t) as tmp:
            with open(tmp, mode, **kw) as f:
                yield f
    except OSError as e:
        raise _cannot(t.path, e) from None


def write_output(path: str | Target, data: str | bytes) -> None:
    """The whole of `data` to `path`, as output_file writes it."""
    with output_file(path, binary=isinstance(data, bytes)) as f:
        f.write(data)
