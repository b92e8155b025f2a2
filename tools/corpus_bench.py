"""Issue 23's goals for dagc-track-corpus (spec/corpus.md), measured on 8 face-synth clips.

2 workers against 1 (clips per minute), a worker killed mid-run (every clip done once,
tracks identical to face-tracker's alone), a rerun after it finished (nothing tracked,
its time) and the overhead per clip beyond face-tracker itself. Not a test: figures, with
the machine's load while they were taken.
    .venv/bin/python tools/corpus_bench.py [--frames N] [--clips N] [--out FILE.json]
"""
import argparse
import csv
import json
import os
import signal
import subprocess
import sys
import tempfile
import time

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
BIN = os.path.join(ROOT, "build", "bin")
PY = os.path.join(ROOT, ".venv", "bin", "python")


def load():
    return round(os.getloadavg()[0], 1)


def cpu_children():
    t = os.times()
    return t.children_user + t.children_system


def timed(command, **kw):
    start, cpu = time.perf_counter(), cpu_children()
    proc = subprocess.run(command, capture_output=True, text=True, **kw)
    if proc.returncode != 0:
        sys.exit(f"corpus_bench: {' '.join(command)} failed:\n{proc.stderr}")
    return time.perf_counter() - start, cpu_children() - cpu


def corpus(clips_dir, *extra):
    return [PY, "-m", "dagc.corpus", clips_dir, "--no-progress", "-q", *extra]


def read(path):
    with open(path, "rb") as f:
        return f.read()


def main():
    import distributed

    p = argparse.ArgumentParser(prog="tools/corpus_bench.py")
    p.add_argument("--frames", type=int, default=60)
    p.add_argument("--clips", type=int, default=8)
    p.add_argument("--out", help="the figures as JSON")
    args = p.parse_args()
    figures = {"clips": args.clips, "frames_per_clip": args.frames, "size": "320x240", "cores": os.cpu_count()}
    with tempfile.TemporaryDirectory(prefix="corpus-bench-") as tmp:
        clips_dir = os.path.join(tmp, "clips")
        os.makedirs(clips_dir)
        names = [f"clip{i}" for i in range(args.clips)]
        for i, name in enumerate(names):
            subprocess.run([os.path.join(BIN, "face-synth"), "--output", os.path.join(clips_dir, name + ".avi"),
                            "--truth", os.path.join(tmp, name + ".truth.jsonl"), "--frames", str(args.frames),
                            "--size", "320x240", "--seed", str(i + 1)], check=True, capture_output=True)
        figures["load_before"] = load()

        # face-tracker alone, one clip after the other: the reference tracks and times.
        alone, alone_seconds = {}, {}
        t_alone = cpu_alone = 0.0
        for name in names:
            wall, cpu = timed([os.path.join(BIN, "face-tracker"), "--input", os.path.join(clips_dir, name + ".avi"),
                               "--output", os.path.join(tmp, name + ".alone.jsonl"), "--no-display"])
            alone[name] = read(os.path.join(tmp, name + ".alone.jsonl"))
            alone_seconds[name] = wall
            t_alone += wall
            cpu_alone += cpu
        figures["alone"] = {"seconds": round(t_alone, 2), "cpu_seconds": round(cpu_alone, 2), "load": load()}

        def identical(out):
            return all(read(os.path.join(out, n + ".jsonl")) == alone[n] for n in names)

        for workers in (1, 2):
            out = os.path.join(tmp, f"out{workers}")
            wall, cpu = timed(corpus(clips_dir, "-o", out, "--workers", str(workers)))
            # The trackers' own wall time inside the run, from the manifests.
            inside = sum(json.load(open(os.path.join(out, n + ".manifest.json")))["seconds"] for n in names)
            figures[f"workers_{workers}"] = {
                "seconds": round(wall, 2), "clips_per_minute": round(60 * args.clips / wall, 1),
                "cpu_seconds": round(cpu, 2), "tracker_seconds": round(inside, 2),
                "identical": identical(out), "load": load()}
        figures["speedup_2_vs_1"] = round(figures["workers_1"]["seconds"] / figures["workers_2"]["seconds"], 2)

        # The cluster's start and stop on its own (as dagc-track-corpus starts it), to tell
        # it from the per-clip overhead.
        start = time.perf_counter()
        with distributed.LocalCluster(n_workers=1, threads_per_worker=1, processes=False, dashboard_address=":0") as c, \
                distributed.Client(c):
            pass
        figures["local_cluster_start_stop_seconds"] = round(time.perf_counter() - start, 2)
        # One clip alone through dagc-track-corpus: the run's fixed cost (Python, Dask, the
        # cluster), and from the 8-clip run the cost each further clip adds.
        wall, _ = timed(corpus(os.path.join(clips_dir, names[0] + ".avi"), "-o", os.path.join(tmp, "single"),
                               "--workers", "1"))
        figures["one_clip_run_seconds"] = round(wall, 2)
        figures["fixed_cost_seconds"] = round(wall - alone_seconds[names[0]], 2)
        figures["marginal_overhead_per_clip_seconds"] = round(
            (figures["workers_1"]["seconds"] - wall - (t_alone - alone_seconds[names[0]])) / (args.clips - 1), 3)
        # Overhead beyond face-tracker alone: the 1-worker run less the trackers alone, per clip.
        one = figures["workers_1"]["seconds"]
        figures["overhead_per_clip_seconds"] = round((one - t_alone) / args.clips, 3)
        figures["overhead_per_clip_cpu_seconds"] = round(
            (figures["workers_1"]["cpu_seconds"] - cpu_alone) / args.clips, 3)
        figures["overhead_per_clip_without_cluster_start_seconds"] = round(
            (one - t_alone - figures["local_cluster_start_stop_seconds"]) / args.clips, 3)

        # A worker killed mid-run, on a cluster of 2 that the bench holds.
        out = os.path.join(tmp, "killed")
        with distributed.LocalCluster(n_workers=2, threads_per_worker=1, processes=True, dashboard_address=":0") as c, \
                distributed.Client(c) as client:
            run = subprocess.Popen(corpus(clips_dir, "-o", out, "--scheduler", c.scheduler_address), stdout=subprocess.PIPE,
                                   stderr=subprocess.PIPE, text=True)
            deadline = time.monotonic() + 600
            victim, killed_clip = None, None
            while victim is None and time.monotonic() < deadline:
                for worker, keys in client.processing().items():
                    mid = [k for k in keys if str(k).startswith(f"track-{names[args.clips // 2]}-")]
                    if mid:
                        victim, killed_clip = worker, names[args.clips // 2]
                time.sleep(0.02)
            os.kill(client.run(os.getpid, workers=[victim])[victim], signal.SIGKILL)
            _, err = run.communicate()
            rows = list(csv.DictReader(open(os.path.join(out, "summary.csv"))))
            figures["worker_killed"] = {
                "exit_status": run.returncode, "killed_while_tracking": killed_clip,
                "rows": len(rows), "clips_done": sum(r["status"] == "done" for r in rows),
                "each_clip_once": sorted(r["clip"] for r in rows) == names,
                "identical": identical(out), "load": load()}
            manifests = {n: read(os.path.join(out, n + ".manifest.json")) for n in names}

        # The rerun of that finished run: nothing tracked again, no cluster.
        wall, _ = timed(corpus(clips_dir, "-o", out))
        rows = list(csv.DictReader(open(os.path.join(out, "summary.csv"))))
        figures["rerun"] = {"seconds": round(wall, 2), "clips_skipped": sum(r["status"] == "skipped" for r in rows),
                            "manifests_unchanged": all(read(os.path.join(out, n + ".manifest.json")) == manifests[n]
                                                       for n in names), "load": load()}
        figures["load_after"] = load()

    goals = [
        ("2 workers vs 1, clips per minute >= 1.8x", figures["speedup_2_vs_1"] >= 1.8, f"{figures['speedup_2_vs_1']}x"),
        ("a worker killed: every clip done once, tracks identical",
         figures["worker_killed"]["clips_done"] == args.clips and figures["worker_killed"]["each_clip_once"]
         and figures["worker_killed"]["identical"], f"{figures['worker_killed']['clips_done']}/{args.clips} done"),
        ("rerun: no clip tracked again, <= 2 s",
         figures["rerun"]["clips_skipped"] == args.clips and figures["rerun"]["seconds"] <= 2, f"{figures['rerun']['seconds']} s"),
        ("overhead per clip <= 0.5 s", figures["overhead_per_clip_seconds"] <= 0.5,
         f"{figures['overhead_per_clip_seconds']} s ({figures['overhead_per_clip_without_cluster_start_seconds']} s "
         f"without the cluster's start; CPU {figures['overhead_per_clip_cpu_seconds']} s; "
         f"each clip past the first {figures['marginal_overhead_per_clip_seconds']} s)"),
    ]
    figures["goals"] = {g: {"met": met, "figure": fig} for g, met, fig in goals}
    print(json.dumps(figures, indent=1))
    if args.out:
        with open(args.out, "w") as f:
            json.dump(figures, f, indent=1)
            f.write("\n")


if __name__ == "__main__":
    main()
