"""dagc-track-corpus (spec/corpus.md) on a local Dask cluster of 2 workers.

The corpus: four short face-synth clips and OpenCV's Megamind.avi and Megamind_bugy.avi.
Every track is compared byte for byte with face-tracker's own, run alone on the clip.
"""

import csv
import importlib.util
import json
import os
import shutil
import signal
import socket
import subprocess
import time

import distributed
import psutil
import pytest

ROOT = os.path.normpath(os.path.join(os.path.dirname(__file__), "..", ".."))

BIN = os.path.join(ROOT, "build", "bin")
TRACKER = os.path.join(BIN, "face-tracker")
OPENCV_DATA = "/usr/share/doc/opencv-doc/examples/data"
MEGAMIND = ["Megamind.avi", "Megamind_bugy.avi"]
SYNTH_SEEDS = [1, 2, 3, 4]
PYTHON = os.path.join(ROOT, ".venv", "bin", "python")


def corpus_command(*args):
    return [PYTHON, "-m", "dagc.corpus", *args]


def wait_for(predicate, what, timeout=180.0):
    """Polls until predicate() is true; a deadline, not a pause."""
    deadline = time.monotonic() + timeout
    while True:
        value = predicate()
        if value:
            return value
        if time.monotonic() > deadline:
            raise AssertionError(f"gave up waiting for {what}")
        time.sleep(0.02)


def summary(out_dir):
    with open(os.path.join(out_dir, "summary.csv"), newline="") as f:
        return {row["clip"]: row for row in csv.DictReader(f)}


def read_bytes(path):
    with open(path, "rb") as f:
        return f.read()


@pytest.fixture(scope="module")
def corpus(tmp_path_factory):
    """The clips' folder and face-tracker's own track of each, by clip name."""
    folder = tmp_path_factory.mktemp("clips")
    made = [subprocess.Popen([os.path.join(BIN, "face-synth"), "--output", str(folder / f"synth{seed}.avi"),
                              "--truth", str(folder.parent / f"truth{seed}.jsonl"), "--frames", "10",
                              "--size", "320x240", "--seed", str(seed)],
                             stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL) for seed in SYNTH_SEEDS]
    assert all(p.wait() == 0 for p in made)
    for name in MEGAMIND:
        os.symlink(os.path.join(OPENCV_DATA, name), folder / name)
    reference_dir = tmp_path_factory.mktemp("reference")
    names = sorted(os.path.splitext(f)[0] for f in os.listdir(folder))
    references = {}
    for batch in (names[:2], names[2:4], names[4:]):  # two at a time: the machine's two cores
        runs = []
        for name in batch:
            video = next(str(folder / f) for f in os.listdir(folder) if os.path.splitext(f)[0] == name)
            track = str(reference_dir / f"{name}.jsonl")
            runs.append((name, track, subprocess.Popen(
                [TRACKER, "--input", video, "--output", track, "--no-display"],
                stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)))
        for name, track, proc in runs:
            assert proc.wait() == 0, name
            references[name] = read_bytes(track)
    return folder, references


@pytest.fixture(scope="module")
def cluster():
    with distributed.LocalCluster(n_workers=2, threads_per_worker=1, processes=True,
                                  dashboard_address=":0") as c, distributed.Client(c) as client:
        yield c, client


def assert_tracks_identical(out_dir, references, names):
    for name in names:
        assert read_bytes(os.path.join(out_dir, name + ".jsonl")) == references[name], name


def test_worker_killed_mid_run_then_rerun_tracks_nothing(corpus, cluster, tmp_path):
    folder, references = corpus
    local, client = cluster
    out_dir = str(tmp_path / "out")
    run = subprocess.Popen(corpus_command(str(folder), "-o", out_dir, "--scheduler", local.scheduler_address,
                                          "--no-progress"),
                           cwd=ROOT, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)

    # Kill the worker that tracks Megamind.avi (270 frames: seconds of work) while it does.
    def megamind_worker():
        for worker, keys in client.processing().items():
            if any(str(key).startswith("track-Megamind-") for key in keys):
                return worker
        return None
    victim = wait_for(megamind_worker, "Megamind.avi on a worker")
    pid = client.run(os.getpid, workers=[victim])[victim]
    trackers = wait_for(lambda: [c for c in psutil.Process(pid).children() if c.name() == "face-tracker"],
                        "the worker's face-tracker")
    os.kill(pid, signal.SIGKILL)
    # The tracker dies with its worker rather than going on unseen (PR_SET_PDEATHSIG, and
    # without it SIGPIPE at its next progress line on the closed stderr).
    wait_for(lambda: not any(t.is_running() and t.status() != psutil.STATUS_ZOMBIE for t in trackers),
             "the killed worker's face-tracker to end", timeout=30)
    stdout, stderr = run.communicate(timeout=300)
    assert run.returncode == 0, stderr
    assert victim not in client.scheduler_info()["workers"]  # the kill did happen

    rows = summary(out_dir)
    assert sorted(rows) == sorted(references)
    assert {row["status"] for row in rows.values()} == {"done"}
    assert rows["Megamind"]["worker"] != victim
    assert not os.path.exists(os.path.join(out_dir, ".dagc-corpus-tmp"))  # the killed attempt's files too
    assert_tracks_identical(out_dir, references, references)
    for name, row in rows.items():
        manifest = json.load(open(os.path.join(out_dir, name + ".manifest.json")))
        assert int(row["frames"]) == manifest["frames"] == references[name].count(b"\n")

    # A rerun: every clip skipped, nothing rewritten, no cluster started.
    before = {f: read_bytes(os.path.join(out_dir, f)) for f in os.listdir(out_dir) if not f.startswith("summary")}
    rerun = subprocess.run(corpus_command(str(folder), "-o", out_dir, "--scheduler", "tcp://127.0.0.1:9",
                                          "--no-progress"),
                           cwd=ROOT, capture_output=True, text=True, timeout=120)
    assert rerun.returncode == 0, rerun.stderr
    assert {row["status"] for row in summary(out_dir).values()} == {"skipped"}
    after = {f: read_bytes(os.path.join(out_dir, f)) for f in os.listdir(out_dir) if not f.startswith("summary")}
    assert after == before


def test_interrupted_run_keeps_finished_clips_and_resumes(corpus, tmp_path):
    """Ctrl-C on a run with its own local cluster of 2 workers, then the same command again."""
    folder, references = corpus
    out_dir = str(tmp_path / "out")
    command = corpus_command(str(folder / "synth*.avi"), "-o", out_dir, "--workers", "2", "--no-progress")
    synth = [f"synth{seed}" for seed in SYNTH_SEEDS]
    run = subprocess.Popen(command, cwd=ROOT, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)

    def manifests():
        return [f for f in os.listdir(out_dir) if f.endswith(".manifest.json")] if os.path.isdir(out_dir) else []
    wait_for(manifests, "a first finished clip")
    run.send_signal(signal.SIGINT)
    stdout, stderr = run.communicate(timeout=120)
    assert run.returncode == 130, stderr
    rows = summary(out_dir)
    assert sorted(rows) == synth
    finished = [name for name, row in rows.items() if row["status"] == "done"]
    assert finished and "interrupted" in {row["status"] for row in rows.values()}
    assert_tracks_identical(out_dir, references, finished)
    for name in synth:  # what is there is whole
        if os.path.exists(os.path.join(out_dir, name + ".jsonl")):
            assert read_bytes(os.path.join(out_dir, name + ".jsonl")) == references[name], name

    rerun = subprocess.run(command, cwd=ROOT, capture_output=True, text=True, timeout=300)
    assert rerun.returncode == 0, rerun.stderr
    rows = summary(out_dir)
    assert {name for name, row in rows.items() if row["status"] == "skipped"} >= set(finished)
    assert {row["status"] for row in rows.values()} <= {"done", "skipped"}
    assert_tracks_identical(out_dir, references, synth)


def test_a_tracker_killed_is_tracked_again(corpus, tmp_path):
    """The default local cluster (workers in the tool's process): the tracker's own death is retried."""
    folder, references = corpus
    out_dir = str(tmp_path / "out")
    run = subprocess.Popen(corpus_command(str(folder / "Megamind.avi"), str(folder / "synth1.avi"), "-o", out_dir,
                                          "--workers", "2", "--no-progress"),
                           cwd=ROOT, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)

    def megamind_tracker():
        try:
            for child in psutil.Process(run.pid).children(recursive=True):
                if child.name() == "face-tracker" and str(folder / "Megamind.avi") in child.cmdline():
                    return child
        except psutil.Error:
            pass
        return None
    tracker = wait_for(megamind_tracker, "Megamind.avi's face-tracker")
    tracker.kill()  # that one process, by its id
    stdout, stderr = run.communicate(timeout=300)
    assert run.returncode == 0, stderr
    rows = summary(out_dir)
    assert rows["Megamind"]["status"] == "done" and rows["synth1"]["status"] == "done"
    assert_tracks_identical(out_dir, references, ["Megamind", "synth1"])


def test_failed_clips_are_reported_not_dropped(corpus, cluster, tmp_path):
    folder, references = corpus
    local, _ = cluster
    shutil.copy(folder / "synth1.avi", tmp_path / "synth1.avi")
    (tmp_path / "broken.avi").write_text("not a video\n")
    clips = tmp_path / "clips.txt"
    clips.write_text("# a list file: one clip a line\nsynth1.avi\nbroken.avi\nmissing.avi\n")
    out_dir = str(tmp_path / "out")
    run = subprocess.run(corpus_command(str(clips), "-o", out_dir, "--scheduler", local.scheduler_address,
                                        "--no-progress", "--plot"),
                         cwd=ROOT, capture_output=True, text=True, timeout=300)
    assert run.returncode == 1
    rows = summary(out_dir)
    assert rows["synth1"]["status"] == "done"
    assert rows["broken"]["status"] == "failed" and "cannot open as a video" in rows["broken"]["error"]
    assert rows["missing"]["status"] == "failed" and "No such file" in rows["missing"]["error"]
    assert "broken: " in run.stderr and "missing: " in run.stderr
    assert_tracks_identical(out_dir, references, ["synth1"])
    assert read_bytes(os.path.join(out_dir, "synth1.plot.png"))[:8] == b"\x89PNG\r\n\x1a\n"
    assert not os.path.exists(os.path.join(out_dir, "broken.jsonl"))

    # Other settings: the clip is tracked again.
    again = subprocess.run(corpus_command(str(clips), "-o", out_dir, "--scheduler", local.scheduler_address,
                                          "--no-progress"),
                           cwd=ROOT, capture_output=True, text=True, timeout=300)
    assert summary(out_dir)["synth1"]["status"] == "done", again.stderr


def test_a_worker_without_the_tracker_says_so(corpus, cluster, tmp_path):
    folder, _ = corpus
    local, _ = cluster
    out_dir = str(tmp_path / "out")
    run = subprocess.run(corpus_command(str(folder / "synth2.avi"), "-o", out_dir, "--scheduler",
                                        local.scheduler_address, "--tracker", "/nonexistent/face-tracker",
                                        "--no-progress"),
                         cwd=ROOT, capture_output=True, text=True, timeout=120)
    assert run.returncode == 1
    row = summary(out_dir)["synth2"]
    assert row["status"] == "failed"
    assert "has no face-tracker at /nonexistent/face-tracker" in row["error"]
    assert row["error"].startswith("worker tcp://")


def test_an_unreachable_scheduler_is_one_clear_error(corpus, tmp_path):
    folder, _ = corpus
    with socket.socket() as s:  # a port nobody listens on
        s.bind(("127.0.0.1", 0))
        port = s.getsockname()[1]
    run = subprocess.run(corpus_command(str(folder / "synth3.avi"), "-o", str(tmp_path / "out"), "--scheduler",
                                        f"tcp://127.0.0.1:{port}", "--connect-timeout", "1"),
                         cwd=ROOT, capture_output=True, text=True, timeout=120)
    assert run.returncode == 1
    assert run.stderr.strip().splitlines()[-1].startswith(
        f"dagc-track-corpus: error: cannot reach the scheduler at tcp://127.0.0.1:{port}")
    assert "Traceback" not in run.stderr


def test_usage_errors(tmp_path):
    def usage(*args):
        run = subprocess.run(corpus_command(*args), cwd=ROOT, capture_output=True, text=True, timeout=60)
        assert run.returncode == 2, run.stderr
        assert run.stderr.startswith("dagc-track-corpus: error: ")
        return run.stderr
    assert "matches no file" in usage(str(tmp_path / "*.mp4"), "-o", str(tmp_path / "o"))
    assert "no such file" in usage(str(tmp_path / "none"), "-o", str(tmp_path / "o"))
    (tmp_path / "a.avi").write_bytes(b"")
    assert "sets it for every clip" in usage(str(tmp_path / "a.avi"), "-o", str(tmp_path / "o"), "--",
                                             "--output", "x.jsonl")
    if importlib.util.find_spec("dask_jobqueue") is None:  # optional: not in tools/requirements.txt
        assert "needs dask-jobqueue" in usage(str(tmp_path / "a.avi"), "-o", str(tmp_path / "o"), "--cluster", "pbs")
        assert not os.path.exists(tmp_path / "o")
    assert "no such executable" in usage(str(tmp_path / "a.avi"), "-o", str(tmp_path / "o"), "--tracker",
                                         str(tmp_path / "none"))


def test_clips_named_from_folders_globs_and_lists(tmp_path):
    from dagc import corpus as c
    for rel in ["a/x.avi", "a/y.mp4", "b/x.avi", "b/x.mkv", "b/notes.txt"]:
        (tmp_path / rel).parent.mkdir(parents=True, exist_ok=True)
        (tmp_path / rel).write_bytes(b"")
    (tmp_path / "list.txt").write_text("# comment\n\na/x.avi\n")
    clips = c.find_clips([str(tmp_path / "a"), str(tmp_path / "b" / "*.avi"), str(tmp_path / "b" / "x.mkv"),
                          str(tmp_path / "list.txt")])
    assert [clip.name for clip in clips] == ["a/x", "a/y", "b/x.avi", "b/x.mkv"]
    assert clips[0].path == str(tmp_path / "a" / "x.avi")
