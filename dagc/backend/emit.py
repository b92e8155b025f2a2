"""Emission: the kernels and tables of a program, handed to the jinja templates.

`generate` cuts every kernel the generated API needs out of the program (kernels.py, as
kernel IR), lays out the Prepared buffer, formats the tables and renders `MODEL.h.jinja`
and `MODEL.cc.jinja`. The templates only format: every number and name they print has
been made into C++ text here, by the printer (printer.py: the kernels) and by names.py,
so a model can never inject code. What the code needs (headers, helpers) is read from the
kernel IR and the model, never from the text.
"""

from __future__ import annotations

import os
from dataclasses import dataclass, field

import jinja2

from .. import ir
from . import kir, printer
from .kernels import (STACK_DOUBLES, Kernel, KernelBuilder, KernelSpec, OutputSets, SourceText,
                      Staging, Table, dense_jacobian_bytes)
from .printer import LINE, signature, wrap
from .names import (camel_case, cpp_comment, cpp_double, cpp_string, generated_files,
                    is_identifier, sanitize, valid_namespace)
from .program import LoopUnit, Options, Program, build_program
from .ssa import STAGE_STATIC

TEMPLATE_DIR = os.path.join(os.path.dirname(os.path.dirname(os.path.abspath(__file__))),
                            "templates")


class EmitError(ValueError):
    """A model or option that cannot become valid C++ (bad namespace, say)."""


def number_lines(values: list, fmt, indent: int = 4) -> list:
    """Comma-separated numbers packed into lines of at most 80 columns."""
    pad = " " * indent
    lines = []
    cur: list = []
    width = indent
    for v in values:
        s = fmt(v) + ","
        if cur and width + 1 + len(s) > LINE:
            lines.append(pad + " ".join(cur))
            cur, width = [s], indent + len(s)
        else:
            width += len(s) + (1 if cur else 0)
            cur.append(s)
    if cur:
        lines.append(pad + " ".join(cur))
    return lines


def _fmt(ctype: str):
    if ctype == "double":
        return cpp_double
    return (lambda v: str(int(v))) if ctype == "int" else str


def table_text(t: Table) -> str:
    """The definition of a constant table, one iteration per line."""
    fmt = _fmt(t.ctype)
    rows = t.rows
    if rows and isinstance(rows[0], list):
        body = ["    {" + ", ".join(fmt(x) for x in r) + "}," for r in rows]
        decl = f"constexpr {t.ctype} {t.name}[{len(rows)}][{len(rows[0])}] = {{"
    else:
        body = number_lines(rows, fmt)
        const = " const" if t.ctype.endswith("*") else ""
        decl = f"constexpr {t.ctype}{const} {t.name}[{len(rows)}] = {{"
    head = [f"// {t.comment}"] if t.comment else []
    return "\n".join(head + [decl] + body + ["};"])


@dataclass
class Array:
    """A static member array of the generated struct."""
    decl: str               # type and name with [] (header)
    defn: str               # definition head (cc), with the bound
    lines: list             # initializer lines (already indented)
    comment: str = ""


@dataclass
class Generated:
    files: dict                          # file name -> text
    stats: dict = field(default_factory=dict)
    reports: list = field(default_factory=list)


def _env() -> jinja2.Environment:
    env = jinja2.Environment(
        loader=jinja2.FileSystemLoader(TEMPLATE_DIR),
        undefined=jinja2.StrictUndefined,
        trim_blocks=True,
        lstrip_blocks=True,
        keep_trailing_newline=True,
        autoescape=False,
    )
    env.filters["wrap"] = wrap
    env.filters["comment"] = cpp_comment   # a second guard: comments stay comments
    env.globals["signature"] = signature
    return env


def _member_array(struct: str, ctype: str, name: str, values: list, count: int,
                  empty: str, dims: str = "") -> Array:
    """`static const T name[]`; a bound of at least 1 so an empty array is valid C++.
    `values` are C++ texts (lists of texts for a 2-D array)."""
    n = max(count, 1)
    if not values:
        values = [empty]
    if dims:
        lines = ["    {" + ", ".join(v) + "}," for v in values]
    else:
        lines = number_lines(values, lambda x: x)
    return Array(f"{ctype} {name}[]{dims}", f"{ctype} {struct}::{name}[{n}]{dims}", lines)


# Evaluate without a Jacobian runs Prepare and EvaluatePrepared's positions when the
# Prepare costs at most 1 / PREPARE_SHARE of those and its buffer is on the stack
# (Emitter.build).
PREPARE_SHARE = 10


class Emitter:
    def __init__(self, model: ir.Model, namespace: str = "dag_models",
                 options: Options = Options()):
        if not valid_namespace(namespace):
            raise EmitError(f"namespace {namespace!r} is not a C++ namespace name")
        # The name makes the files' names and, in CamelCase, the struct's ('class' makes
        # class.h and Class): those are what must be valid.
        if not is_identifier(camel_case(model.name)) or \
                model.name != sanitize(model.name, 1000):
            raise EmitError(f"model name {model.name!r} is not a plain identifier")
        self.model = model
        self.namespace = namespace
        self.struct = camel_case(model.name)
        self.prog: Program = build_program(model, options)
        self.tables: dict = {}
        self.staging = Staging()
        self.source = SourceText(model)
        self.kernels: dict = {}
        self.reports = list(self.prog.reports)
        self.sets = OutputSets(self.prog)

    def kernel(self, spec: KernelSpec) -> Kernel:
        k = KernelBuilder(self.prog, spec, self.staging, self.tables, self.struct,
                          self.source, self.sets).build()
        self.kernels[spec.name] = k
        return k

    def build(self) -> None:
        m = self.model
        # With static parameters, Evaluate is Prepare into a local buffer followed by
        # EvaluatePrepared: one kernel with the Jacobian (dense or CSR, chosen at run time)
        # and one without. Without static parameters there is nothing to prepare and the
        # kernels compute everything.
        self.staged = any(p.kind == "static" for p in m.params)
        self.positions_prepared = False
        if self.staged:
            self.kernel(KernelSpec("EvaluatePreparedJacobian", "evaluate", True, sparse=True,
                                   comment="EvaluatePrepared (and Evaluate): positions and "
                                           "the Jacobian, dense or CSR."))
            self.kernel(KernelSpec("EvaluatePreparedPositions", "evaluate", False,
                                   comment="EvaluatePrepared with a null jacobian."))
            self.staging.frozen = True
            full = self.kernels["EvaluatePreparedJacobian"]
            pos = self.kernels["EvaluatePreparedPositions"]
            prep = self.kernel(KernelSpec("PrepareStatic", "prepare", True,
                                          comment="Prepare: everything that depends only on "
                                                  "static parameters."))
            # Without the Jacobian, Evaluate is a Prepare and EvaluatePrepared's positions
            # too when the Prepare is small beside them (at most a tenth: static derivatives
            # included) and its buffer fits on the stack; else a kernel of its own computes
            # the static parts again, without their derivatives, and the code has one more
            # copy of the positions.
            self._layout_prepared()
            self.positions_prepared = (prep.ops * PREPARE_SHARE <= pos.ops and
                                       self.prepared_size <= STACK_DOUBLES)
            if not self.positions_prepared:
                self.kernel(KernelSpec("EvaluatePositions", "all", False,
                                       comment="Evaluate with a null jacobian."))
        else:
            self.kernel(KernelSpec("EvaluateJacobian", "all", True, sparse=True,
                                   comment="Positions and the Jacobian, dense or CSR."))
            self.kernel(KernelSpec("EvaluatePositions", "all", False,
                                   comment="Positions only (Evaluate with a null jacobian)."))
            full = self.kernels["EvaluateJacobian"]
            pos = self.kernels["EvaluatePositions"]
            self._layout_prepared()
        none = Kernel(None, None, 0)
        prep = self.kernels.get("PrepareStatic", none)
        self.reports.append(("cull", "; ".join(
            f"{name}: {k.ops} operations" +
            "".join(f", {n} for lod {self.model.lods[s - 1].name}"
                    for s, n in enumerate(k.ops_by_set) if s)
            for name, k in self.kernels.items())))
        self.reports.append(("stage", (
            f"{len(self.staging.flat_slot)} shared and "
            f"{sum(len(s) for s in self.staging.loop_slots.values())} per-node static values "
            f"prepared; Prepare {prep.ops} operations, EvaluatePrepared {full.ops} "
            f"(Evaluate: both)")))
        uses, sched, created = full.distance
        how = ("each block in creation order (--schedule none)"
               if self.prog.options.schedule == "none" else
               "each block depth-first from its stores or in creation order, whichever is "
               "tighter")
        self.reports.append(("schedule", (
            f"{len(self.prog.units)} units in dependency and source order "
            f"({len(self.prog.loops)} loops); {how}: {sched / max(uses, 1):.1f} statements "
            f"from definition to use on average ({created / max(uses, 1):.1f} in creation "
            f"order)")))
        limit = self.prog.options.stream_bytes
        self.reports.append(("stores", (
            f"dense Jacobian {dense_jacobian_bytes(self.model) / 1e6:.1f} MB: " +
            ("written with non-temporal stores (over " if full.streams else
             "ordinary stores (streamed over ") +
            (f"{limit:,} bytes)" if limit >= 0 else "never streamed)"))))
        positions = self.kernels.get("EvaluatePositions")
        self.stats = {"ops_after": prep.ops + full.ops,
                      "ops_positions": positions.ops if positions else prep.ops + pos.ops,
                      "ops_prepare": prep.ops, "ops_prepared_evaluate": full.ops}

    def _layout_prepared(self) -> None:
        prog = self.prog
        if not self.staged:
            self.prep_consts, self.prepared_size = [], 0
            return
        static_scratch = any(min(prog.layouts[r].stages) <= STAGE_STATIC
                             for r in prog.materialized)
        cursor = prog.scratch_size if static_scratch else 0
        self.prep_consts = [("kPrepFlat", cursor)]
        cursor += len(self.staging.flat_slot)
        for u in prog.loops:
            slots = self.staging.loop_slots.get(u.id, {})
            if slots:
                self.prep_consts.append((f"kPrepLoop{u.id}", cursor))
                self.prep_consts.append((f"kPrepLoop{u.id}Stride", len(slots)))
                cursor += len(slots) * len(u.body.members)
        self.prepared_size = cursor

    def _prep_buffer(self) -> list:
        """The local Prepared buffer of Evaluate: on the stack, on the heap when large."""
        size = self.prepared_size
        if size == 0:
            return ["double prep[1];  // nothing is prepared"]
        if size <= STACK_DOUBLES:
            return ["double prep[kPreparedSize];"]
        return ["std::unique_ptr<double[]> prep_storage(new double[kPreparedSize]);",
                "double* const prep = prep_storage.get();"]

    # -- the context of the templates -----------------------------------------------
    def context(self) -> dict:
        m, prog, S = self.model, self.prog, self.struct
        P, N = m.num_params, len(m.outputs)
        cs, ci, cd = "const char* const", "const int", "const double"
        inf = float("inf")
        arrays = [
            _member_array(S, cs, "kParamNames", [cpp_string(p.name) for p in m.params], P,
                          "nullptr"),
            _member_array(S, cs, "kParamKinds", [cpp_string(p.kind) for p in m.params], P,
                          "nullptr"),
            _member_array(S, cd, "kDefaultParams", [cpp_double(p.default) for p in m.params],
                          P, "0.0"),
            _member_array(S, cd, "kParamLower",
                          [cpp_double(-inf if p.lo is None else p.lo) for p in m.params], P,
                          "0.0"),
            _member_array(S, cd, "kParamUpper",
                          [cpp_double(inf if p.hi is None else p.hi) for p in m.params], P,
                          "0.0"),
            _member_array(S, cs, "kNodeNames", [cpp_string(m.nodes[n].name) for n in m.outputs],
                          N, "nullptr"),
            _member_array(S, ci, "kTriangles", [[str(a) for a in t] for t in m.triangles],
                          len(m.triangles), ["0", "0", "0"], dims="[3]"),
            _member_array(S, cs, "kLandmarkNames", [cpp_string(l.name) for l in m.landmarks],
                          len(m.landmarks), "nullptr"),
            _member_array(S, ci, "kLandmarkNodes", [str(l.node) for l in m.landmarks],
                          len(m.landmarks), "0"),
            _member_array(S, cs, "kLodNames", [cpp_string(l.name) for l in m.lods],
                          len(m.lods), "nullptr"),
            _member_array(S, ci, "kLodSizes", [str(len(l.nodes)) for l in m.lods],
                          len(m.lods), "0"),
            _member_array(S, "const int* const", "kLodNodes",
                          [f"kLod{i}Nodes" for i in range(len(m.lods))], len(m.lods),
                          "nullptr"),
        ]
        row_start = [0]
        cols = []
        for rc in prog.row_cols:
            cols.extend(rc)
            row_start.append(len(cols))
        arrays.append(_member_array(S, ci, "kJacobianRowStart", [str(x) for x in row_start],
                                    len(row_start), "0"))
        arrays.append(_member_array(S, ci, "kJacobianCols", [str(c) for c in cols], len(cols),
                                    "0"))
        lod_tables = [Table(f"kLod{i}Nodes", "int", list(l.nodes) or [0],
                            f"lod {cpp_comment(l.name)}")
                      for i, l in enumerate(m.lods)]
        lod_funcs = []
        used = set()
        for i, l in enumerate(m.lods):
            fn = "EvaluateLod" + camel_case(l.name)
            if fn in used:
                fn = f"EvaluateLod{i}"
            used.add(fn)
            P = m.num_params
            dups = self.sets.dups[i + 1]
            pos_dups = [signature("  std::memcpy(", f"positions + {3 * b}, positions + "
                                                     f"{3 * a}, 3 * sizeof(double)", ";")
                        for a, b in dups]
            jac_dups = [signature("    std::memcpy(", f"jacobian + {3 * b * P}, jacobian + "
                                                       f"{3 * a * P}, "
                                                       f"3 * kNumParams * sizeof(double)",
                                  ";") for a, b in dups] if P else []
            lod_funcs.append({"index": i, "name": fn, "lod": cpp_comment(l.name),
                              "size": len(l.nodes), "set": OutputSets.name(i + 1),
                              "pos_dups": pos_dups, "jac_dups": jac_dups})
        kernels = [self.kernels[k] for k in self.kernels]
        # What the code uses, from the kernel IR and the API functions' own needs.
        uses = kir.features(k.function for k in kernels)
        stream = "stream" in uses
        includes = ["cassert"]          # the API's precondition checks
        if "cmath" in uses or any(p.lo is None or p.hi is None for p in m.params):
            includes.append("cmath")    # std::sin, ...; HUGE_VAL (also unbounded parameters)
        if stream:                      # the StreamPair helpers: std::uintptr_t, std::memcpy
            includes += ["cstdint", "cstring"]
        if "minmax" in uses:
            includes.append("algorithm")
        if "memset" in uses or any(f["pos_dups"] for f in lod_funcs):
            includes.append("cstring")  # std::memset, std::memcpy of repeated lod nodes
        if "heap" in uses or self.prepared_size > STACK_DOUBLES:
            includes.append("memory")   # std::unique_ptr of large local buffers
        params = []
        for i, p in enumerate(m.params):
            bounds = "" if p.lo is None and p.hi is None else \
                f" in [{cpp_double(p.lo) if p.lo is not None else '-inf'}, " \
                f"{cpp_double(p.hi) if p.hi is not None else 'inf'}]"
            desc = f"  {p.description}" if p.description else ""
            params.append(cpp_comment(f"q[{i}] {p.name}: {p.kind} = "
                                      f"{cpp_double(p.default)}{bounds}{desc}", 75))
        normal = len(m.outputs)
        ghosts = len(m.nodes) - normal
        guard = (self.namespace.replace("::", "_") + "_" + m.name + "_h_").upper()
        return {
            "model": m.name, "struct": S, "namespace": self.namespace, "guard": guard,
            "source": cpp_comment(self.source.main),
            "num_params": P, "num_nodes": N, "num_ghosts": ghosts,
            "num_triangles": len(m.triangles), "num_landmarks": len(m.landmarks),
            "num_lods": len(m.lods), "nnz": len(cols), "params": params,
            "arrays": arrays, "lod_tables": [table_text(t) for t in lod_tables],
            "tables": [table_text(self.tables[k]) for k in self.tables],
            "kernels": [printer.function(k.function) for k in kernels],
            "lod_funcs": lod_funcs,
            "prep_consts": self.prep_consts, "prepared_size": self.prepared_size,
            "prep_buffer": self._prep_buffer(),
            "prepared_large": _size_text(8 * self.prepared_size)
            if self.prepared_size > STACK_DOUBLES else "",
            "stats": self.stats, "loops": len(prog.loops), "staged": self.staged,
            "positions_prepared": self.positions_prepared,
            "multi": self.sets.multi, "includes": sorted(set(includes)),
            "scratch_size": prog.scratch_size,
            "stream": stream, "stream_mb": f"{dense_jacobian_bytes(m) / 1e6:.1f}",
            "stream_limit": f"{prog.options.stream_bytes:,}",
        }


def _size_text(nbytes: int) -> str:
    """A size for a comment: "16 KiB", "8.4 MiB".

    >>> _size_text(16384), _size_text(8800000)
    ('16 KiB', '8.4 MiB')
    """
    if nbytes < 1 << 20:
        return f"{nbytes / 1024:.0f} KiB"
    return f"{nbytes / (1 << 20):.1f} MiB"


def generate(model: ir.Model, namespace: str = "dag_models",
             options: Options = Options()) -> Generated:
    """The generated files of `model` ({name: text}), with the passes' reports."""
    em = Emitter(model, namespace, options)
    em.build()
    ctx = em.context()
    env = _env()
    header, source = generated_files(model.name)
    files = {
        header: env.get_template("MODEL.h.jinja").render(**ctx),
        source: env.get_template("MODEL.cc.jinja").render(**ctx),
    }
    return Generated(files, em.stats, em.reports)
