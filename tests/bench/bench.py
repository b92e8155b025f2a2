#!/usr/bin/env python3
"""The benchmark: dagc's generated code against the interpreted DAG, Ceres AutoDiff,
SymForce, CasADi, hand-written C++ and the store bound, on the same models and the
same parameter vectors. Run it through tests/bench/run (which prepares the venv); see
tests/bench/README.md.

Per model: dagc ir + dagc compile, the external generators, every C++ compile (one at a
time, each under an address-space cap and a time cap), then one harness process that
checks every evaluator against dagc's dense Evaluate and times it. Writes
OUT/results.json, OUT/results.md and OUT/time_per_node.png.
"""
import argparse
import datetime
import json
import math
import os
import platform
import random
import re
import resource
import shutil
import signal
import subprocess
import sys
import time

HERE = os.path.dirname(os.path.abspath(__file__))
ROOT = os.path.normpath(os.path.join(HERE, "..", ".."))


def bench_venv():
    """The benchmark's own venv (SymForce, CasADi, matplotlib; never .venv): in the user's
    cache, so that every clone of the checkout shares one install (tests/bench/run keeps
    it in step with tools/bench-requirements.txt); DAGC_BENCH_VENV chooses another."""
    cache = os.environ.get("XDG_CACHE_HOME") or os.path.join(os.path.expanduser("~"),
                                                             ".cache")
    return os.environ.get("DAGC_BENCH_VENV") or os.path.join(cache, "dagc", "bench-venv")
CPP = os.path.join(HERE, "cpp")
DAGC = os.path.join(ROOT, ".venv", "bin", "dagc")
PYTHON_PROJECT = os.path.join(ROOT, ".venv", "bin", "python")

ALL_MODELS = ["face", "grid", "hand", "others"]
ALL_TOOLS = ["dagc", "interpreted", "ceres_autodiff", "symforce", "casadi", "hand",
             "store_bound"]
SMOKE_TOOLS = ["dagc", "interpreted", "hand", "store_bound"]
EXTERNAL = ("symforce", "casadi")
DEFAULT_SIZES = [1000, 10000, 100000, 1000000]
MAX_REL_DIFF = 1e-9
# The paper's claim that ordering the computation topologically alone makes it 35-45 %
# faster is measured on every model up to this size (the face, the hand, grids to 100k):
# the interpreted DAG in a recorded topological order against its on-demand recursion,
# and dagc's code with and without its schedule pass (--schedule none).
ORDER_MAX_NODES = 100000

CXX = os.environ.get("CXX", "g++")
CC = os.environ.get("CC", "gcc")


def log(msg):
    print(f"[bench {time.strftime('%H:%M:%S')}] {msg}", flush=True)


# ---------------------------------------------------------------------------------
# Running one capped step
# ---------------------------------------------------------------------------------

def run_capped(cmd, time_cap, mem_cap_bytes, cwd=None, stdout_path=None, env=None):
    """Runs cmd (a list) alone in its own process group under RLIMIT_AS and a wall-clock
    cap. Returns {"status": ok|timeout|memory|error, "wall_s", "cpu_s", "maxrss_mb",
    "rc", "stderr"}; stdout goes to stdout_path when given."""
    def limit():
        os.setsid()
        if mem_cap_bytes:
            resource.setrlimit(resource.RLIMIT_AS, (mem_cap_bytes, mem_cap_bytes))

    out = open(stdout_path, "w") if stdout_path else subprocess.DEVNULL
    err_path = (stdout_path or os.path.join(cwd or ".", "step")) + ".stderr"
    err = open(err_path, "w")
    t0 = time.monotonic()
    proc = subprocess.Popen(cmd, cwd=cwd, stdout=out, stderr=err, preexec_fn=limit,
                            env=env)
    status = None
    rusage = None
    rc = None
    while True:
        pid, wstatus, ru = os.wait4(proc.pid, os.WNOHANG)
        if pid == proc.pid:
            rc = os.waitstatus_to_exitcode(wstatus)
            rusage = ru
            break
        if time.monotonic() - t0 > time_cap:
            try:
                os.killpg(proc.pid, signal.SIGKILL)
            except ProcessLookupError:
                pass
            _, wstatus, rusage = os.wait4(proc.pid, 0)
            rc = os.waitstatus_to_exitcode(wstatus)
            status = "timeout"
            break
        time.sleep(0.05)
    proc.returncode = rc
    wall = time.monotonic() - t0
    killed = status is not None
    if stdout_path:
        out.close()
    err.close()
    with open(err_path, errors="replace") as f:
        # notes go into the committed results: the checkout's paths relative to it
        stderr = f.read().replace(ROOT + os.sep, "")
    if status is None:
        if rc == 0:
            status = "ok"
        elif re.search(r"memory exhausted|Cannot allocate memory|MemoryError|bad_alloc|"
                       r"out of memory|std::length_error", stderr):
            status = "memory"
        else:
            status = "error"
    return {"status": status, "wall_s": wall,
            "cpu_s": rusage.ru_utime + rusage.ru_stime if rusage else None,
            # a killed step's compiler is not reaped by the driver: no peak then
            "maxrss_mb": rusage.ru_maxrss / 1024.0 if rusage and not killed else None,
            "rc": rc, "stderr": stderr[-3000:]}


def count_lines(paths):
    total = 0
    for p in paths:
        with open(p, "rb") as f:
            total += sum(1 for _ in f)
    return total


def count_bytes(paths):
    return sum(os.path.getsize(p) for p in paths)


# ---------------------------------------------------------------------------------
# Inputs
# ---------------------------------------------------------------------------------

def make_params(ir, count, seed):
    """`count` parameter vectors drawn within the bounds (fixed seed). The static
    parameters are drawn once and shared by all vectors: the tracking case, in which
    one person's shape is fixed and the pose and expressions move."""
    rng = random.Random(seed)
    params = ir["params"]

    def draw(p):
        lo, hi, d = p["lo"], p["hi"], p["default"]
        if lo is not None and hi is not None:
            return rng.uniform(lo, hi)
        return d + rng.uniform(-0.5, 0.5) * max(1.0, abs(d))

    statics = {i: draw(p) for i, p in enumerate(params) if p["kind"] == "static"}
    quats = [i for i, p in enumerate(params) if p["name"].startswith("rot[")]
    vectors = []
    while len(vectors) < count:
        q = [statics[i] if i in statics else draw(p) for i, p in enumerate(params)]
        if quats and math.sqrt(sum(q[i] ** 2 for i in quats)) < 0.3:
            continue  # a near-zero quaternion is no pose
        vectors.append(q)
    return vectors


def read_obj_vertices(path):
    rest = []
    with open(path) as f:
        for line in f:
            if line.startswith("v "):
                rest.append([float(x) for x in line.split()[1:4]])
    return rest


def read_weight_columns(path, columns, n):
    table = [[0.0] * len(columns) for _ in range(n)]
    with open(path) as f:
        header = f.readline().strip().split(",")
        idx = [header.index(c) for c in columns]
        for line in f:
            cells = line.rstrip("\n").split(",")
            i = int(cells[0])
            for k, c in enumerate(idx):
                if cells[c].strip():
                    table[i][k] = float(cells[c])
    return table


def write_hand_data(path, rest, weights):
    with open(path, "w") as f:
        f.write("// Written by tests/bench/bench.py from the model's OBJ and CSV files.\n")
        f.write('#include "hand_data.h"\nnamespace hand_data {\n')
        f.write(f"extern const int kNumNodes = {len(rest)};\n")
        f.write(f"extern const int kNumWeights = {len(weights[0])};\n")
        f.write("extern const double kRest[] = {\n")
        for p in rest:
            f.write(",".join(repr(x) for x in p) + ",\n")
        f.write("};\nextern const double kWeights[] = {\n")
        for w in weights:
            f.write(",".join(repr(x) for x in w) + ",\n")
        f.write("};\n}  // namespace hand_data\n")


# ---------------------------------------------------------------------------------
# One model
# ---------------------------------------------------------------------------------

class Bench:
    def __init__(self, args):
        self.args = args
        self.out = os.path.abspath(args.out)
        self.runs = []
        self.failed_at = {}  # tool -> size at which it exceeded a cap
        self.opt = args.opt.split()
        self.mem = int(args.mem_cap_gb * (1 << 30))
        self.venv_python = args.venv_python
        # Rows of one run are comparable; with --append, rows of earlier runs stay
        # beside them with their own run id, and ratios are only taken within a run.
        self.run_id = datetime.datetime.now().isoformat(timespec="seconds")

    def row(self, model, nodes, tool, variant, **kw):
        r = {"run": self.run_id, "model": model, "nodes": nodes, "tool": tool,
             "variant": variant,
             "generate_s": None, "lines": None, "compile_s": None,
             "eval_us_median": None, "eval_us_min": None, "eval_us_max": None,
             "max_rel_diff": None, "status": "ok",
             "time_cap_s": self.args.time_cap, "mem_cap_gb": self.args.mem_cap_gb}
        r.update(kw)
        self.runs.append(r)
        return r

    def compile(self, src, obj, defines=(), includes=(), opt=None, c=False):
        cmd = [CC if c else CXX] + ([] if c else ["-std=c++17"]) + (opt or self.opt)
        cmd += [f"-D{d}" for d in defines] + [f"-I{i}" for i in includes]
        cmd += ["-c", src, "-o", obj]
        return run_capped(cmd, self.args.time_cap, self.mem, cwd=os.path.dirname(obj))

    def run_model(self, model, dag_path, nodes_hint, kind):
        """kind: "face", "grid", "hand" or "other" (no hand-written code or Ceres
        functor)."""
        a = self.args
        tools = [t for t in a.tools if kind != "other" or t not in ("hand", "ceres_autodiff")]
        self.hand_frames_linked = False  # hand_frames.cc's object is in objs
        work = os.path.join(self.out, "work", model)
        shutil.rmtree(work, ignore_errors=True)
        os.makedirs(work)
        log(f"{model}: dagc ir")
        ir_path = os.path.join(work, model + ".json")
        ir_step = run_capped([DAGC, "ir", dag_path, "-o", ir_path], a.time_cap, self.mem,
                             cwd=work)
        if ir_step["status"] != "ok":
            self.row(model, nodes_hint, "dagc", "dense", status=ir_step["status"],
                     note="dagc ir: " + ir_step["stderr"][-400:])
            return
        with open(ir_path) as f:
            ir = json.load(f)
        nodes = len(ir["outputs"])
        P = len(ir["params"])
        qs = make_params(ir, a.vectors, a.seed)
        params_path = os.path.join(work, "params.txt")
        with open(params_path, "w") as f:
            for q in qs:
                f.write(" ".join(repr(x) for x in q) + "\n")

        log(f"{model}: {nodes} nodes, {P} params; dagc compile")
        order_study = a.order_study and (model in a.order_models if a.order_models
                                         else nodes <= a.order_max_nodes)
        objs = []
        info = {}
        support = [("harness.cc", [])]
        # dagc's code (and, for the order study, a second build without the schedule
        # pass, in its own namespace, linked into the same harness)
        builds = [("dagc", "dagc", "dag_models", [])]
        if order_study and "dagc" in tools:
            builds.append(("dagc/unscheduled", "dagc_unscheduled", "dag_unscheduled",
                           ["--schedule", "none"]))
        for key, sub, namespace, extra in builds:
            gen_dir = os.path.join(work, sub)
            step = run_capped([DAGC, "compile", dag_path, "-o", gen_dir, "--namespace",
                               namespace] + a.dagc_options.split() + extra,
                              a.time_cap, self.mem, cwd=work)
            variant = key.partition("/")[2] or "dense"
            if step["status"] != "ok":
                self.row(model, nodes, "dagc", variant, status=step["status"],
                         generate_s=step["wall_s"], note="dagc compile: " + step["stderr"][-400:])
                if key == "dagc":
                    return
                continue
            header = os.path.join(gen_dir, model + ".h")
            sources = sorted(os.path.join(gen_dir, f) for f in os.listdir(gen_dir)
                             if f.endswith((".h", ".cc")))
            with open(header) as f:
                htext = f.read()
            cls = re.search(r"^struct (\w+) \{", htext, re.M).group(1)
            staged = "EvaluatePrepared" in htext and "Prepare(" in htext
            info[key] = {"generate_s": step["wall_s"], "generate_cpu_s": step["cpu_s"],
                         "generate_maxrss_mb": step["maxrss_mb"],
                         "lines": count_lines(sources), "bytes": count_bytes(sources)}
            if extra:
                info[key]["note"] = "dagc compile " + " ".join(extra)
            compile_s = compile_cpu = 0.0
            peak = None
            failed = False
            for src in (s for s in sources if s.endswith(".cc")):
                log(f"{model}: compile {sub}/{os.path.basename(src)}")
                obj = os.path.join(work, sub + "_" + os.path.basename(src) + ".o")
                c = self.compile(src, obj, includes=[gen_dir])
                if c["status"] != "ok":
                    self.row(model, nodes, "dagc", variant, status=c["status"],
                             compile_s=c["wall_s"], compile_maxrss_mb=c["maxrss_mb"],
                             note="compile: " + c["stderr"][-400:], **info.pop(key))
                    failed = True
                    break
                compile_s += c["wall_s"]
                compile_cpu += c["cpu_s"]
                if c["maxrss_mb"] is not None:
                    peak = max(peak or 0.0, c["maxrss_mb"])
                objs.append(obj)
            if failed:
                if key == "dagc":
                    return
                continue
            info[key].update(compile_s=compile_s, compile_cpu_s=compile_cpu,
                             compile_maxrss_mb=peak)
            defines = [f'DAGC_HEADER="{model}.h"', f"DAGC_CLASS={namespace}::{cls}"]
            if key != "dagc":
                defines.append(f'DAGC_TAG="{variant}"')
            elif staged:
                defines.append("DAGC_STAGED")
            # The harness and the adapters (not timed as tools' compiles).
            support.append((("dagc_adapter.cc", sub + "_adapter.cc.o"), defines, gen_dir))
        if "interpreted" in tools:
            support.append(("interpreted_adapter.cc",
                            ["BENCH_ORDER_STUDY"] if order_study else []))
            info["interpreted"] = {"generate_s": ir_step["wall_s"],
                                   "generate_cpu_s": ir_step["cpu_s"],
                                   "note": "generate_s is dagc ir; init_s loads the IR"}
        if "store_bound" in tools:
            support.append(("store_bound.cc", []))
            info["store_bound"] = {}
        for src, defs, *gen in support:
            src, obj = src if isinstance(src, tuple) else (src, src + ".o")
            obj = os.path.join(work, obj)
            # the interpreted DAG's order study reaches into the runtime's evaluator
            incs = [CPP] + gen + [os.path.join(ROOT, "runtime", "include"),
                                  os.path.join(ROOT, "runtime", "src")]
            c = self.compile(os.path.join(CPP, src), obj, defines=defs, includes=incs)
            if c["status"] != "ok" and "DAGC_STAGED" in defs:
                # the staged API is not the one the adapter knows: time the rest
                self.row(model, nodes, "dagc", "staged", status="error",
                         note="staged API not understood: " + c["stderr"][-300:])
                defs = [d for d in defs if d != "DAGC_STAGED"]
                c = self.compile(os.path.join(CPP, src), obj, defines=defs, includes=incs)
            if c["status"] != "ok":
                raise RuntimeError(f"{src}: {c['stderr']}")
            objs.append(obj)

        # Hand-written code and the Ceres functor share the data tables (models/hand:
        # the model's frames, hand_frames.cc, which reads the model's CSV files).
        if kind in ("face", "grid", "hand") and (
                "hand" in tools or "ceres_autodiff" in tools):
            mdir = os.path.dirname(dag_path)
            shared_sources = []
            defines = []
            if kind == "hand":
                data_src = os.path.join(CPP, "hand_frames.cc")
                shared_sources = [os.path.join(CPP, "hand_frames.h"), data_src]
                defines = [f'HAND_MODEL_DIR="{mdir}"']
            elif kind == "face":
                rest = read_obj_vertices(os.path.join(mdir, "face.obj"))
                weights = read_weight_columns(
                    os.path.join(mdir, "face_regions.csv"),
                    ["face_width", "face_height", "jaw_width", "eyes", "nose", "brow",
                     "mouth_left", "mouth_right", "jaw"], len(rest))
            else:
                rest = read_obj_vertices(os.path.join(mdir, model + ".obj"))
                weights = read_weight_columns(os.path.join(mdir, model + "_regions.csv"),
                                              ["brow", "left", "right", "jaw"], len(rest))
            if kind in ("face", "grid"):
                data_src = os.path.join(work, "hand_data.cc")
                write_hand_data(data_src, rest, weights)
            data_obj = os.path.join(work, os.path.basename(data_src) + ".o")
            c = self.compile(data_src, data_obj, defines=defines, includes=[CPP])
            if c["status"] != "ok":
                raise RuntimeError(f"{os.path.basename(data_src)}: {c['stderr']}")
            objs.append(data_obj)
            if kind == "hand":
                self.hand_frames_linked = True
            data_s, data_cpu = c["wall_s"], c["cpu_s"]
            for tool, src in (("hand", f"hand_{kind}.cc"), ("ceres_autodiff", f"ceres_{kind}.cc")):
                if tool not in tools:
                    continue
                log(f"{model}: compile {src}")
                c = self.compile(os.path.join(CPP, src), os.path.join(work, src + ".o"),
                                 includes=[CPP, "/usr/include/eigen3"])
                if c["status"] != "ok":
                    self.row(model, nodes, tool, "dense", status=c["status"],
                             compile_s=c["wall_s"], note=c["stderr"][-400:])
                    continue
                objs.append(os.path.join(work, src + ".o"))
                info[tool] = {"generate_s": None,
                              "lines": count_lines([os.path.join(CPP, src)] + shared_sources),
                              "compile_s": c["wall_s"] + data_s,
                              "compile_cpu_s": c["cpu_s"] + data_cpu,
                              "note": "hand-written; compile_s includes the data tables" + (
                                  "; lines include the model's frames (hand_frames.h, "
                                  "hand_frames.cc), read from its CSV files at start-up"
                                  if shared_sources else "")}

        for tool in EXTERNAL:
            if tool not in tools:
                continue
            if a.external_models and model not in a.external_models:
                continue
            if kind == "grid" and nodes >= a.external_max_nodes:
                self.row(model, nodes, tool, "dense", status="skipped",
                         note=f"external generators are not run at {nodes} nodes")
                continue
            if tool in self.failed_at and kind == "grid":
                self.row(model, nodes, tool, "dense", status="skipped",
                         note=f"exceeded a cap at {self.failed_at[tool]} nodes")
                continue
            if tool == "symforce" and a.symforce_jacobian == "per-frame":
                got = self.symforce_per_frame(model, nodes, work, kind, dag_path)
            else:
                got = self.external(tool, model, nodes, P, ir_path, work, kind)
            if got:
                objs.append(got[0])
                info[tool] = got[1]

        log(f"{model}: link and run the harness")
        exe = os.path.join(work, "bench_harness")
        runtime_lib = os.path.join(ROOT, "build", "lib", "libdag_core.a")
        link = [CXX] + self.opt + ["-o", exe] + objs + [runtime_lib, "-lceres", "-lglog",
                                                       "-lpthread"]
        lk = run_capped(link, a.time_cap, self.mem, cwd=work)
        if lk["status"] != "ok":
            raise RuntimeError("link: " + lk["stderr"])
        hcmd = [exe, "--ir", ir_path, "--params", params_path, "--seconds", str(a.seconds),
                "--check-vectors", str(a.vectors if nodes < 100000 else 3)]
        out_json = os.path.join(work, "harness.json")
        h = run_capped(hcmd, a.harness_cap, int(a.harness_mem_gb * (1 << 30)), cwd=work,
                       stdout_path=out_json)
        if h["status"] != "ok":
            for key in info:
                tool, _, variant = key.partition("/")
                self.row(model, nodes, tool, variant or "dense", status="error",
                         note="harness: " + h["status"] + " " + h["stderr"][-400:], **info[key])
            return
        with open(out_json) as f:
            res = json.load(f)
        for r in res["results"]:
            tool, variant = r["tool"], r["variant"]
            extra = dict(info.get(f"{tool}/{variant}", info.get(tool, {})))
            if "variant" in extra:
                variant = extra.pop("variant")
            extra.pop("variant", None)
            row = self.row(model, nodes, tool, variant, **extra)
            if "error" in r:
                row.update(status="error", note=r["error"])
                continue
            row.update(eval_us_median=r["eval_us_median"], eval_us_min=r["eval_us_min"],
                       eval_us_max=r["eval_us_max"], max_rel_diff=r["max_rel_diff"],
                       calls=r["calls"], checked_vectors=r["checked_vectors"],
                       rounds=r["rounds"], round_us=r["round_us"], spread=r["spread"])
            if "max_rel_diff_interpreted" in r:
                row["max_rel_diff_interpreted"] = r["max_rel_diff_interpreted"]
            if r["init_s"]:
                row["init_s"] = r["init_s"]
            if tool == "store_bound":
                row.update(max_rel_diff=None, note="writes the bytes, not the values")
                row.pop("max_rel_diff_interpreted", None)
            elif r["max_rel_diff"] is None or r["max_rel_diff"] > MAX_REL_DIFF:
                row["status"] = "mismatch"
        self.save()

    def external(self, tool, model, nodes, P, ir_path, work, kind):
        """Generation and compile of one external tool; returns (object, info) or None.
        Records failure rows itself."""
        a = self.args
        name = f"{model}_{tool}"
        gdir = os.path.join(work, tool)
        # SymForce's Jacobian: of the flattened positions (dense), or chained over the
        # DAG from each node's own (per_node)
        per_node = tool == "symforce" and a.symforce_jacobian == "per-node"
        base = "per_node" if per_node else "dense"
        log(f"{model}: {tool} generate" + (" (Jacobian per node)" if per_node else ""))
        g = run_capped([self.venv_python, os.path.join(HERE, "external_gen.py"),
                        "symforce_per_node" if per_node else tool, ir_path, gdir, name],
                       a.time_cap, self.mem, cwd=work)
        if g["status"] != "ok":
            self.row(model, nodes, tool, base, status=g["status"], generate_s=g["wall_s"],
                     generate_maxrss_mb=g["maxrss_mb"],
                     note=f"generation: {g['status']} (caps {a.time_cap:.0f} s, "
                          f"{a.mem_cap_gb:g} GB) " + g["stderr"][-300:])
            if g["status"] in ("timeout", "memory") and kind == "grid":
                self.failed_at.setdefault(tool, nodes)
            return None
        files = [os.path.join(gdir, f) for f in sorted(os.listdir(gdir))
                 if f.endswith((".c", ".h", ".cc"))]
        info = {"generate_s": g["wall_s"], "generate_cpu_s": g["cpu_s"],
                "generate_maxrss_mb": g["maxrss_mb"], "lines": count_lines(files)}
        if tool == "casadi":
            src = os.path.join(gdir, name + ".c")
            defines = [f'CASADI_HEADER="{name}.h"', f"CASADI_NAME={name}"]
            adapter = "casadi_adapter.cc"
        else:
            func = "".join(part.capitalize() for part in name.split("_"))
            src = None
            defines = [f'SYMFORCE_HEADER="{name}.h"', f"SYMFORCE_FUNC=sym::{func}",
                       f"BENCH_P={P}", f"BENCH_R={3 * nodes}"]
            adapter = "symforce_adapter.cc"
        if per_node:
            info["note"] = ("SymForce's Jacobian chained over the DAG: each scalar operation's "
                            "and node's formula differentiated in its operands")
        variants = [(base, self.opt)]
        if a.o0_fallback:
            variants.append((base + "_O0", ["-O0"]))
        for variant, opt in variants:
            log(f"{model}: {tool} compile {' '.join(opt)}")
            if tool == "casadi":
                obj = os.path.join(work, f"{name}{'_O0' if variant != 'dense' else ''}.o")
                c = self.compile(src, obj, opt=opt, c=True)
                if c["status"] == "ok":
                    ad = self.compile(os.path.join(CPP, adapter), obj + ".adapter.o",
                                      defines=defines, includes=[CPP, gdir])
                    if ad["status"] != "ok":
                        raise RuntimeError(ad["stderr"])
                    # one object: the generated code and its adapter
                    merged = obj + ".all.o"
                    subprocess.run(["ld", "-r", "-o", merged, obj, obj + ".adapter.o"],
                                   check=True)
                    obj = merged
            else:
                # header-only: the adapter's compile is the generated code's compile
                obj = os.path.join(work, f"{name}{'_O0' if variant.endswith('_O0') else ''}.o")
                c = self.compile(os.path.join(CPP, adapter), obj, defines=defines,
                                 includes=[CPP, gdir, "/usr/include/eigen3"], opt=opt)
            if c["status"] == "ok":
                info.update(compile_s=c["wall_s"], compile_cpu_s=c["cpu_s"],
                            compile_maxrss_mb=c["maxrss_mb"])
                if variant != "dense":
                    info["variant"] = variant
                if variant.endswith("_O0"):
                    info["note"] = (info.get("note", "") + f"; {' '.join(self.opt)} build "
                                    "exceeded a cap; this is an -O0 build").lstrip("; ")
                return obj, info
            self.row(model, nodes, tool, variant, status=c["status"], compile_s=c["wall_s"],
                     compile_maxrss_mb=c["maxrss_mb"],
                     note=f"compile {' '.join(opt)}: {c['status']} (caps {a.time_cap:.0f} s, "
                          f"{a.mem_cap_gb:g} GB) " + c["stderr"][-300:],
                     **{k: v for k, v in info.items() if k != "compile_s"})
            if c["status"] not in ("timeout", "memory"):
                return None
            if kind == "grid":
                self.failed_at.setdefault(tool, nodes)
        return None

    def symforce_per_frame(self, model, nodes, work, kind, dag_path):
        """SymForce's leaves chained by hand (variant per_frame, models/hand only): the
        functions of symforce_frames.py, generated with their Jacobians, and the chain
        rule over the hand's frames in cpp/symforce_frames_adapter.cc. Returns (object,
        info) or None; records failure rows itself."""
        a = self.args
        if kind != "hand":
            self.row(model, nodes, "symforce", "per_frame", status="skipped",
                     note="SymForce's leaves chained by hand exist for models/hand only")
            return None
        gdir = os.path.join(work, "symforce_per_frame")
        log(f"{model}: symforce generate (leaves per frame)")
        g = run_capped([self.venv_python, os.path.join(HERE, "symforce_frames.py"), gdir],
                       a.time_cap, self.mem, cwd=work)
        if g["status"] != "ok":
            self.row(model, nodes, "symforce", "per_frame", status=g["status"],
                     generate_s=g["wall_s"], generate_maxrss_mb=g["maxrss_mb"],
                     note=f"generation: {g['status']} " + g["stderr"][-300:])
            return None
        generated = [os.path.join(gdir, f) for f in sorted(os.listdir(gdir))
                     if f.endswith(".h")]
        adapter = os.path.join(CPP, "symforce_frames_adapter.cc")
        by_hand = [adapter, os.path.join(CPP, "hand_frames.h"),
                   os.path.join(CPP, "hand_frames.cc")]
        info = {"generate_s": g["wall_s"], "generate_cpu_s": g["cpu_s"],
                "generate_maxrss_mb": g["maxrss_mb"], "lines": count_lines(generated),
                "handwritten_lines": count_lines(by_hand),
                "note": "SymForce leaves, chained by hand: SymForce generated the frames' "
                        "and points' functions with their Jacobians (symforce_frames.py); "
                        "the chain rule over the hand's frames, read from its CSV files, "
                        "is hand-written (symforce_frames_adapter.cc, hand_frames.*); "
                        "lines: generated, handwritten_lines: by hand; compile_s: the "
                        "adapter with the generated functions"}
        log(f"{model}: symforce compile (leaves per frame)")
        obj = os.path.join(work, "symforce_per_frame.o")
        c = self.compile(adapter, obj, includes=[CPP, gdir, "/usr/include/eigen3"])
        if c["status"] != "ok":
            self.row(model, nodes, "symforce", "per_frame", status=c["status"],
                     compile_s=c["wall_s"], compile_maxrss_mb=c["maxrss_mb"],
                     **dict(info, note="compile: " + c["stderr"][-400:]))
            return None
        info.update(compile_s=c["wall_s"], compile_cpu_s=c["cpu_s"],
                    compile_maxrss_mb=c["maxrss_mb"])
        if not self.hand_frames_linked:
            frames_obj = os.path.join(work, "hand_frames_sf.o")
            fc = self.compile(os.path.join(CPP, "hand_frames.cc"), frames_obj,
                              defines=[f'HAND_MODEL_DIR="{os.path.dirname(dag_path)}"'],
                              includes=[CPP])
            if fc["status"] != "ok":
                raise RuntimeError("hand_frames.cc: " + fc["stderr"])
            merged = obj + ".all.o"
            subprocess.run(["ld", "-r", "-o", merged, obj, frames_obj], check=True)
            obj = merged
            self.hand_frames_linked = True
        return obj, info

    def machine(self):
        cpu = platform.processor()
        try:
            with open("/proc/cpuinfo") as f:
                m = re.search(r"model name\s*:\s*(.*)", f.read())
                cpu = m.group(1) if m else cpu
        except OSError:
            pass
        cxx = subprocess.run([CXX, "--version"], capture_output=True, text=True).stdout
        mem = os.sysconf("SC_PAGE_SIZE") * os.sysconf("SC_PHYS_PAGES") / (1 << 30)
        return {"cpu": cpu, "cores": os.cpu_count(), "memory_gb": round(mem, 1),
                "os": platform.platform(), "compiler": cxx.splitlines()[0],
                "flags": " ".join(["-std=c++17"] + self.opt),
                "dagc_options": self.args.dagc_options,
                "time_cap_s": self.args.time_cap, "mem_cap_gb": self.args.mem_cap_gb,
                "load_average_at_start": os.getloadavg(),
                "date": datetime.datetime.now().isoformat(timespec="seconds"),
                "timing": f"{self.args.seconds} s per evaluator in 7 interleaved rounds "
                          "(A B C ... A B C ...) after a warm-up and a dropped warm-up "
                          "round; eval_us_median is the median of the rounds' median "
                          "calls, spread (slowest - fastest round) / median, min and max "
                          "of single calls; generate_s and compile_s are wall seconds "
                          "(the *_cpu_s keys CPU seconds)"}

    def save(self):
        os.makedirs(self.out, exist_ok=True)
        # the machine and settings of every run that still has rows
        ids = {r.get("run") for r in self.runs}
        machines = {k: v for k, v in self.machines.items() if k in ids}
        machines[self.run_id] = self.machine_info
        with open(os.path.join(self.out, "results.json"), "w") as f:
            json.dump({"machine": self.machine_info, "run": self.run_id,
                       "machines": machines, "runs": self.runs}, f, indent=1)

    def main(self):
        a = self.args
        self.machine_info = self.machine()
        self.machine_info["run"] = self.run_id
        self.machines = {}
        os.makedirs(self.out, exist_ok=True)
        ensure_runtime()
        models = []
        if "face" in a.models:
            models.append(("face", os.path.join(ROOT, "models", "face", "face.dag"), 0, "face"))
        if "hand" in a.models:
            # the glove's hand, with hand-written code and a Ceres functor of its own
            models.append(("hand", os.path.join(ROOT, "models", "hand", "hand.dag"), 0, "hand"))
        if "grid" in a.models:
            gdir = os.path.join(self.out, "models")
            for n in a.sizes:
                path = os.path.join(gdir, f"grid_{n}.dag")
                subprocess.run([PYTHON_PROJECT, os.path.join(HERE, "grid_model.py"), str(n), gdir],
                               check=True, stdout=subprocess.DEVNULL)
                models.append((f"grid_{n}", path, n, "grid"))
        if "others" in a.models:
            for d in sorted(os.listdir(os.path.join(ROOT, "models"))):
                path = os.path.join(ROOT, "models", d, d + ".dag")
                if d not in ("face", "hand") and os.path.exists(path):
                    models.append((d, path, 0, "other"))
        if a.append and os.path.exists(os.path.join(self.out, "results.json")):
            # keep the rows of an earlier run that this one does not redo: other models
            # (e.g. 1M nodes run apart), and other tools of the same models (e.g. the
            # external generators' hour-long compiles, kept while dagc is rerun)
            with open(os.path.join(self.out, "results.json")) as f:
                old = json.load(f)
            names = {m[0] for m in models}
            self.runs = [r for r in old["runs"]
                         if r["model"] not in names or r["tool"] not in a.tools]
            # rows of runs before run ids: one run, named after its machine's date
            first = old.get("machine", {}).get("date", "earlier")
            for r in self.runs:
                r.setdefault("run", first)
            self.machines = old.get("machines") or {first: old.get("machine", {})}
        for model, path, n, kind in models:
            t0 = time.monotonic()
            try:
                self.run_model(model, path, n, kind)
            except Exception as e:  # a broken step of one model should not lose the rest
                self.row(model, n, "dagc", "dense", status="error", note=str(e)[-600:])
            log(f"{model}: done in {time.monotonic() - t0:.0f} s")
            self.save()
        self.save()
        import report
        report.write_report(self.out)
        bad = [r for r in self.runs if r["status"] in ("mismatch", "error")]
        for r in bad:
            log(f"FAILED {r['model']} {r['tool']} {r['variant']}: {r['status']} "
                f"{r.get('note', '')[:200]} max_rel_diff={r['max_rel_diff']}")
        return 1 if bad else 0


def ensure_runtime():
    lib = os.path.join(ROOT, "build", "lib", "libdag_core.a")
    if not os.path.exists(lib):
        log("building the runtime library (build/lib/libdag_core.a)")
        if not os.path.exists(os.path.join(ROOT, "build", "build.ninja")):
            subprocess.run(["cmake", "-S", ROOT, "-B", os.path.join(ROOT, "build"), "-G",
                            "Ninja", "-DCMAKE_BUILD_TYPE=Release", f"-DDAGC={DAGC}"],
                           check=True)
        subprocess.run(["cmake", "--build", os.path.join(ROOT, "build"), "--target",
                        "dag_core"], check=True)


def main(argv=None):
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("--smoke", action="store_true",
                   help="seconds: face, grid_1000 and models/hand, dagc/interpreted/hand/"
                        "store_bound")
    p.add_argument("--sizes", default=None, help="grid sizes, e.g. 1000,10000")
    p.add_argument("--tools", default=None, help="comma list of " + ",".join(ALL_TOOLS))
    p.add_argument("--models", default=None,
                   help="comma list of " + ",".join(ALL_MODELS) + " (default: all)")
    p.add_argument("--out", default=os.path.join(ROOT, "build", "bench"))
    p.add_argument("--opt", default="-O2 -march=native", help="flags of every compile")
    p.add_argument("--time-cap", type=float, default=900.0,
                   help="wall seconds per generation or compile step")
    p.add_argument("--mem-cap-gb", type=float, default=7.5,
                   help="address-space cap per generation or compile step")
    p.add_argument("--harness-cap", type=float, default=1800.0)
    p.add_argument("--harness-mem-gb", type=float, default=12.0)
    p.add_argument("--seconds", type=float, default=1.0, help="timing per evaluator")
    p.add_argument("--vectors", type=int, default=16)
    p.add_argument("--seed", type=int, default=20240601)
    p.add_argument("--external-max-nodes", type=int, default=1000000,
                   help="grid sizes from this on skip SymForce and CasADi")
    p.add_argument("--symforce-jacobian", choices=("whole", "per-node", "per-frame"),
                   default="whole",
                   help="SymForce's Jacobian: sf.Matrix.jacobian of the flattened positions "
                        "(whole, variant dense), chained over the DAG from each scalar "
                        "operation's and node's own (per-node, variant per_node), or "
                        "SymForce's functions of one frame and point with their Jacobians, "
                        "chained by hand in C++ (per-frame, variant per_frame: models/hand "
                        "only)")
    p.add_argument("--external-models", default=None,
                   help="SymForce and CasADi run on these models only (comma list, e.g. "
                        "hand); the other tools on every model")
    p.add_argument("--append", action="store_true",
                   help="keep the rows of OUT/results.json of the models or tools this "
                        "run does not redo")
    p.add_argument("--no-o0-fallback", dest="o0_fallback", action="store_false")
    p.add_argument("--dagc-options", default="",
                   help='more options of dagc compile, e.g. "--stream-bytes -1"')
    p.add_argument("--no-order-study", dest="order_study", action="store_false",
                   help="skip the topological-order study (the interpreted DAG in a "
                        "recorded order, dagc's code without its schedule pass)")
    p.add_argument("--order-max-nodes", type=int, default=ORDER_MAX_NODES,
                   help="the order study runs on models up to this many nodes")
    p.add_argument("--order-models", default=None,
                   help="the order study runs on these models only (comma list; --smoke: "
                        "grid_1000)")
    p.add_argument("--venv-python", default=os.path.join(bench_venv(), "bin", "python"))
    a = p.parse_args(argv)
    if a.smoke:
        a.sizes = a.sizes or "1000"
        a.tools = a.tools or ",".join(SMOKE_TOOLS)
        a.models = a.models or "face,grid,hand"
        a.seconds = min(a.seconds, 0.2)
        a.vectors = min(a.vectors, 4)
        a.order_models = a.order_models or "grid_1000"
    a.order_models = a.order_models.split(",") if a.order_models else None
    a.external_models = a.external_models.split(",") if a.external_models else None
    a.sizes = [int(s) for s in (a.sizes or ",".join(map(str, DEFAULT_SIZES))).split(",")]
    a.tools = (a.tools or ",".join(ALL_TOOLS)).split(",")
    a.models = (a.models or "face,grid,hand,others").split(",")
    for t in a.tools:
        if t not in ALL_TOOLS:
            p.error(f"unknown tool {t!r}")
    for m in a.models:
        if m not in ALL_MODELS:
            p.error(f"unknown model {m!r} (the models are {', '.join(ALL_MODELS)})")
    if "dagc" not in a.tools:
        a.tools.insert(0, "dagc")  # the reference of every comparison
    sys.path.insert(0, HERE)
    return Bench(a).main()


if __name__ == "__main__":
    sys.exit(main())
