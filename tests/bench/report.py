#!/usr/bin/env python3
"""Writes OUT/results.md (the table and the goals) and OUT/time_per_node.png (time per
node against model size, one line per tool) from OUT/results.json.

    report.py [OUT]            (default build/bench)
    report.py --readme [OUT]   prints the tables of tests/bench/README.md
"""
import json
import os
import sys

TOOL_ORDER = ["dagc", "hand", "store_bound", "symforce", "casadi", "ceres_autodiff",
              "interpreted"]


# Variants whose name alone would mislead: what each is, in the tables and the goals.
VARIANT_LABEL = {("symforce", "per_frame"): "per_frame (SymForce leaves, chained by hand)"}


def _variant(r):
    return VARIANT_LABEL.get((r["tool"], r["variant"]), r["variant"])


def _lines(r):
    """Generated lines, and the hand-written ones beside them where there are both."""
    if r.get("handwritten_lines") is None:
        return _fmt(r["lines"])
    return f"{_fmt(r['lines'])} + {_fmt(r['handwritten_lines'])} by hand"


def _fmt(v, digits=3):
    if v is None:
        return ""
    if isinstance(v, int):
        return f"{v:,}"
    if v == 0:
        return "0"
    if abs(v) >= 100:
        return f"{v:,.0f}"
    return f"{v:.{digits}g}"


def _diff(r):
    """max_rel_diff against dagc, and against the interpreted DAG where it differs."""
    if r["max_rel_diff"] is None:
        return ""
    out = f"{r['max_rel_diff']:.1e}"
    d2 = r.get("max_rel_diff_interpreted")
    if d2 is not None and r["tool"] != "interpreted" and (
            r["max_rel_diff"] > 1e-9 or d2 > 1e-9):
        out += f" (interpreted DAG: {d2:.1e})"
    return out


def _model_key(model):
    if model == "face":
        return (0, 0, model)
    if model.startswith("hand"):
        return (1, 0, model)
    if model.startswith("grid_"):
        return (2, int(model[5:]), model)
    return (3, 0, model)


def _sort_key(r):
    t = TOOL_ORDER.index(r["tool"]) if r["tool"] in TOOL_ORDER else len(TOOL_ORDER)
    return (_model_key(r["model"]), t, r["variant"])


# A row whose rounds differ by more than this ((slowest - fastest) / median) is flagged:
# the machine's speed moved during the run, and its ratios are not to be trusted.
WIDE_SPREAD = 0.1


def run_of(r):
    """The run a row was measured in (rows from before run ids: one unnamed run)."""
    return r.get("run", "")


def reference(runs, model, run=None):
    """dagc's dense row of `model` in `run` (default: the latest run that has one):
    every ratio divides figures of one run, never of runs minutes apart."""
    rows = [r for r in runs if r["model"] == model and r["tool"] == "dagc"
            and r["variant"] == "dense" and r["status"] == "ok"
            and r["eval_us_median"] is not None and (run is None or run_of(r) == run)]
    return max(rows, key=run_of) if rows else None


def same_run(runs, ref):
    """The rows of the run `ref` belongs to."""
    return [r for r in runs if run_of(r) == run_of(ref)]


def best(runs, model, tool, variant=None):
    """The fastest ok row of a tool on a model (any variant unless given)."""
    rows = [r for r in runs if r["model"] == model and r["tool"] == tool and r["status"] == "ok"
            and r["eval_us_median"] is not None and (variant is None or r["variant"] == variant)]
    return min(rows, key=lambda r: r["eval_us_median"]) if rows else None


def goals(runs):
    """The issue's goals on the face model (and flatness over the grid family), each
    from the figures of one run."""
    out = []
    ref = reference(runs, "face")
    if ref is None:
        return ["- face: no dagc figure, goals not evaluated"]
    d = ref["eval_us_median"]
    runs = same_run(runs, ref)
    if ref.get("spread") is not None and ref["spread"] > WIDE_SPREAD:
        out.append(f"- the reference row (dagc dense, {d:.1f} µs) spread "
                   f"{100 * ref['spread']:.0f} % over its rounds: the machine's speed "
                   "moved, the ratios below are not stable")

    def speed(name, tool_rows, factor):
        rows = [r for r in tool_rows if r is not None]
        if not rows:
            out.append(f"- {name}: no figure (see the table for why)")
            return
        r = min(rows, key=lambda r: r["eval_us_median"])
        ratio = r["eval_us_median"] / d
        label = f"{r['tool']} {r['variant']}"
        ok = ratio >= factor
        out.append(f"- dagc {'≥' if ok else '<'} {factor:g}× faster than {name}: "
                   f"{ratio:.2f}× ({label} {r['eval_us_median']:.1f} µs vs dagc "
                   f"{d:.1f} µs) — **{'met' if ok else 'missed'}**")

    speed("the fastest of SymForce and CasADi",
          [best(runs, "face", "symforce", "dense"), best(runs, "face", "casadi", "dense")], 1.5)
    o0 = [best(runs, "face", t) for t in ("symforce", "casadi")]
    if any(r is not None and r["variant"] != "dense" for r in o0) and not any(
            best(runs, "face", t, "dense") for t in ("symforce", "casadi")):
        speed("SymForce/CasADi (-O0 builds only)", o0, 1.5)
    speed("Ceres AutoDiff", [best(runs, "face", "ceres_autodiff")], 3)
    speed("the interpreted DAG", [best(runs, "face", "interpreted")], 10)
    hand = best(runs, "face", "hand")
    if hand:
        ratio = d / hand["eval_us_median"]
        ok = ratio <= 1.25
        out.append(f"- dagc within 1.25× of hand-written: {ratio:.2f}× the hand-written time "
                   f"({d:.1f} vs {hand['eval_us_median']:.1f} µs) — "
                   f"**{'met' if ok else 'missed'}**")
    sf = [r for r in runs if r["model"] == "face" and r["tool"] == "symforce"
          and r.get("generate_s") is not None]
    if sf and ref.get("generate_s"):
        g = max(r["generate_s"] for r in sf)
        done = any(r["status"] == "ok" or "compile" in r.get("note", "") for r in sf)
        ratio = g / ref["generate_s"]
        ok = ratio >= 20
        out.append(f"- dagc generates ≥ 20× faster than SymForce: {ratio:.0f}×"
                   f"{'' if done else ' (at least; SymForce did not finish)'} "
                   f"({ref['generate_s']:.2f} s vs {g:.1f} s) — **{'met' if ok else 'missed'}**")
    if ref.get("generate_s") is not None and ref.get("compile_s") is not None:
        tot = ref["generate_s"] + ref["compile_s"]
        cpu = (ref.get("generate_cpu_s") or 0) + (ref.get("compile_cpu_s") or 0)
        ok = tot < 10
        out.append(f"- dagc generation + compile < 10 s: {tot:.1f} s wall "
                   f"({ref['generate_s']:.1f} + {ref['compile_s']:.1f}; {cpu:.1f} s CPU) — "
                   f"**{'met' if ok else 'missed'}**")
    grid = sorted((r for r in runs if r["model"].startswith("grid_") and r["tool"] == "dagc"
                   and r["variant"] == "dense" and r["status"] == "ok"),
                  key=lambda r: r["nodes"])
    if len(grid) >= 2:
        per = [r["eval_us_median"] / r["nodes"] * 1000 for r in grid]
        spread = max(per) / min(per)
        ok = spread <= 1.5
        out.append("- evaluation time per node flat over the grid family: " +
                   ", ".join(f"{r['nodes']:,}: {p:.1f} ns" for r, p in zip(grid, per)) +
                   f" (max/min {spread:.2f}) — **{'met' if ok else 'missed'}** "
                   f"(flat taken as within 1.5×)")
        # per size, the faster of the plain and the streamed write
        store = {r["nodes"]: b for r in grid
                 if (b := best(runs, r["model"], "store_bound")) is not None}
        if store:
            out.append("  - the store bound (the faster of plain and streamed stores) per "
                       "node at the same sizes: " + ", ".join(
                f"{n:,}: {store[n]['eval_us_median'] / n * 1000:.1f} ns" for n in sorted(store)) +
                "; dagc ÷ store bound: " + ", ".join(
                f"{r['eval_us_median'] / store[r['nodes']]['eval_us_median']:.2f}"
                for r in grid if r["nodes"] in store))
    return out


def hand_goals(runs, model):
    """The goals of issue 13 on the hand model, from the figures of one run."""
    ref = reference(runs, model)
    if ref is None:
        return [f"- {model}: no dagc figure, goals not evaluated"]
    runs = same_run(runs, ref)
    d = ref["eval_us_median"]
    out = []
    gen, comp = ref.get("generate_s"), ref.get("compile_s")
    peak = ref.get("compile_maxrss_mb")
    if gen is not None and comp is not None:
        ok = gen + comp <= 10
        out.append(f"- generate + compile ≤ 10 s: {gen + comp:.1f} s wall ({gen:.1f} + "
                   f"{comp:.1f}; {(ref.get('generate_cpu_s') or 0) + (ref.get('compile_cpu_s') or 0):.1f}"
                   f" s CPU); {_fmt(ref.get('lines'))} lines, "
                   f"{(ref.get('bytes') or 0) / 1e6:.1f} MB — **{'met' if ok else 'missed'}**")
    if peak is not None:
        ok = peak <= 500
        out.append(f"- g++ ≤ 500 MB: {peak:,.0f} MB peak resident — "
                   f"**{'met' if ok else 'missed'}**")
    def flagged(tool):
        """The fastest row of a tool, or else its fastest timed row whose values
        differ from dagc's, with what to say about that."""
        r = best(runs, model, tool)
        if r is not None:
            return r, ""
        rows = [x for x in runs if x["model"] == model and x["tool"] == tool
                and x["status"] == "mismatch" and x["eval_us_median"] is not None]
        if not rows:
            return None, ""
        r = min(rows, key=lambda x: x["eval_us_median"])
        d2 = r.get("max_rel_diff_interpreted")
        return r, (f"; its values differ from dagc's by {r['max_rel_diff']:.1e} (over 1e-9)"
                   + (f", from the interpreted DAG's by {d2:.1e}" if d2 is not None else ""))

    hand, why = flagged("hand")
    if hand:
        ratio = d / hand["eval_us_median"]
        out.append(f"- Evaluate within 1.25× of the hand-written code: {ratio:.2f}× "
                   f"({d:.1f} vs {hand['eval_us_median']:.1f} µs{why}) — "
                   f"**{'met' if ratio <= 1.25 else 'missed'}**")
    for tool, name in (("symforce", "SymForce"), ("casadi", "CasADi"),
                       ("ceres_autodiff", "Ceres AutoDiff")):
        r, why = flagged(tool)
        if r is None:
            why = [x for x in runs if x["model"] == model and x["tool"] == tool]
            out.append(f"- faster than {name}: no figure in this run"
                       + (f" ({why[0]['status']})" if why else " (not run)"))
            continue
        ratio = r["eval_us_median"] / d
        label = ("" if r["variant"] == "dense" else
                 f", {_variant(r)}" if (tool, r["variant"]) in VARIANT_LABEL else
                 f", {r['variant']} build")
        out.append(f"- faster than {name}: {ratio:.2f}× ({r['eval_us_median']:.1f} µs{label}"
                   f"{why}) — **{'met' if ratio > 1 else 'missed'}**")
    return out


def order_study(runs):
    """The paper's topological-order claim: per model and run, the interpreted DAG in a
    recorded topological order against its on-demand visit, and dagc's code with and
    without the schedule pass."""
    lines = ["| run | model | nodes | interpreted on demand µs | topological µs | "
             "topological faster by | dagc dense µs | without schedule µs | "
             "schedule faster by |",
             "|---|---|---:|---:|---:|---:|---:|---:|---:|"]
    keys = sorted({(run_of(r), r["model"]) for r in runs
                   if r["variant"] in ("topological", "unscheduled")},
                  key=lambda k: (k[0], _model_key(k[1])))
    if not keys:
        return []

    def fig(run, model, tool, variant):
        # a timing comparison: a row whose values differ from dagc's in the last digits
        # (status mismatch, its max_rel_diff in the table) still has its time
        for r in runs:
            if (run_of(r), r["model"], r["tool"], r["variant"]) == (run, model, tool, variant) \
                    and r["status"] in ("ok", "mismatch") and r["eval_us_median"] is not None:
                return r
        return None

    for run, model in keys:
        cells = []
        nodes = None
        for tool, slow, fast in (("interpreted", "ondemand", "topological"),
                                 ("dagc", "unscheduled", "dense")):
            a, b = fig(run, model, tool, slow), fig(run, model, tool, fast)
            nodes = nodes or (a or b or {}).get("nodes")
            ta = _fmt(a["eval_us_median"]) if a else "—"
            tb = _fmt(b["eval_us_median"]) if b else "—"
            gain = (f"{100 * (1 - b['eval_us_median'] / a['eval_us_median']):+.1f} %"
                    if a and b else "—")
            cells.append((ta, tb, gain))
        (i0, i1, ig), (d0, d1, dg) = cells
        lines.append(f"| {run} | {model} | {_fmt(nodes)} | {i0} | {i1} | {ig} | {d1} | {d0} | "
                     f"{dg} |")
    lines += [""] + order_verdict(runs, keys, fig)
    return lines


def order_verdict(runs, keys, fig):
    """The paper's claim (a topological order alone, 35-45 % faster) against each
    measured pair: 'faster by' is 1 - ordered / unordered time, medians of one run."""
    out = []
    for tool, slow, fast, what in (
            ("interpreted", "ondemand", "topological",
             "the interpreted DAG replaying a recorded topological order instead of its "
             "on-demand recursion"),
            ("dagc", "unscheduled", "dense",
             "dagc's code with its schedule pass instead of without")):
        gains = []
        for run, model in keys:
            a, b = fig(run, model, tool, slow), fig(run, model, tool, fast)
            if a and b:
                gains.append((model, 100 * (1 - b["eval_us_median"] / a["eval_us_median"]),
                              100 * (1 - b["eval_us_min"] / a["eval_us_min"])))
        if not gains:
            continue
        within = [m for m, g, _ in gains if 35 <= g <= 45]
        above = [m for m, g, _ in gains if g > 45]
        verdict = ("reproduced on " + ", ".join(within) if within else "not reproduced")
        if above:
            verdict += "; more than 45 % on " + ", ".join(above)
        out.append(f"- {what}: " + ", ".join(f"{m} {g:+.1f} % (minimum {gm:+.1f} %)"
                                             for m, g, gm in gains) +
                   f" — the claim of 35–45 % (medians) is {verdict}.")
    return out


def table(runs):
    lines = ["| run | model | nodes | tool | variant | generate s | lines | compile s | "
             "g++ MB | eval µs median (min–max) ±rounds | ns/node | × dagc (same run) | max rel diff | "
             "status |",
             "|---|---|---:|---|---|---:|---:|---:|---:|---:|---:|---:|---:|---|"]
    for r in sorted(runs, key=lambda r: (run_of(r),) + _sort_key(r)):
        ref = reference(runs, r["model"], run_of(r))
        med = r["eval_us_median"]
        if r["status"] == "mismatch" and med is None:
            ev = "FAIL (values differ)"
            per = ratio = ""
        elif med is not None:
            ev = f"{_fmt(med)} ({_fmt(r['eval_us_min'])}–{_fmt(r['eval_us_max'])})"
            if r.get("spread") is not None:
                ev += f" ±{50 * r['spread']:.0f} %"
                if r["spread"] > WIDE_SPREAD:
                    ev += " **wide**"
            if r["status"] == "mismatch":
                ev += " (values differ)"
            per = _fmt(med / r["nodes"] * 1000) if r["nodes"] else ""
            ratio = f"{med / ref['eval_us_median']:.2f}" if ref else ""
        else:
            ev = per = ratio = ""
        status = r["status"]
        if status != "ok" and r.get("note"):
            lines_ = [x.strip() for x in r["note"].split("\n") if x.strip()]
            note = lines_[0][:70]
            if len(lines_) > 1:  # a step's stderr: its first words and its last line
                note = lines_[0].split(":")[0] + ": … " + lines_[-1][:70]
            note = note.replace("|", "/")
            status = f"{status}: {note}"
        diff = _diff(r)
        lines.append(f"| {run_of(r)} | {r['model']} | {_fmt(r['nodes'])} | {r['tool']} | "
                     f"{_variant(r)} | {_fmt(r['generate_s'])} | {_lines(r)} | "
                     f"{_fmt(r['compile_s'])} | {_fmt(r.get('compile_maxrss_mb'))} | "
                     f"{ev} | {per} | {ratio} | {diff} | {status} |")
    return lines


def plot(runs, path):
    try:
        import matplotlib
        matplotlib.use("Agg")
        import matplotlib.pyplot as plt
    except ImportError:
        return False
    series = {}
    for r in runs:
        if r["status"] != "ok" or r["eval_us_median"] is None or not r["nodes"]:
            continue
        if not r["model"].startswith("grid_"):
            continue
        series.setdefault((r["tool"], r["variant"]), []).append(
            (r["nodes"], r["eval_us_median"] * 1000 / r["nodes"]))
    if not series:
        return False        # no grid in these runs: nothing to draw
    fig, ax = plt.subplots(figsize=(8, 5.5))
    colors = {}
    keys = sorted(series, key=lambda k: (TOOL_ORDER.index(k[0]) if k[0] in TOOL_ORDER else 99,
                                         k[1]))
    for tool, variant in keys:
        pts = sorted(series[(tool, variant)])
        label = tool if variant == "dense" else f"{tool} ({variant})"
        style = "--" if variant != "dense" else "-"
        (line,) = ax.plot([p[0] for p in pts], [p[1] for p in pts], style, marker="o",
                          label=label)
        colors[(tool, variant)] = line.get_color()
    face = [r for r in runs if r["model"] == "face" and r["status"] == "ok"
            and r["eval_us_median"] is not None]
    for k, r in enumerate(face):
        ax.scatter([r["nodes"]], [r["eval_us_median"] * 1000 / r["nodes"]], marker="*", s=110,
                   color=colors.get((r["tool"], r["variant"]), "black"), edgecolors="black",
                   linewidths=0.5, zorder=5, label="face model (star, tool's colour)" if k == 0 else None)
    ax.set_xscale("log")
    ax.set_yscale("log")
    ax.set_xlabel("normal nodes (grid family)")
    ax.set_ylabel("positions + Jacobian, ns per node (median of calls)")
    ax.set_title("Positions + Jacobian: time per node against model size")
    ax.grid(True, which="both", alpha=0.3)
    ax.legend(fontsize=8, loc="upper left", bbox_to_anchor=(1.01, 1.0))
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return True


def _row(runs, model, tool, variant):
    rows = [r for r in runs if r["model"] == model and r["tool"] == tool
            and r["variant"] == variant]
    ok = [r for r in rows if r["status"] == "ok"]
    return (ok or rows or [None])[0]


def _cell(r, nodes=None):
    """A row's time (per node when `nodes`), or why there is none."""
    if r is None:
        return "not run"
    if r["status"] == "ok" and r["eval_us_median"] is not None:
        v = r["eval_us_median"] * 1000 / nodes if nodes else r["eval_us_median"]
        return _fmt(v)
    if r["status"] in ("timeout", "memory"):
        step = "generation" if r.get("compile_s") is None else "compile"
        return f"{r['status']} ({step}, caps {r.get('time_cap_s', 0):.0f} s / {r.get('mem_cap_gb')} GB)"
    return r["status"]


def model_table(runs, model):
    """One model, tool by tool (README): times, sizes, the ratio within the run."""
    ref = reference(runs, model)
    out = ["| tool | variant | generate s | lines | compile s (g++ MB) | eval µs median "
           "(min–max) | × dagc | max rel diff |", "|---|---|---:|---:|---:|---:|---:|---:|"]
    for r in sorted((r for r in runs if r["model"] == model), key=_sort_key):
        med = r["eval_us_median"]
        timed = med is not None and r["status"] in ("ok", "mismatch")
        ev = (f"{_fmt(med)} ({_fmt(r['eval_us_min'])}–{_fmt(r['eval_us_max'])})"
              if timed else _cell(r))
        if timed and r["status"] == "mismatch":
            ev += " (values differ)"
        ratio = (f"{med / ref['eval_us_median']:.2f}" if ref and med and timed
                 and run_of(r) == run_of(ref) else "" if run_of(r) == run_of(ref or r)
                 else f"(run {run_of(r)})")
        diff = _diff(r) or "—"
        comp = _fmt(r["compile_s"])
        if r.get("compile_maxrss_mb"):
            comp += f" ({r['compile_maxrss_mb']:,.0f})"
        out.append(f"| {r['tool']} | {_variant(r)} | {_fmt(r['generate_s'])} | "
                   f"{_lines(r)} | {comp} | {ev} | {ratio} | {diff} |")
    return out


def readme_tables(runs):
    """The tables of tests/bench/README.md: the face and the hand model, tool by tool,
    the grid family in ns per node (each row from one run, named), the order study."""
    out = model_table(runs, "face")
    for h in sorted({r["model"] for r in runs if r["model"].startswith("hand")}):
        out += ["", f"{h}:", ""] + model_table(runs, h)
    cols = [("dagc", "dense"), ("dagc", "sparse"), ("dagc", "staged"), ("hand", "dense"),
            ("store_bound", "dense"), ("store_bound", "streamed"), ("casadi", "dense"),
            ("symforce", "dense"), ("ceres_autodiff", "dense"), ("interpreted", "dense")]
    grids = sorted({r["model"] for r in runs if r["model"].startswith("grid_")},
                   key=_model_key)
    out += ["", "| nodes | " + " | ".join(f"{t} {v}" for t, v in cols) +
            " | dagc generate + compile s | dagc lines | run |",
            "|---:|" + "---:|" * (len(cols) + 2) + "---|"]
    for g in grids:
        d = reference(runs, g) or _row(runs, g, "dagc", "dense")
        n = d["nodes"] if d else None
        mine = same_run(runs, d) if d else runs      # one run per row
        cells = []
        for t, v in cols:
            r = _row(mine, g, t, v)
            o0 = _row(mine, g, t, "dense_O0")
            cell = _cell(r, n)
            if (r is None or r["status"] != "ok") and o0 is not None:
                cell += f"; -O0: {_cell(o0, n)}"
            cells.append(cell)
        gc = (f"{d['generate_s']:.2f} + {d['compile_s']:.2f}"
              if d and d.get("generate_s") is not None and d.get("compile_s") is not None else "")
        out.append(f"| {_fmt(n)} | " + " | ".join(cells) +
                   f" | {gc} | {_fmt(d['lines']) if d else ''} | {run_of(d) if d else ''} |")
    study = order_study(runs)
    if study:
        out += [""] + study
    return out


def write_report(out):
    with open(os.path.join(out, "results.json")) as f:
        data = json.load(f)
    runs = data["runs"]
    m = data["machine"]
    caps = {}
    for r in sorted(runs, key=_sort_key):
        key = (r.get("time_cap_s", m.get("time_cap_s")), r.get("mem_cap_gb", m.get("mem_cap_gb")))
        caps.setdefault(key, [])
        if r["model"] not in caps[key]:
            caps[key].append(r["model"])
    cap_text = "; ".join(f"{t:.0f} s and {g:g} GB" + (f" ({', '.join(ms)})" if len(caps) > 1 else "")
                         for (t, g), ms in caps.items())
    machines = data.get("machines") or {run_of(runs[0]) if runs else "": m}
    md = [f"# Benchmark results ({m.get('date', '')})", "",
          f"Machine: {m.get('cpu')}, {m.get('cores')} cores, {m.get('memory_gb')} GB; "
          f"{m.get('compiler')}; flags `{m.get('flags')}`; caps per generation/compile "
          f"step (wall time, address space): {cap_text}.", "",
          m.get("timing", ""), "",
          "Runs (ratios and goals only ever compare rows of one run): " + "; ".join(
              f"`{k}` (load average at start "
              f"{', '.join(f'{x:.1f}' for x in v.get('load_average_at_start', []))})"
              for k, v in sorted(machines.items())) + ".",
          "", "## Goals (face model)", ""]
    md += goals(runs)
    hands = sorted({r["model"] for r in runs if r["model"].startswith("hand")})
    for h in hands:
        md += ["", f"## Goals ({h} model)", ""] + hand_goals(runs, h)
    study = order_study(runs)
    if study:
        md += ["", "## The topological order (the paper's 35–45 % claim)", ""] + study
    md += ["", "## All runs", ""] + table(runs)
    md += [""]
    if plot(runs, os.path.join(out, "time_per_node.png")):
        md += ["![time per node](time_per_node.png)", ""]
    with open(os.path.join(out, "results.md"), "w") as f:
        f.write("\n".join(md))


if __name__ == "__main__":
    args = sys.argv[1:]
    out_dir = next((a for a in args if not a.startswith("--")), os.path.join(
        os.path.dirname(os.path.abspath(__file__)), "..", "..", "build", "bench"))
    if "--readme" in args:       # print the README's tables
        with open(os.path.join(out_dir, "results.json")) as f:
            print("\n".join(readme_tables(json.load(f)["runs"])))
    else:
        write_report(out_dir)
