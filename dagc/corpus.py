"""dagc-track-corpus: face-tracker over a corpus of videos, on Dask distributed.

`python -m dagc.corpus SOURCE... -o OUT` tracks every clip with `build/bin/face-tracker`
on a Dask cluster (a LocalCluster of one single-threaded worker per core, a running
scheduler with `--scheduler ADDRESS`, or SLURM/PBS through dask-jobqueue) and writes per
clip a track (exactly face-tracker's `--output`), optionally its overlay and plot, a
manifest, and for the run `summary.csv` and `summary.svg`. spec/corpus.md is the contract.

Nothing is lost and nothing done twice: a clip's outputs are written under temporary names
in the output folder and renamed into place, its manifest last; a clip whose manifest
matches its input's content hash and the settings is skipped (by the client before any
cluster starts, and by the task itself, so a task retried after its worker died once the
clip was finished does not track it again); Dask retries a clip whose worker dies, up to
`--retries` times; a clip that fails is a row of the summary with its error.
"""

from __future__ import annotations

import argparse
import contextlib
import csv
import ctypes
import glob
import hashlib
import importlib.util
import json
import logging
import os
import shutil
import signal
import socket
import subprocess
import sys
import threading
import time
import uuid
from dataclasses import dataclass, field
from xml.sax.saxutils import escape

PROGRAM = "dagc-track-corpus"
MANIFEST_FORMAT = 1
VIDEO_EXTENSIONS = (".avi", ".mp4", ".mkv", ".mov", ".m4v", ".mpg", ".mpeg", ".webm", ".wmv", ".flv",
                    ".ogv", ".3gp")
# face-tracker options that this tool sets itself for every clip.
MANAGED_OPTIONS = ("--input", "--camera", "--output", "--overlay", "--plot", "--times", "--no-display",
                   "--help", "-h")
# Where the tasks' temporary files live, inside the output folder (same filesystem, so a
# rename into place is atomic).
TEMP_FOLDER = ".dagc-corpus-tmp"
# Each tracker single-threaded: one worker per core is then one core per clip.
SINGLE_THREAD_ENV = {"OMP_NUM_THREADS": "1", "OPENBLAS_NUM_THREADS": "1", "OPENCV_FOR_THREADS_NUM": "1"}
# A task's temporary folder this old is left over from a worker that died.
STALE_SECONDS = 24 * 3600
OUTPUT_SUFFIXES = {"track": ".jsonl", "overlay": ".overlay.avi", "plot": ".plot.png"}
CHECKOUT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))


class UsageError(Exception):
    """A mistake on the command line: one line on stderr, exit status 2."""


class TrackerKilled(Exception):
    """face-tracker ended by a signal (the out-of-memory killer, an operator): Dask retries the clip."""


class RunError(Exception):
    """The run cannot go on (the scheduler cannot be reached, ...): one line, exit status 1."""


@dataclass(frozen=True)
class Clip:
    name: str   # the outputs' stem inside the output folder, with '/' for subfolders
    path: str   # the input video, absolute


@dataclass
class Result:
    """One row of the summary."""
    clip: str
    input: str
    status: str  # done | skipped | failed | interrupted
    frames: int = 0
    tracked: int = 0
    seconds: float = 0.0
    worker: str = ""
    error: str = ""

    @property
    def tracked_fraction(self) -> float:
        return self.tracked / self.frames if self.frames else 0.0

    @property
    def fps(self) -> float:
        return self.frames / self.seconds if self.seconds > 0 else 0.0


# ---------------------------------------------------------------------------- inputs

def find_clips(sources: list[str]) -> list[Clip]:
    """The clips named by folders (searched recursively), globs, videos and list files."""
    paths: list[str] = []
    for source in sources:
        if any(c in source for c in "*?["):
            matches = sorted(m for m in glob.glob(source, recursive=True) if os.path.isfile(m))
            if not matches:
                raise UsageError(f"'{source}' matches no file")
            paths += matches
        elif os.path.isdir(source):
            found = []
            for folder, subfolders, files in os.walk(source):
                subfolders[:] = sorted(d for d in subfolders if not d.startswith("."))
                found += [os.path.join(folder, f) for f in files if f.lower().endswith(VIDEO_EXTENSIONS)]
            if not found:
                raise UsageError(f"{source}: no video in this folder ({', '.join(VIDEO_EXTENSIONS)})")
            paths += sorted(found)
        elif os.path.isfile(source) and source.lower().endswith(VIDEO_EXTENSIONS):
            paths.append(source)
        elif os.path.isfile(source):
            paths += read_list(source)
        else:
            raise UsageError(f"{source}: no such file, folder or matching glob")
    unique, seen = [], set()
    for p in paths:
        real = os.path.realpath(p)
        if real not in seen:
            seen.add(real)
            unique.append(os.path.abspath(p))
    if not unique:
        raise UsageError("no clip to track")
    return name_clips(unique)


def read_list(path: str) -> list[str]:
    """A list file: one video a line, relative to the list's folder; blank lines and # comments."""
    try:
        with open(path, encoding="utf-8") as f:
            lines = f.read().splitlines()
    except (OSError, UnicodeDecodeError) as e:
        raise UsageError(f"{path}: cannot read as a list of videos ({e.__class__.__name__})") from None
    base = os.path.dirname(os.path.abspath(path))
    return [os.path.join(base, line.strip()) for line in lines if line.strip() and not line.lstrip().startswith("#")]


def name_clips(paths: list[str]) -> list[Clip]:
    """Names relative to the inputs' common folder, without the extension (with it where two collide)."""
    root = os.path.commonpath([os.path.dirname(p) for p in paths])
    rel = [os.path.relpath(p, root).replace(os.sep, "/") for p in paths]
    stems = [os.path.splitext(r)[0] for r in rel]
    return [Clip(stem if stems.count(stem) == 1 else r, p) for stem, r, p in zip(stems, rel, paths)]


def find_tracker(given: str | None, remote: bool) -> str:
    """--tracker, else the checkout's build/bin/face-tracker, else face-tracker on PATH."""
    if given:
        path = os.path.abspath(given)
        if not remote and not (os.path.isfile(path) and os.access(path, os.X_OK)):
            raise UsageError(f"--tracker {given}: no such executable")
        return path
    for candidate in (os.path.join(CHECKOUT, "build", "bin", "face-tracker"), shutil.which("face-tracker")):
        if candidate and os.path.isfile(candidate) and os.access(candidate, os.X_OK):
            return os.path.abspath(candidate)
    raise UsageError(f"no face-tracker in {os.path.join(CHECKOUT, 'build', 'bin')} nor on PATH "
                     "(build it with tools/setup, or give --tracker PATH)")


# ---------------------------------------------------------------------------- manifests

def file_sha256(path: str) -> str:
    h = hashlib.sha256()
    with open(path, "rb") as f:
        for block in iter(lambda: f.read(1 << 20), b""):
            h.update(block)
    return h.hexdigest()


_tracker_hashes: dict[tuple, str] = {}


def tracker_sha256(path: str) -> str:
    """The binary's hash, cached per process by (path, size, mtime)."""
    st = os.stat(path)
    key = (path, st.st_size, st.st_mtime_ns)
    if key not in _tracker_hashes:
        _tracker_hashes[key] = file_sha256(path)
    return _tracker_hashes[key]


def output_path(out_dir: str, name: str, kind: str) -> str:
    return os.path.join(out_dir, *name.split("/")) + OUTPUT_SUFFIXES[kind]


def manifest_path(out_dir: str, name: str) -> str:
    return os.path.join(out_dir, *name.split("/")) + ".manifest.json"


def read_manifest(out_dir: str, name: str) -> dict | None:
    try:
        with open(manifest_path(out_dir, name), encoding="utf-8") as f:
            manifest = json.load(f)
        return manifest if isinstance(manifest, dict) and manifest.get("format") == MANIFEST_FORMAT else None
    except (OSError, ValueError):
        return None


def manifest_matches(manifest: dict | None, out_dir: str, name: str, input_sha: str, settings: dict) -> bool:
    """True when the clip's outputs are those of this input and these settings, unchanged on disk."""
    if not manifest or manifest.get("input_sha256") != input_sha or manifest.get("settings") != settings:
        return False
    outputs = manifest.get("outputs", {})
    if set(outputs) != set(wanted_outputs(settings)):
        return False
    for kind, recorded in outputs.items():
        path = output_path(out_dir, name, kind)
        try:
            if os.path.getsize(path) != recorded["size"] or file_sha256(path) != recorded["sha256"]:
                return False
        except (OSError, KeyError, TypeError):
            return False
    return True


def wanted_outputs(settings: dict) -> list[str]:
    return ["track"] + [kind for kind in ("overlay", "plot") if settings.get(kind)]


def result_from_manifest(clip: Clip, manifest: dict, status: str) -> Result:
    return Result(clip.name, clip.path, status, manifest.get("frames", 0), manifest.get("tracked", 0),
                  manifest.get("seconds", 0.0), manifest.get("worker", ""))


def write_atomically(path: str, text: str, temp_dir: str) -> None:
    temp = os.path.join(temp_dir, os.path.basename(path) + ".part")
    with open(temp, "w", encoding="utf-8") as f:
        f.write(text)
        f.flush()
        os.fsync(f.fileno())
    os.replace(temp, path)


# ---------------------------------------------------------------------------- the task

# The trackers that workers in this process are running (the local cluster's).
_running: set[subprocess.Popen] = set()
_running_lock = threading.Lock()


# prctl looked up here, not in the forked child: a dlopen there could wait for ever on a
# loader lock that another thread of the worker held at the fork.
try:
    _prctl = ctypes.CDLL(None, use_errno=True).prctl
except (OSError, AttributeError):  # not Linux: trackers then outlive a killed worker
    _prctl = None
_PR_SET_PDEATHSIG = 1


def _die_with_parent() -> None:
    """In the tracker's process: SIGKILL when the worker's thread that started it dies."""
    if _prctl is not None:
        _prctl(_PR_SET_PDEATHSIG, int(signal.SIGKILL))


def _worker_name() -> str:
    try:
        from distributed import get_worker
        return get_worker().address
    except (ImportError, ValueError):
        return socket.gethostname()


def track_clip(clip: Clip, out_dir: str, tracker: str, settings: dict, input_sha: str) -> Result:
    """Runs on a worker: one clip tracked and its outputs put in place, or why it failed.

    Failures of the clip are results, not exceptions: the summary reports them, and Dask
    retries only what it should, a clip whose worker died or whose tracker was killed
    (TrackerKilled).
    """
    worker = _worker_name()
    manifest = read_manifest(out_dir, clip.name)
    if manifest_matches(manifest, out_dir, clip.name, input_sha, settings):
        # A retry of a clip finished by a worker that died before saying so.
        return result_from_manifest(clip, manifest, "done")
    if not (os.path.isfile(tracker) and os.access(tracker, os.X_OK)):
        return Result(clip.name, clip.path, "failed", worker=worker,
                      error=f"worker {worker} has no face-tracker at {tracker} (--tracker gives its path on the workers)")
    if settings["tracker_sha256"] not in (None, tracker_sha256(tracker)):
        return Result(clip.name, clip.path, "failed", worker=worker,
                      error=f"worker {worker}: {tracker} is not the face-tracker the client has (another build)")
    temp_root = os.path.join(out_dir, TEMP_FOLDER)
    temp = os.path.join(temp_root, clip.name.replace("/", "__") + "-" + uuid.uuid4().hex[:12])
    os.makedirs(temp)
    try:
        files = {kind: os.path.join(temp, kind + OUTPUT_SUFFIXES[kind]) for kind in wanted_outputs(settings)}
        command = [tracker, "--input", clip.path, "--output", files["track"], "--no-display"]
        for kind in ("overlay", "plot"):
            if kind in files:
                command += ["--" + kind, files[kind]]
        command += settings["tracker_args"]
        env = {k: v for k, v in os.environ.items() if k != "DISPLAY"}
        env.update(SINGLE_THREAD_ENV)
        start = time.perf_counter()
        proc = subprocess.Popen(command, stdin=subprocess.DEVNULL, stdout=subprocess.DEVNULL,
                                stderr=subprocess.PIPE, env=env, preexec_fn=_die_with_parent)
        with _running_lock:
            _running.add(proc)
        try:
            _, stderr = proc.communicate()
        finally:
            with _running_lock:
                _running.discard(proc)
        seconds = time.perf_counter() - start
        if proc.returncode < 0:
            # Not the clip's fault, as a worker's death is not: tried again (submit's retries).
            raise TrackerKilled(f"face-tracker killed by signal {signal.Signals(-proc.returncode).name} on {worker}")
        if proc.returncode != 0:
            return Result(clip.name, clip.path, "failed", seconds=seconds, worker=worker,
                          error=tracker_error(proc.returncode, stderr.decode("utf-8", "replace")))
        frames = tracked = 0
        with open(files["track"], encoding="utf-8") as f:
            for line in f:
                frames += 1
                tracked += json.loads(line).get("status") == "tracking"
        outputs = {kind: {"sha256": file_sha256(path), "size": os.path.getsize(path)} for kind, path in files.items()}
        os.makedirs(os.path.dirname(manifest_path(out_dir, clip.name)), exist_ok=True)
        for kind, path in files.items():
            os.replace(path, output_path(out_dir, clip.name, kind))
        manifest = {"format": MANIFEST_FORMAT, "input": clip.path, "input_sha256": input_sha,
                    "settings": settings, "outputs": outputs, "frames": frames, "tracked": tracked,
                    "seconds": round(seconds, 3), "worker": worker}
        # Last: a manifest says the clip is finished.
        write_atomically(manifest_path(out_dir, clip.name), json.dumps(manifest, indent=1, sort_keys=True) + "\n", temp)
        return Result(clip.name, clip.path, "done", frames, tracked, seconds, worker)
    finally:
        shutil.rmtree(temp, ignore_errors=True)


def stop_trackers() -> None:
    """Ctrl-C with workers in this process: their trackers are stopped, not waited for."""
    with _running_lock:
        for proc in _running:
            with contextlib.suppress(OSError):
                proc.kill()


def tracker_error(returncode: int, stderr: str) -> str:
    lines = [line for line in stderr.splitlines() if line.strip()]
    said = [line for line in lines if line.startswith("face-tracker: error:")]
    if said:
        return said[-1].removeprefix("face-tracker: error:").strip()
    if returncode < 0:
        return f"face-tracker killed by signal {signal.Signals(-returncode).name}"
    return f"face-tracker exited with status {returncode}" + (f": {lines[-1]}" if lines else "")


# ---------------------------------------------------------------------------- the run

@dataclass
class Plan:
    clips: list[Clip]
    out_dir: str
    tracker: str
    settings: dict
    results: dict[str, Result] = field(default_factory=dict)  # by clip name
    pending: list[tuple[Clip, str]] = field(default_factory=list)  # with the input's hash


def plan_run(clips: list[Clip], out_dir: str, tracker: str, settings: dict) -> Plan:
    """Hashes every input; a clip whose manifest matches is skipped, one that cannot be read fails."""
    plan = Plan(clips, out_dir, tracker, settings)
    for clip in clips:
        try:
            input_sha = file_sha256(clip.path)
        except OSError as e:
            plan.results[clip.name] = Result(clip.name, clip.path, "failed",
                                             error=f"{clip.path}: {e.strerror or 'cannot read'}")
            continue
        manifest = read_manifest(out_dir, clip.name)
        if manifest_matches(manifest, out_dir, clip.name, input_sha, settings):
            plan.results[clip.name] = result_from_manifest(clip, manifest, "skipped")
        else:
            plan.pending.append((clip, input_sha))
    return plan


def open_cluster(args, stack):
    """A Client on the cluster the options name; its shutdown is pushed onto `stack`."""
    import dask
    from distributed import Client, LocalCluster

    # A clip whose worker dies is given to another one, at most --retries times (the
    # scheduler's own setting when it is not ours).
    dask.config.set({"distributed.scheduler.allowed-failures": args.retries})
    if args.scheduler:
        try:
            client = Client(args.scheduler, timeout=f"{args.connect_timeout}s")
        except (OSError, TimeoutError, ValueError) as e:
            raise RunError(f"cannot reach the scheduler at {args.scheduler} "
                           f"(waited {args.connect_timeout:g} s: {e.__class__.__name__})") from None
        stack.callback(client.close)
        return client
    if args.cluster in ("slurm", "pbs"):
        import dask_jobqueue  # an optional dependency: parse_args checked that it is there
        kind = dask_jobqueue.SLURMCluster if args.cluster == "slurm" else dask_jobqueue.PBSCluster
        options = {"cores": 1, "processes": 1, "memory": args.memory, "walltime": args.walltime,
                   "job_script_prologue": [f"export {k}={v}" for k, v in SINGLE_THREAD_ENV.items()]}
        if args.queue:
            options["queue"] = args.queue
        if args.account:
            options["account"] = args.account
        cluster = kind(**options)
        stack.callback(cluster.close)
        cluster.scale(jobs=args.jobs)
    else:
        # Workers in this process by default: the work is in the trackers' own processes,
        # and a worker process of its own costs seconds to start (--worker-processes).
        # A free port for the dashboard: another cluster on the machine may have 8787.
        cluster = LocalCluster(n_workers=args.workers or os.cpu_count() or 1, threads_per_worker=1,
                               processes=args.worker_processes, dashboard_address=":0")
        stack.callback(cluster.close)
    client = Client(cluster)
    stack.callback(client.close)
    return client


def _has_bokeh() -> bool:
    try:
        import bokeh  # noqa: F401  (the dashboard needs it)
        return True
    except ImportError:
        return False


def dashboard_address(client, local: bool) -> str | None:
    """The dashboard's link when it has one (without bokeh a local scheduler serves only a notice)."""
    if local and not _has_bokeh():
        return None
    try:
        if "dashboard" in client.scheduler_info().get("services", {}):
            return client.dashboard_link
    except Exception:  # an old scheduler: no dashboard to show
        pass
    return None


def run_pending(plan: Plan, args, say) -> bool:
    """Tracks the pending clips on the cluster; False when interrupted (Ctrl-C)."""
    from distributed import as_completed, progress

    with contextlib.ExitStack() as stack:
        client = open_cluster(args, stack)
        link = dashboard_address(client, local=not args.scheduler and args.cluster == "local")
        workers = len(client.scheduler_info().get("workers", {}))
        say(f"{len(plan.pending)} clips to track on {workers} workers" + (f"; dashboard: {link}" if link else ""))
        futures = {}
        for clip, input_sha in plan.pending:
            digest = hashlib.sha256(f"{clip.path}\0{input_sha}\0{json.dumps(plan.settings)}".encode()).hexdigest()
            key = f"track-{clip.name}-{digest[:16]}"  # the clip's name on the dashboard
            future = client.submit(track_clip, clip, plan.out_dir, plan.tracker, plan.settings, input_sha,
                                   key=key, pure=False, retries=args.retries)
            futures[future] = clip
        try:
            if args.progress:
                progress(list(futures), multi=False)
                print(file=sys.stdout, flush=True)
            for future in as_completed(list(futures)):
                clip = futures[future]
                plan.results[clip.name] = collect(future, clip)
                if not args.progress:
                    r = plan.results[clip.name]
                    say(f"{r.status} {clip.name}" + (f": {r.error}" if r.error else f" ({r.frames} frames)"))
        except KeyboardInterrupt:
            # What Dask logs about the tasks cancelled below says nothing the summary does not.
            logging.getLogger("distributed").setLevel(logging.CRITICAL)
            stop_trackers()
            if args.progress:
                print(flush=True)  # past the bar's line
            for clip, input_sha in plan.pending:
                if clip.name in plan.results and plan.results[clip.name].status != "failed":
                    continue
                # Finished on a worker but not yet heard of here: its manifest says so.
                manifest = read_manifest(plan.out_dir, clip.name)
                if manifest_matches(manifest, plan.out_dir, clip.name, input_sha, plan.settings):
                    plan.results[clip.name] = result_from_manifest(clip, manifest, "done")
                else:
                    plan.results[clip.name] = Result(clip.name, clip.path, "interrupted")
            with contextlib.suppress(Exception):
                client.cancel(list(futures))
            return False
    return True


def collect(future, clip: Clip) -> Result:
    from distributed import KilledWorker

    try:
        return future.result()
    except KilledWorker:
        return Result(clip.name, clip.path, "failed",
                      error="its worker died every time it was tracked (the scheduler's allowed-failures)")
    except TrackerKilled as e:
        return Result(clip.name, clip.path, "failed", error=f"{e}, every time it was tracked (--retries)")
    except Exception as e:  # the task itself broke: reported with the clip, never dropped
        return Result(clip.name, clip.path, "failed", error=f"{e.__class__.__name__}: {e}")


# ---------------------------------------------------------------------------- summary

SUMMARY_COLUMNS = ["clip", "input", "status", "frames", "tracked", "tracked_fraction", "seconds", "fps", "worker", "error"]
STATUS_COLOURS = {"done": "#2e7d32", "skipped": "#1565c0", "failed": "#c62828", "interrupted": "#9e9e9e"}


def write_summary(plan: Plan, temp_dir: str) -> list[Result]:
    rows = [plan.results.get(c.name) or Result(c.name, c.path, "interrupted") for c in plan.clips]
    import io
    text = io.StringIO()
    writer = csv.writer(text, lineterminator="\n")
    writer.writerow(SUMMARY_COLUMNS)
    for r in rows:
        writer.writerow([r.clip, r.input, r.status, r.frames, r.tracked, f"{r.tracked_fraction:.4f}",
                         f"{r.seconds:.3f}", f"{r.fps:.1f}", r.worker, r.error])
    write_atomically(os.path.join(plan.out_dir, "summary.csv"), text.getvalue(), temp_dir)
    write_atomically(os.path.join(plan.out_dir, "summary.svg"), summary_svg(rows), temp_dir)
    return rows


def summary_svg(rows: list[Result]) -> str:
    """One bar a clip: its length the frames, its filled part the frames tracked, its colour the status."""
    label_w, bar_w, right_w, row_h, top = 240, 420, 300, 22, 46
    width, height = label_w + bar_w + right_w, top + row_h * len(rows) + 30
    most = max([r.frames for r in rows] + [1])
    out = [f'<svg xmlns="http://www.w3.org/2000/svg" width="{width}" height="{height}" '
           f'font-family="sans-serif" font-size="12">',
           f'<rect width="{width}" height="{height}" fill="white"/>',
           f'<text x="8" y="18" font-size="14" font-weight="bold">{len(rows)} clips: '
           + escape(", ".join(f"{sum(r.status == s for r in rows)} {s}" for s in STATUS_COLOURS
                              if any(r.status == s for r in rows))) + "</text>",
           f'<text x="{label_w}" y="36" fill="#555">bar: frames (longest {most}); filled: tracked</text>',
           f'<text x="{label_w + bar_w + 10}" y="36" fill="#555">tracked, fps, status</text>']
    for i, r in enumerate(rows):
        y = top + i * row_h
        colour = STATUS_COLOURS[r.status]
        length = bar_w * r.frames / most
        out.append(f'<text x="8" y="{y + 15}">{escape(r.clip[-36:])}</text>')
        out.append(f'<rect x="{label_w}" y="{y + 3}" width="{length:.1f}" height="{row_h - 6}" fill="none" stroke="{colour}"/>')
        out.append(f'<rect x="{label_w}" y="{y + 3}" width="{length * r.tracked_fraction:.1f}" height="{row_h - 6}" fill="{colour}"/>')
        detail = f"{100 * r.tracked_fraction:.0f} %, {r.fps:.0f} fps, {r.status}" if r.frames else r.status
        if r.error:
            error = r.error.removeprefix(r.input + ": ")  # the clip's path is on its left already
            detail += ": " + (error if len(error) <= 44 else error[:43] + "…")
        out.append(f'<text x="{label_w + bar_w + 10}" y="{y + 15}" fill="{colour}">{escape(detail)}</text>')
    out.append("</svg>")
    return "\n".join(out) + "\n"


# ---------------------------------------------------------------------------- command line

def parse_args(argv: list[str]):
    p = argparse.ArgumentParser(
        prog=PROGRAM, description="Track every clip of a corpus with face-tracker on a Dask cluster.",
        epilog="Options after '--' go to face-tracker as they are (spec/corpus.md).")
    p.add_argument("sources", nargs="+", metavar="SOURCE",
                   help="a folder (searched recursively), a glob ('clips/*.mp4'), a video, or a list file")
    p.add_argument("-o", "--output", required=True, metavar="DIR", help="the output folder")
    p.add_argument("--overlay", action="store_true", help="also write each clip's overlay (NAME.overlay.avi)")
    p.add_argument("--plot", action="store_true", help="also write each clip's plot (NAME.plot.png)")
    p.add_argument("--model", help="face-tracker's --model")
    p.add_argument("--tracker", metavar="PATH", help="face-tracker (default: this checkout's build/bin)")
    where = p.add_mutually_exclusive_group()
    where.add_argument("--scheduler", metavar="ADDRESS", help="a running Dask scheduler (tcp://host:8786)")
    where.add_argument("--cluster", choices=["local", "slurm", "pbs"], default="local",
                       help="the cluster to start (slurm and pbs need dask-jobqueue)")
    p.add_argument("--workers", type=int, metavar="N", help="local cluster: workers (default: one per core)")
    p.add_argument("--worker-processes", action="store_true",
                   help="local cluster: each worker a process of its own (default: threads of this one)")
    p.add_argument("--jobs", type=int, default=1, metavar="N", help="slurm/pbs: batch jobs of one worker each")
    p.add_argument("--queue", help="slurm/pbs: the queue (partition)")
    p.add_argument("--account", help="slurm/pbs: the account")
    p.add_argument("--memory", default="2GB", help="slurm/pbs: memory per job (default 2GB)")
    p.add_argument("--walltime", default="01:00:00", help="slurm/pbs: wall time per job")
    p.add_argument("--retries", type=int, default=2, metavar="N",
                   help="times a clip whose worker died is given to another (default 2)")
    p.add_argument("--connect-timeout", type=float, default=10.0, metavar="S",
                   help="seconds to wait for --scheduler (default 10)")
    bar = p.add_mutually_exclusive_group()
    bar.add_argument("--progress", dest="progress", action="store_true", default=None,
                     help="Dask's progress bar (the default in a terminal)")
    bar.add_argument("--no-progress", dest="progress", action="store_false",
                     help="a line per finished clip instead")
    p.add_argument("-q", "--quiet", action="store_true", help="only errors")
    if "--" in argv:
        i = argv.index("--")
        argv, passthrough = argv[:i], argv[i + 1:]
    else:
        passthrough = []

    def error(message):
        raise UsageError(message)
    p.error = error
    args = p.parse_args(argv)
    for arg in passthrough:
        if arg.split("=")[0] in MANAGED_OPTIONS:
            raise UsageError(f"'{arg}' after '--': {PROGRAM} sets it for every clip")
    if args.cluster in ("slurm", "pbs") and importlib.util.find_spec("dask_jobqueue") is None:
        raise UsageError(f"--cluster {args.cluster} needs dask-jobqueue (.venv/bin/pip install dask-jobqueue)")
    if args.workers is not None and args.workers < 1:
        raise UsageError("--workers wants at least 1")
    if args.retries < 0:
        raise UsageError("--retries wants 0 or more")
    if args.progress is None:
        args.progress = sys.stdout.isatty() and not args.quiet
    args.passthrough = (["--model", args.model] if args.model else []) + passthrough
    return args


def remove_stale(temp_dir: str, age: float = STALE_SECONDS) -> None:
    """What tasks killed with their worker left; a task still running elsewhere is younger."""
    now = time.time()
    for entry in os.scandir(temp_dir):
        with contextlib.suppress(OSError):
            if now - entry.stat(follow_symlinks=False).st_mtime > age:
                shutil.rmtree(entry.path) if entry.is_dir(follow_symlinks=False) else os.remove(entry.path)


def run(argv: list[str] | None = None) -> int:
    argv = sys.argv[1:] if argv is None else argv
    try:
        args = parse_args(argv)
        say = (lambda message: None) if args.quiet else (lambda message: print(f"{PROGRAM}: {message}", file=sys.stderr, flush=True))
        clips = find_clips(args.sources)
        remote = bool(args.scheduler) or args.cluster != "local"
        tracker = find_tracker(args.tracker, remote)
        local_binary = os.path.isfile(tracker)
        settings = {"tracker_args": args.passthrough, "overlay": args.overlay, "plot": args.plot,
                    "tracker_sha256": tracker_sha256(tracker) if local_binary else None}
        out_dir = os.path.abspath(args.output)
        try:
            os.makedirs(out_dir, exist_ok=True)
        except OSError as e:
            raise UsageError(f"{args.output}: cannot make the output folder ({e.strerror})") from None
        temp_dir = os.path.join(out_dir, TEMP_FOLDER)
        os.makedirs(temp_dir, exist_ok=True)
        remove_stale(temp_dir)
        plan = plan_run(clips, out_dir, tracker, settings)
        skipped = sum(r.status == "skipped" for r in plan.results.values())
        say(f"{len(clips)} clips, {skipped} already tracked with these settings")
        finished = True
        if plan.pending and importlib.util.find_spec("distributed") is None:
            raise RunError("needs Dask distributed: tools/setup installs it into .venv (tools/requirements.txt)")
        if plan.pending:
            try:
                finished = run_pending(plan, args, say)
            except KeyboardInterrupt:  # while the cluster started or stopped
                finished = False
        rows = write_summary(plan, temp_dir)
        if finished:
            # No task of this run runs any more: what is left is from attempts killed with
            # their worker (their trackers died with them).
            shutil.rmtree(temp_dir, ignore_errors=True)
        else:
            with contextlib.suppress(OSError):
                os.rmdir(temp_dir)  # unless a cancelled task on a remote cluster still has files there
        counts = {s: sum(r.status == s for r in rows) for s in STATUS_COLOURS}
        say(", ".join(f"{n} {s}" for s, n in counts.items() if n) + f"; summary in {os.path.join(out_dir, 'summary.csv')}")
        for r in rows:
            if r.status == "failed":
                print(f"{PROGRAM}: {r.clip}: {r.error}", file=sys.stderr)
        if not finished:
            print(f"{PROGRAM}: interrupted; a rerun tracks only the {counts['interrupted']} unfinished clips",
                  file=sys.stderr)
            return 130
        return 1 if counts["failed"] else 0
    except UsageError as e:
        print(f"{PROGRAM}: error: {e}", file=sys.stderr)
        return 2
    except RunError as e:
        print(f"{PROGRAM}: error: {e}", file=sys.stderr)
        return 1


def main() -> None:
    sys.exit(run())


if __name__ == "__main__":
    # Through the module's own name, so that what the workers unpickle is dagc.corpus's.
    from dagc.corpus import main as corpus_main
    corpus_main()
