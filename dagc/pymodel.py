"""dagc as a Python library: a model as a fast numpy function with its Jacobian.

    face = dagc.load("models/face/face.dag")   # generate + compile once, cached by content
    p, J = face.evaluate(q)                     # (N, 3), (N, 3, P)

`load` runs the compiler's own entry points (dagc.frontend.load_model, then
dagc.backend.compile_model), builds the generated C++ and a small C ABI shim
(dagc/native/model_shim.cc) into a shared library with the system's C++ compiler,
and opens it with the native part (dagc._native, python/native.cc). `load_ir` reads
the IR JSON of `dagc ir` into the runtime's interpreted DAG. spec/python.md tells
the whole story.
"""

from __future__ import annotations

import contextlib
import fcntl
import hashlib
import io
import json
import os
import shlex
import shutil
import subprocess
import sys
import tempfile
import time
from dataclasses import dataclass
from typing import Optional

import numpy as np

from . import _native

__all__ = ["load", "load_ir", "Model", "Param", "Prepared", "CompileError", "cache_dir"]

NATIVE_DIR = os.path.join(os.path.dirname(os.path.abspath(__file__)), "native")


class CompileError(Exception):
    """A model that could not be loaded: the compiler's diagnostics (file:line:col:
    error: ..., the source line and a caret), or the C++ compiler's errors."""


# --------------------------------------------------------------------------------------
# The native part's argument helpers: called only when the fast checks in C++ fail, so
# their cost is that of an error or of a conversion (a list, an int array).

def _as_params(obj, what):
    """`obj` as a C-contiguous float64 array; ValueError for anything but real numbers."""
    a = np.asarray(obj)
    if a.dtype.kind not in "fiub" or a.dtype.kind == "b" and a.ndim == 0:
        raise ValueError(f"{what}: expected real numbers (float64), got an array of "
                         f"dtype {a.dtype}")
    return np.ascontiguousarray(a, dtype=np.float64)


def _explain_out(what, obj, shape):
    """Raise the ValueError that says what is wrong with output array `obj`."""
    shape = tuple(shape)
    if not isinstance(obj, np.ndarray):
        raise ValueError(f"{what}: expected a numpy array of shape {shape}, got "
                         f"{type(obj).__name__}")
    if obj.dtype != np.float64:
        raise ValueError(f"{what}: expected dtype float64, got {obj.dtype}")
    if obj.shape != shape:
        raise ValueError(f"{what}: expected shape {shape}, got {obj.shape}")
    if not obj.flags.c_contiguous:
        raise ValueError(f"{what}: expected a C-contiguous array (np.ascontiguousarray)")
    if not obj.flags.writeable:
        raise ValueError(f"{what}: the array is read-only")


_native.set_helpers(_as_params, _explain_out, np.empty)


# --------------------------------------------------------------------------------------
# The model.

@dataclass(frozen=True)
class Param:
    name: str            # "rot[2]": arrays expanded
    kind: str            # "static", "global" or "local"
    default: float
    lower: float         # -inf when unbounded
    upper: float         # +inf when unbounded
    description: str


class Prepared:
    """What a model computes from its static parameters alone (Model.prepare)."""

    __slots__ = ("_state", "model")

    def __init__(self, state, model):
        self._state = state
        self.model = model


class Model:
    """A loaded model: its description and its evaluation.

    Every evaluation takes q of shape (P,) or a batch Q of shape (B, P) (a batch runs on
    several threads; `threads=0` is one per core), releases the GIL while it runs,
    and writes into `out=(positions, jacobian)` when given (C-contiguous float64 arrays
    of exactly the result's shape; either may be None to allocate it)."""

    def __init__(self, native, source: str, compiled: bool):
        self._native = native
        self.name: str = native.name
        self.source = source
        self.compiled = compiled        # False: the interpreted DAG (load_ir)
        self.params = [Param(*p) for p in native.params]
        self.param_names = [p.name for p in self.params]
        self.num_params: int = native.num_params
        self.num_nodes: int = native.num_nodes
        self.node_names: list = native.node_names
        self.triangles: np.ndarray = native.triangles
        self.landmarks: dict = dict(native.landmarks)
        self.lods: dict = dict(native.lods)
        self.defaults = np.array([p.default for p in self.params], dtype=np.float64)
        self.lower = np.array([p.lower for p in self.params], dtype=np.float64)
        self.upper = np.array([p.upper for p in self.params], dtype=np.float64)
        self._pattern = None
        # The native methods themselves: no Python frame between the caller and C++.
        self.evaluate = native.evaluate
        self.evaluate_sparse_values = native.evaluate_sparse

    def __repr__(self) -> str:
        kind = "compiled" if self.compiled else "interpreted"
        return (f"<dagc.Model {self.name} ({kind}): {self.num_params} parameters, "
                f"{self.num_nodes} nodes>")

    def param_index(self, name: str) -> int:
        try:
            return self.param_names.index(name)
        except ValueError:
            from .settings import closest
            near = closest(name, self.param_names)
            hint = f"; did you mean '{near}'?" if near else ""
            raise KeyError(f"{self.name} has no parameter '{name}'{hint}") from None

    def params_of_kind(self, kind: str) -> np.ndarray:
        """Indices into q of the parameters of one kind."""
        return np.array([i for i, p in enumerate(self.params) if p.kind == kind], dtype=int)

    def _lod_index(self, lod) -> int:
        names = list(self.lods)
        if isinstance(lod, str):
            if lod not in self.lods:
                raise ValueError(f"{self.name} has no lod '{lod}' (lods: "
                                 f"{', '.join(names) or 'none'})")
            return names.index(lod)
        return int(lod)

    def evaluate_lod(self, lod, q, out=None, jacobian=True, threads=0):
        """Positions and Jacobian of a level of detail's nodes only (rows in
        `self.lods[lod]` order); `lod` is its name or index."""
        return self._native.evaluate_lod(self._lod_index(lod), q, out, jacobian, threads)

    @property
    def jacobian_pattern(self):
        """The structural non-zeros of the (3N, P) Jacobian: CSR (indptr, indices)."""
        if self._pattern is None:
            self._pattern = self._native.jacobian_pattern
        return self._pattern

    def jacobian_sparse(self, q, out=None):
        """The (3N, P) Jacobian at q as a scipy.sparse CSR matrix in the model's fixed
        pattern (positions are computed too: `evaluate_sparse_values(q)` gives both).
        Without SciPy: (values, indptr, indices)."""
        indptr, indices = self.jacobian_pattern
        _, values = self._native.evaluate_sparse(q, out)
        if values.ndim != 1:
            raise ValueError("jacobian_sparse: q must be one parameter vector, shape "
                             f"({self.num_params},)")
        try:
            from scipy import sparse
        except ImportError:
            return values, indptr, indices
        return sparse.csr_matrix((values, indices, indptr),
                                 shape=(3 * self.num_nodes, self.num_params))

    def prepare(self, q) -> Prepared:
        """The staged evaluation's first stage: reads only the static entries of q (the
        shape); then `evaluate_prepared(state, q)` computes the rest for each new pose
        and expression."""
        return Prepared(self._native.prepare(q), self)

    def evaluate_prepared(self, state: Prepared, q, out=None, jacobian=True, threads=0):
        """As `evaluate` for the static values `prepare` saw (q's static entries are
        not read)."""
        if not isinstance(state, Prepared):
            raise ValueError("evaluate_prepared: state must come from Model.prepare, got "
                             f"{type(state).__name__}")
        if state.model is not self:
            raise ValueError(f"evaluate_prepared: the state was prepared by another model "
                             f"({state.model.name})")
        return self._native.evaluate_prepared(state._state, q, out, jacobian, threads)

    def time_evaluate(self, q, repeats: int = 1000) -> float:
        """Seconds per C++ Evaluate (with the Jacobian) alone, no Python in the loop: what
        the Python call costs beyond it is evaluate's time less this."""
        return self._native.time_evaluate(q, repeats)


# --------------------------------------------------------------------------------------
# The cache: <cache>/<name>-<key>/ holds the generated code, the library and meta.json;
# <cache>/manifests/<key of the main file>.json lists the inputs (the model's imports,
# meshes, tables) and their hashes at the time it was built, so that a cached load
# reads and hashes the files but runs no compiler.

def cache_dir() -> str:
    """$DAGC_CACHE_DIR, else $XDG_CACHE_HOME/dagc, else ~/.cache/dagc."""
    d = os.environ.get("DAGC_CACHE_DIR")
    if d:
        return d
    base = os.environ.get("XDG_CACHE_HOME") or os.path.join(os.path.expanduser("~"), ".cache")
    return os.path.join(base, "dagc")


def _sha(data: bytes) -> str:
    return hashlib.sha256(data).hexdigest()


def _file_sha(path: str) -> Optional[str]:
    try:
        with open(path, "rb") as f:
            return _sha(f.read())
    except OSError:
        return None


_FINGERPRINT = None


def dagc_files() -> list:
    """dagc's files that can change a model's library: the sources and templates that
    `dagc compile --depfile` lists (dagc.cli.dagc_sources: .py, .lark, .jinja; walked
    here again, so that a cached load need not import the compiler) and the shim."""
    root = os.path.dirname(os.path.abspath(__file__))
    out = []
    for dirpath, dirnames, filenames in os.walk(root):
        dirnames[:] = sorted(d for d in dirnames if d != "__pycache__")
        out.extend(os.path.join(dirpath, f) for f in sorted(filenames)
                   if f.endswith((".py", ".lark", ".jinja", ".h", ".cc")))
    return out


def _dagc_fingerprint() -> str:
    """dagc's version, finer than its number: the content of dagc_files() and of the
    native part. (importlib.metadata would cost a cached load 150 ms to import.)"""
    global _FINGERPRINT
    if _FINGERPRINT is None:
        root = os.path.dirname(os.path.abspath(__file__))
        h = hashlib.sha256(f"abi {_native.ABI_VERSION}\0".encode())
        for path in dagc_files() + [_native.__file__]:
            h.update(os.path.relpath(path, root).encode())
            h.update(b"\0" + (_file_sha(path) or "").encode() + b"\0")
        _FINGERPRINT = h.hexdigest()
    return _FINGERPRINT


def _cxx_command(cxx: Optional[str], cxxflags: Optional[list]) -> list:
    cxx = cxx or os.environ.get("CXX") or "g++"
    if cxxflags is None:
        cxxflags = ["-O2", "-march=native"]
    return shlex.split(cxx) + ["-std=c++17", "-DNDEBUG", *cxxflags, "-fPIC", "-shared",
                               "-fvisibility=hidden"]


def _toolchain_key(command: list) -> str:
    """The compile command, and with -march=native the processor it builds for."""
    key = " ".join(command)
    if any(f.startswith(("-march=native", "-mtune=native")) for f in command):
        with contextlib.suppress(OSError), open("/proc/cpuinfo", encoding="utf-8") as f:
            for line in f:
                if line.startswith(("flags", "model name")):
                    key += "\n" + line.strip()
    return key


def _recursion_error(path: str) -> CompileError:
    # The dagc command raises the limit to 20,000 for the whole process; a library
    # leaves the process's switches (the limit, the GC, warnings) to its caller
    # (tests/dagc/test_cli.py holds every module but cli.py to that).
    return CompileError(f"{path}: error: the model's expressions nest deeper than "
                        f"Python's recursion limit ({sys.getrecursionlimit()}): raise it "
                        "with sys.setrecursionlimit (the dagc command sets 20000)")


def _front_end(path: str):
    from .diagnostics import DagError, SOURCES
    from .frontend import load_model
    try:
        return load_model(path)
    except DagError as e:
        raise CompileError(e.render(SOURCES)) from None
    except RecursionError:
        raise _recursion_error(path) from None


def _build(model, path: str, out_dir: str, command: list, log) -> tuple:
    """Generate the C++ of `model` into out_dir and build its library; returns the
    library's file name and the seconds of generation and of the C++ compile."""
    from . import backend
    from .backend.names import camel_case, generated_files
    t0 = time.perf_counter()
    try:
        backend.compile_model(model, out_dir)
    except backend.EmitError as e:
        raise CompileError(f"{path}: error: {e}") from None
    except RecursionError:
        raise _recursion_error(path) from None
    t1 = time.perf_counter()
    header, source = generated_files(model.name)
    lib = f"lib{model.name}.so"
    cmd = command + [f'-DDAGC_MODEL_HEADER="{header}"',
                     f"-DDAGC_MODEL_STRUCT=dag_models::{camel_case(model.name)}",
                     f"-I{out_dir}", f"-I{NATIVE_DIR}",
                     os.path.join(NATIVE_DIR, "model_shim.cc"), os.path.join(out_dir, source),
                     "-o", os.path.join(out_dir, lib)]
    log(f"dagc.load: {' '.join(shlex.quote(c) for c in cmd)}")
    try:
        r = subprocess.run(cmd, capture_output=True, text=True)
    except OSError as e:
        raise CompileError(f"{path}: cannot run the C++ compiler {cmd[0]}: {e.strerror} "
                           "(set CXX, or pass cxx=)") from None
    if r.returncode != 0:
        raise CompileError(f"{path}: the C++ compiler failed on the generated code "
                           f"(exit {r.returncode}):\n{r.stderr.strip()}")
    return lib, t1 - t0, time.perf_counter() - t1


def load(path, *, cache: Optional[str] = None, cxx: Optional[str] = None,
         cxxflags: Optional[list] = None, verbose: bool = False) -> Model:
    """A .dag model, compiled: generated and built on first use, then taken from the
    cache while the model, its data files and dagc are the same. (A `lib<model>.so`
    built by CMake's dagc_add_model(... PYTHON) is opened as it is.)

    cache: the cache folder (default `cache_dir()`); cxx, cxxflags: the C++ compiler
    (default $CXX or g++) and its flags (default -O2 -march=native); verbose: say what
    is done on stderr. Raises CompileError with the compiler's diagnostics."""
    log = (lambda s: print(s, file=sys.stderr)) if verbose else (lambda s: None)
    path = os.fspath(path)
    if path.endswith(".so"):
        # A library of dagc_add_model(... PYTHON): opened as it is (the generated code
        # carries no descriptions of the parameters).
        if not os.path.isfile(path):
            raise CompileError(f"{path}: error: no such library")
        return Model(_native.load_library(os.path.abspath(path), []), path, compiled=True)
    main = os.path.abspath(path)
    main_sha = _file_sha(main)
    if main_sha is None:
        raise CompileError(f"{path}: error: cannot read the file")
    command = _cxx_command(cxx, cxxflags)
    root = cache or cache_dir()
    key = _sha("\n".join([_dagc_fingerprint(), _toolchain_key(command), main_sha]).encode())
    manifest = os.path.join(root, "manifests", key[:32] + ".json")
    base = os.path.dirname(main)

    entry = _cached_entry(root, manifest, base)
    if entry is not None:
        log(f"dagc.load: {path}: cached ({entry})")
        return _open(entry, path)

    t0 = time.perf_counter()
    model = _front_end(path)
    t1 = time.perf_counter()
    inputs = []
    for p in model.inputs:
        a = os.path.abspath(p)
        inputs.append([os.path.relpath(a, base), _file_sha(a)])
    entry_key = _sha(json.dumps([key, inputs]).encode())[:20]
    final = os.path.join(root, f"{model.name}-{entry_key}")
    os.makedirs(root, exist_ok=True)
    # One build of an entry at a time: a second process loading the same model waits
    # for the first one's library instead of compiling it again.
    with open(os.path.join(root, f".{model.name}-{entry_key}.lock"), "w") as lock:
        fcntl.flock(lock, fcntl.LOCK_EX)
        if not os.path.isdir(final):
            _build_entry(model, path, final, root, command, inputs, t0, t1, log)
    os.makedirs(os.path.dirname(manifest), exist_ok=True)
    fd, tmp_manifest = tempfile.mkstemp(dir=os.path.dirname(manifest), suffix=".tmp")
    with os.fdopen(fd, "w", encoding="utf-8") as f:
        json.dump({"entry": os.path.basename(final), "inputs": inputs}, f)
    os.replace(tmp_manifest, manifest)
    return _open(final, path)


def _build_entry(model, path, final, root, command, inputs, t0, t1, log) -> None:
    """Build the cache entry `final` in a temporary folder, then rename it into place."""
    tmp = tempfile.mkdtemp(prefix=f".{model.name}-", dir=root)
    try:
        lib, t_gen, t_cxx = _build(model, path, tmp, command, log)
        meta = {"model": model.name, "source": path, "library": lib,
                "descriptions": [p.description for p in model.params],
                "inputs": inputs,
                "seconds": {"front_end": round(t1 - t0, 3), "generate": round(t_gen, 3),
                            "cxx": round(t_cxx, 3)}}
        with open(os.path.join(tmp, "meta.json"), "w", encoding="utf-8") as f:
            json.dump(meta, f, indent=1)
        try:
            os.rename(tmp, final)       # whole, or (another process was first) not
        except OSError:
            if not os.path.isdir(final):
                raise
    finally:
        shutil.rmtree(tmp, ignore_errors=True)
    log(f"dagc.load: {path}: built in {time.perf_counter() - t0:.2f} s "
        f"(front end {t1 - t0:.2f} s, generate {t_gen:.2f} s, C++ {t_cxx:.2f} s)")


def _cached_entry(root: str, manifest: str, base: str) -> Optional[str]:
    try:
        with open(manifest, encoding="utf-8") as f:
            m = json.load(f)
    except (OSError, ValueError):
        return None
    for rel, sha in m.get("inputs", []):
        if _file_sha(os.path.join(base, rel)) != sha:
            return None
    entry = os.path.join(root, m.get("entry", ""))
    return entry if os.path.isfile(os.path.join(entry, "meta.json")) else None


def _open(entry: str, path: str) -> Model:
    with open(os.path.join(entry, "meta.json"), encoding="utf-8") as f:
        meta = json.load(f)
    native = _native.load_library(os.path.join(entry, meta["library"]), meta["descriptions"])
    return Model(native, path, compiled=True)


def load_ir(path) -> Model:
    """The runtime's interpreted DAG (runtime/include/dag/interpreted_model.h) of an IR
    file written by `dagc ir` — or of a .dag file, through the front end — for models
    that change at run time: no C++ compile, slower evaluation (one at a time)."""
    path = os.fspath(path)
    if path.endswith(".dag"):
        model = _front_end(path)
        buf = io.StringIO()
        model.write_json(buf)
        text = buf.getvalue()
    else:
        try:
            with open(path, encoding="utf-8") as f:
                text = f.read()
        except OSError as e:
            raise CompileError(f"{path}: error: {e.strerror}") from None
    return Model(_native.load_ir_text(text, path), path, compiled=False)
