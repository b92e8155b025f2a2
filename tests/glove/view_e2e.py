#!/usr/bin/env python3
"""glove-view against glove-sim on a pseudo-terminal: --snapshot draws the samples as they
come, writes the picture and reports the time per sample; usage errors are one line and
exit status 2, also for a window without a display.

Usage: view_e2e.py --bin DIR --calibration CALIB.json --work DIR
"""
import argparse
import os
import queue
import subprocess
import sys
import threading


def lines_of(stream, q, tag):
    for line in iter(stream.readline, ""):
        q.put((tag, line.rstrip("\n")))
    q.put((tag, None))


def expect_usage_error(cmd, env, what):
    r = subprocess.run(cmd, capture_output=True, text=True, timeout=60, env=env)
    err = r.stderr.strip().splitlines()
    ok = r.returncode == 2 and err and err[0].startswith("glove-view: ")
    print(f"{'ok' if ok else 'FAIL'}: {what}: exit {r.returncode}, {err[:1]}")
    return ok


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--bin", required=True)
    ap.add_argument("--calibration", required=True)
    ap.add_argument("--work", required=True)
    args = ap.parse_args()
    os.makedirs(args.work, exist_ok=True)
    link = os.path.join(args.work, "glove")
    out = os.path.join(args.work, "fist.png")
    if os.path.exists(out):
        os.remove(out)
    view = os.path.join(args.bin, "glove-view")
    env = {k: v for k, v in os.environ.items() if k not in ("DISPLAY", "WAYLAND_DISPLAY")}
    failures = 0
    failures += not expect_usage_error([view, "--calibration", args.calibration], env,
                                       "no --port")
    failures += not expect_usage_error([view, "--port", link, "--calibration",
                                        args.calibration, "--samples", "0"], env,
                                       "--samples 0")

    sim = subprocess.Popen(
        [os.path.join(args.bin, "glove-sim"), "--link", link, "--truth", args.calibration,
         "--seed", "3"],
        stdin=subprocess.PIPE, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
        bufsize=1)
    events = queue.Queue()
    threading.Thread(target=lines_of, args=(sim.stdout, events, "sim"), daemon=True).start()
    threading.Thread(target=lines_of, args=(sim.stderr, events, "sim-err"),
                     daemon=True).start()
    try:
        tag, line = events.get(timeout=60)
        if tag != "sim" or not line or not line.startswith("glove-sim:"):
            raise SystemExit(f"glove-sim did not start: {line}")
        sim.stdin.write("pose fist\n")
        sim.stdin.flush()
        while True:
            tag, line = events.get(timeout=60)
            if tag == "sim" and line == "pose fist":
                break
            if line is None or tag == "sim-err":
                raise SystemExit(f"glove-sim refused the pose: {line}")
        failures += not expect_usage_error([view, "--port", link, "--calibration",
                                            args.calibration], env,
                                           "a window without a display")
        r = subprocess.run([view, "--port", link, "--calibration", args.calibration,
                            "--snapshot", out, "--samples", "50"],
                           capture_output=True, text=True, timeout=120, env=env)
        print(r.stdout + r.stderr)
        with open(out, "rb") if os.path.exists(out) else open(os.devnull, "rb") as f:
            png = f.read()
        checks = [
            (r.returncode == 0, f"glove-view --snapshot exits 0 (got {r.returncode})"),
            (png[:8] == b"\x89PNG\r\n\x1a\n" and len(png) > 10000,
             f"{out} is a picture ({len(png)} bytes)"),
            ("50 samples in" in r.stdout, "every sample drawn (50)"),
            ("per sample" in r.stdout and "evaluate" in r.stdout and "draw" in r.stdout,
             "the time per sample is reported (evaluate, draw, both)"),
        ]
        for ok, what in checks:
            print(f"{'ok' if ok else 'FAIL'}: {what}")
            failures += not ok
    finally:
        if sim.poll() is None:
            try:
                sim.stdin.write("quit\n")
                sim.stdin.flush()
                sim.wait(timeout=10)
            except (BrokenPipeError, subprocess.TimeoutExpired):
                sim.kill()
    print("PASS" if not failures else f"{failures} failure(s)")
    sys.exit(1 if failures else 0)


if __name__ == "__main__":
    main()
