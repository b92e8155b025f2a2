"""The dagc command line: check, eval, ir, compile, stats, names, graph."""

from __future__ import annotations

import argparse
import gc
import json
import os
import re
import signal
import sys
import time
import warnings
from collections import Counter

from . import ir
from .diagnostics import DagError, SOURCES, take_warnings
from .outputs import OutputError, check as check_output, output_file, output_path, \
    write_output

USAGE_EXIT = 2


class UsageError(Exception):
    pass


class _ArgumentParser(argparse.ArgumentParser):
    """argparse, with a usage mistake reported as every other one: one line, exit 2."""

    def error(self, message):
        # A missing value is said as the C++ programs say it: "--set needs a value".
        m = re.fullmatch(r"argument (\S+): expected one argument", message)
        if m:
            message = f"{m.group(1).split('/')[-1]} needs a value"
        print(f"dagc: error: {message} ('{self.prog} --help' shows the usage)",
              file=sys.stderr)
        sys.exit(USAGE_EXIT)


def _load(path: str) -> ir.Model:
    from .frontend import load_model
    return load_model(path)


def parse_sets(model: ir.Model, sets: list[str]) -> list[float]:
    """q from the defaults and `--set name=value` (spec/cli.md#--set)."""
    from .settings import SettingError, apply_settings
    try:
        return apply_settings(model.params, sets)
    except SettingError as e:
        raise UsageError(str(e)) from None


def eval_json(model: ir.Model, q: list[float], lod: str | None = None,
              source_path: str = "") -> dict:
    from .evaluate import evaluate, output_indices
    pos, jac = evaluate(model, q, lod, source_path)
    idx = output_indices(model, lod)
    return {
        "model": model.name,
        "params": [p.name for p in model.params],
        "q": q,
        "nodes": [model.nodes[model.outputs[k]].name for k in idx],
        "positions": pos.tolist(),
        "jacobian": jac.tolist(),
    }


def dagc_sources() -> list[str]:
    """dagc's own files: a change to any of them may change the generated code."""
    root = os.path.dirname(os.path.abspath(__file__))
    out = []
    for dirpath, dirnames, filenames in os.walk(root):
        dirnames[:] = sorted(d for d in dirnames if d != "__pycache__")
        for f in sorted(filenames):
            if f.endswith((".py", ".lark", ".jinja")):
                out.append(os.path.join(dirpath, f))
    return out


def _escape_make(path: str) -> str:
    return path.replace("\\", "\\\\").replace(" ", "\\ ").replace("#", "\\#").replace("$", "$$")


def cmd_check(args) -> int:
    m = _load(args.model)
    if not args.quiet:
        normal = len(m.outputs)
        print(f"{args.model}: ok ({normal} normal nodes, {len(m.nodes) - normal} ghost nodes, "
              f"{m.num_params} parameters)")
    return 0


def cmd_eval(args) -> int:
    out = check_output(args.output or "-")
    m = _load(args.model)
    if args.lod is not None:
        from .settings import SettingError, check_lod
        try:
            check_lod([l.name for l in m.lods], args.lod)
        except SettingError as e:
            raise UsageError(str(e)) from None
    if args.batch is not None:
        return _eval_batch(m, args, out)
    q = parse_sets(m, args.set or [])
    # Compact: one line (the face's Jacobian is 630 KB of one number a line indented).
    write_output(out, json.dumps(eval_json(m, q, args.lod, os.path.normpath(args.model)),
                                 allow_nan=False) + "\n")
    return 0


def _batch_settings(line: str) -> list[str]:
    """One line of `dagc eval --batch`: a JSON object of name -> number, as settings."""
    class Number(str):  # a JSON number's text, as the user wrote it
        pass

    try:
        obj = json.loads(line, parse_float=Number, parse_int=Number,
                         parse_constant=Number)
    except ValueError as e:
        raise UsageError(f"not a JSON object ({e.msg})") from None
    if not isinstance(obj, dict):
        raise UsageError("not a JSON object of parameter names and numbers")
    sets = []
    for name, value in obj.items():
        if not isinstance(value, Number):
            raise UsageError(f"'{name}': {json.dumps(value)} is not a number")
        sets.append(f"{name}={value}")
    return sets


def _eval_batch(m: ir.Model, args, out) -> int:
    """`dagc eval --batch FILE`: one evaluation per line of FILE (a JSON object of
    parameters, applied after the --set ones), one JSON line out per line in, in order;
    a line that cannot be evaluated is `{"line": N, "error": MESSAGE}` in its place
    (and on standard error), and the exit status is then 1."""
    base = list(args.set or [])
    parse_sets(m, base)  # a bad --set is a usage error before any line
    source = os.path.normpath(args.model)
    failed = 0
    inp = sys.stdin if args.batch == "-" else open(args.batch, encoding="utf-8")
    with inp, output_file(out) as f:
        for n, line in enumerate(inp, 1):
            if not line.strip():
                continue
            try:
                q = parse_sets(m, base + _batch_settings(line))
                text = json.dumps(eval_json(m, q, args.lod, source), allow_nan=False)
            except (UsageError, DagError) as e:
                message = str(e) if isinstance(e, UsageError) else e.render(SOURCES)
                message = message.replace("\n", "; ").removeprefix("--set ")
                print(f"dagc: error: {args.batch}:{n}: {message}", file=sys.stderr)
                text = json.dumps({"line": n, "error": message})
                failed += 1
            f.write(text + "\n")
            f.flush()
    return 1 if failed else 0


def cmd_ir(args) -> int:
    out = check_output(args.output or "-")
    m = _load(args.model)
    with output_file(out) as f:
        m.write_json(f)
    return 0


def cmd_compile(args) -> int:
    t0 = time.perf_counter()
    # The output directory is compile's output and is made; the depfile (often inside
    # it: dagc_add_model's DIR/model.d) is checked as every output is.
    try:
        os.makedirs(args.output, exist_ok=True)
    except OSError as e:
        raise OutputError(f"cannot write {args.output}: {e.strerror}") from None
    depfile = check_output(args.depfile)
    m = _load(args.model)
    from . import backend
    log = (lambda s: print(s, file=sys.stderr)) if args.verbose else (lambda s: None)
    if args.verbose:
        log(f"front end: {len(m.nodes)} nodes, {len(m.scalars)} scalars "
            f"({time.perf_counter() - t0:.2f} s)")
    options = backend.Options(schedule=args.schedule)
    if args.stream_bytes is not None:
        if args.stream_bytes < -1:
            raise UsageError("--stream-bytes must be a size in bytes, or -1 (never)")
        options = backend.Options(stream_bytes=args.stream_bytes, schedule=args.schedule)
    try:
        files = backend.compile_model(m, args.output, namespace=args.namespace,
                                      verbose=args.verbose, log=log, options=options)
    except backend.EmitError as e:
        raise UsageError(str(e)) from None
    if args.depfile:
        deps = [os.path.abspath(p) for p in m.inputs] + dagc_sources()
        target = os.path.abspath(files[0]) if files else os.path.abspath(args.output)
        text = _escape_make(target) + ": \\\n  " + " \\\n  ".join(_escape_make(d) for d in deps) + "\n"
        write_output(depfile, text)
    if args.verbose:
        log(f"wrote {', '.join(files)} ({time.perf_counter() - t0:.2f} s)")
    return 0


def cmd_stats(args) -> int:
    m = _load(args.model)
    normal = len(m.outputs)
    kinds = Counter(n.dep.kind for n in m.nodes)
    print(f"model {m.name} ({args.model})")
    print(f"  parameters      {m.num_params} ({', '.join(f'{c} {k}' for k, c in _param_kinds(m))})")
    print(f"  nodes           {len(m.nodes)} ({normal} normal, {len(m.nodes) - normal} ghost)")
    print(f"  dependencies    " + ", ".join(f"{kinds[k]} {k}" for k in ir.DEP_KINDS if kinds[k]))
    print(f"  triangles       {len(m.triangles)}")
    print(f"  landmarks       {len(m.landmarks)}")
    print(f"  lods            {', '.join(f'{l.name} ({len(l.nodes)} nodes)' for l in m.lods) or 'none'}")
    print(f"  scalars (IR)    {len(m.scalars)}")
    try:
        from .backend import optimisation_stats
    except ImportError:
        optimisation_stats = None
    if optimisation_stats is not None:
        st = optimisation_stats(m)
        print(f"  scalar ops      {st['ops_before']} before optimisation, {st['ops_after']} after")
        print(f"  jacobian        {st['jacobian_nonzeros']} structural non-zeros of "
              f"{3 * normal * m.num_params} entries")
    return 0


def cmd_names(args) -> int:
    from .backend.names import camel_case, generated_files
    from .frontend import model_name
    rows, errors = [], []
    for path in args.models:
        try:
            name = model_name(path)
        except DagError as e:
            errors.extend(e.diagnostics)
            continue
        if name is None:
            rows.append(["-", "-", "-", "-", path])
        else:
            rows.append([name, camel_case(name), *generated_files(name), path])
    if errors:
        raise DagError(errors)
    for row in rows:
        print("\t".join(row))
    return 0


def _param_kinds(m: ir.Model):
    c = Counter(p.kind for p in m.params)
    return [(k, c[k]) for k in ir.PARAM_KINDS if c[k]]


def cmd_graph(args) -> int:
    from .graph import FORMATS, render, to_dot
    out = args.output
    ext = os.path.splitext(out)[1].lower()
    if ext not in FORMATS:
        raise UsageError(f"-o {out}: dagc graph writes {', '.join(FORMATS[:-1])} or "
                         f"{FORMATS[-1]} files (the format is the file's extension)")
    if args.depth < 0:
        raise UsageError("--depth must be 0 or more")
    target = check_output(out)
    m = _load(args.model)
    focus = None
    if args.focus is not None:
        names = [n.name for n in m.nodes]
        if args.focus not in names:
            from .settings import closest
            near = closest(args.focus, names)
            hint = f"; did you mean '{near}'?" if near else ""
            raise UsageError(f"--focus {args.focus}: the model has no node "
                             f"'{args.focus}'{hint}")
        focus = names.index(args.focus)
    # No path is longer than the model has nodes: a larger depth is the whole of it.
    dot = to_dot(m, focus=focus, depth=min(args.depth, len(m.nodes)), collapse=args.collapse)
    if ext in (".dot", ".gv"):
        write_output(target, dot)
    else:
        with output_path(target) as path:
            render(dot, path, ext[1:])
    if focus is None and not args.collapse and len(m.nodes) > 200:
        print(f"dagc: note: {len(m.nodes)} nodes make a picture too large to read; "
              "--collapse draws one circle per array, --focus NODE [--depth N] the "
              "neighbourhood of one node", file=sys.stderr)
    return 0


def version() -> str:
    """The installed dagc package's version (pyproject.toml)."""
    from importlib import metadata
    try:
        return metadata.version("dagc")
    except metadata.PackageNotFoundError:      # run from a checkout without installing
        return "unknown (not installed)"


def build_parser() -> argparse.ArgumentParser:
    p = _ArgumentParser(prog="dagc", description="Compiler for .dag deformable models.")
    p.add_argument("--version", action="version", version=f"dagc {version()}")
    sub = p.add_subparsers(dest="command", required=True, metavar="COMMAND")
    p.commands = sub.choices  # name -> its parser, for its own usage errors

    c = sub.add_parser("check", help="check a model and report every error")
    c.add_argument("model", help="the model file (.dag)")
    c.add_argument("-q", "--quiet", action="store_true", help="no summary line")
    c.set_defaults(fn=cmd_check)

    c = sub.add_parser("eval", help="positions and Jacobian as JSON (the reference evaluator)")
    c.add_argument("model", help="the model file (.dag)")
    c.add_argument("--set", action="append", metavar="NAME=VALUE",
                   help="a parameter's value (repeatable; spec/cli.md#--set)")
    c.add_argument("--lod", metavar="NAME", help="only this level of detail's nodes")
    c.add_argument("-o", "--output", metavar="FILE",
                   help="where the JSON goes (default -, standard output)")
    c.add_argument("--batch", metavar="FILE",
                   help="one evaluation per line of FILE (- for standard input): a JSON "
                        "object of parameter names and values, applied after --set; one "
                        "JSON line out per line in")
    c.set_defaults(fn=cmd_eval)

    c = sub.add_parser("ir", help="write the model's DAG as JSON for the runtime's interpreter")
    c.add_argument("model", help="the model file (.dag)")
    c.add_argument("-o", "--output", metavar="FILE.json",
                   help="where the IR goes (default -, standard output)")
    c.set_defaults(fn=cmd_ir)

    c = sub.add_parser("compile", help="generate C++")
    c.add_argument("model", help="the model file (.dag)")
    c.add_argument("-o", "--output", required=True, metavar="DIR",
                   help="the directory of the generated .h and .cc (made if missing)")
    c.add_argument("--namespace", default="dag_models", metavar="NS",
                   help="the C++ namespace (default dag_models)")
    c.add_argument("--depfile", metavar="FILE",
                   help="a Make depfile of every input, for build systems")
    c.add_argument("--stream-bytes", type=int, default=None, metavar="BYTES",
                   help="write the Jacobian with non-temporal stores when the dense "
                        "Jacobian is larger than this (default 8388608, 8 MiB; "
                        "-1: never)")
    c.add_argument("--schedule", choices=["dfs", "none"], default="dfs",
                   help="order of the values in each block: depth-first from the stores "
                        "or creation order, whichever is tighter (dfs, the default), or "
                        "creation order always (none: no schedule pass, for measuring it)")
    c.add_argument("-v", "--verbose", action="store_true",
                   help="print what each pass changed")
    c.set_defaults(fn=cmd_compile)

    c = sub.add_parser("stats", help="nodes, dependencies, operation counts")
    c.add_argument("model", help="the model file (.dag)")
    c.set_defaults(fn=cmd_stats)

    c = sub.add_parser("names", help="for build systems: each file's model name, C++ "
                                     "struct and generated files")
    c.add_argument("models", nargs="+", metavar="model", help="model files (.dag)")
    c.set_defaults(fn=cmd_names)

    c = sub.add_parser("graph", help="draw the DAG (DOT; SVG/PNG/PDF with Graphviz)")
    c.add_argument("model", help="the model file (.dag)")
    c.add_argument("-o", "--output", required=True, metavar="FILE.dot|.svg|.png|.pdf",
                   help="the picture; its format is the extension")
    c.add_argument("--collapse", action="store_true",
                   help="one circle per node array (and per layer version of it)")
    c.add_argument("--focus", metavar="NODE",
                   help="only the nodes near NODE (a node's name, as in dagc eval)")
    c.add_argument("--depth", type=int, default=2, metavar="N",
                   help="with --focus: dependencies followed up and down (default 2)")
    c.set_defaults(fn=cmd_graph)
    return p


def print_warnings() -> None:
    """The front end's warnings, on stderr: they never change the exit status."""
    for w in take_warnings():
        print(w.render(SOURCES), file=sys.stderr)


def main(argv=None) -> int:
    # The process-wide switches, set here for the command and nowhere in the library:
    # - what goes wrong is reported as a diagnostic; a library's warning (numpy's "invalid
    #   value encountered") is never the user's message;
    # - the front end allocates millions of small objects that live until the end: the
    #   cyclic garbage collector would rescan them over and over for nothing;
    # - scalar expressions nest deeply (long sums) and the back end's lowering recurses
    #   over their shape.
    warnings.simplefilter("ignore")
    gc.disable()
    if sys.getrecursionlimit() < 20000:
        sys.setrecursionlimit(20000)
    # SIGTERM ends dagc as Ctrl-C does: through the `finally`s that remove temporaries.
    signal.signal(signal.SIGTERM, lambda sig, frame: sys.exit(128 + sig))
    parser = build_parser()
    args, extra = parser.parse_known_args(argv)
    if extra:  # a command's unknown option is that command's usage error
        parser.commands[args.command].error(f"unrecognized arguments: {' '.join(extra)}")
    try:
        code = args.fn(args)
        print_warnings()
        return code
    except DagError as e:
        sys.stdout.flush()
        print_warnings()
        print(e.render(SOURCES), file=sys.stderr)
        n = len(e.diagnostics)
        if n > 1:
            print(f"{n} errors", file=sys.stderr)
        return 1
    except UsageError as e:
        print(f"dagc: error: {e}", file=sys.stderr)
        return USAGE_EXIT
    except OutputError as e:
        print(f"dagc: error: {e}", file=sys.stderr)
        return 1
    except BrokenPipeError:          # `dagc ir m.dag | head`: the reader is gone
        sys.stderr.close()
        return 1
    except OSError as e:
        print(f"dagc: error: {e.filename or ''}: {e.strerror}", file=sys.stderr)
        return 1
    except MemoryError:
        print("dagc: error: out of memory (the model is too large for the memory this "
              "process may use)", file=sys.stderr)
        return 1
    except KeyboardInterrupt:
        return 130


def run() -> None:
    """The console script: main(), then exit without tearing down the model's millions of
    objects one by one (a second or more on large models; every file is closed by then)."""
    code = main()
    try:
        sys.stdout.flush()
        sys.stderr.flush()
    except (BrokenPipeError, ValueError):
        code = code or 1
    os._exit(code)


if __name__ == "__main__":
    run()
